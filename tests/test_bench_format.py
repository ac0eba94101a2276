"""``bench --compare``: two results side by side, from the JSON alone."""

from __future__ import annotations

from aafo_bench.bench.format import compare_bench


def _row(text: str, label: str) -> list[str]:
    (line,) = [ln for ln in text.splitlines() if ln.startswith(label)]
    return line[len(label) :].split()


def test_compare_puts_each_figure_beside_its_earlier_value_with_the_ratio():
    before = {
        "quick": False,
        "mpc_solve_us": {"mean": 20.0, "max": 40.0, "per_stage": {"mean": 25.0}},
        "cosim_overhead_ratio": {"table1": 2.0},
        "tables_regen_s": 17.0,
    }
    after = {
        "quick": False,
        "mpc_solve_us": {"mean": 10.0, "max": 40.0, "per_stage": {"mean": 20.0}},
        "cosim_overhead_ratio": {"table1": 1.1},
        "tables_regen_s": None,
    }
    text = compare_bench(before, after)
    assert _row(text, "MPC solve mean [us] ") == ["20", "10", "0.50"]
    assert _row(text, "MPC solve max [us] ") == ["40", "40", "1.00"]
    assert _row(text, "MPC solve mean [us], per stage fastest") == ["25", "20", "0.80"]
    assert _row(text, "overhead, Table 1") == ["2", "1.1", "0.55"]
    assert _row(text, "Table 1 + Table 2 [s]") == ["17", "-", "-"]  # not measured after
    assert "ESO update" not in text  # measured in neither
    assert "note:" not in text


def test_a_quick_run_is_flagged_and_missing_figures_are_dashes():
    old = {"mpc_solve_us": {"mean": 18.0, "max": 36.6}}  # before per-stage figures existed
    new = {"quick": True, "mpc_solve_us": {"mean": 18.0, "max": 36.0, "per_stage": {"mean": 17.5}}}
    text = compare_bench(old, new)
    assert _row(text, "MPC solve mean [us] ") == ["18", "18", "1.00"]
    assert _row(text, "MPC solve mean [us], per stage fastest") == ["-", "17.5", "-"]
    assert text.startswith("note: one of the two is a --quick run")


def test_markdown_lays_the_results_out_as_the_readmes_speed_section():
    """The paper's C++ figures come from ``aafo_bench.paper``; the rest is the JSON's."""
    from aafo_bench.bench.format import format_markdown
    from aafo_bench.paper import TIMING_US

    stats = {"mean": 17.94, "std": 1.852, "max": 35.71}
    b = {
        "machine": {"cpu": "x86_64", "cores": 2, "python": "3.11.7"},
        "timed_on_core": 0,
        "paper_us": TIMING_US,
        "mpc_solve_us": {
            **stats,
            "repeats": 3,
            "per_stage": {"mean": 17.5, "std": 0.12, "max": 18.6},
        },
        "mpc_solve_us_python_reference": {"mean": 475.2, "std": 15.0, "max": 584.4},
        "eso_update_us": {"mean": 2.05, "std": 0.71, "max": 21.0},
        "eso_update_us_compiled": {"mean": 0.138},
        "pd_update_us": {"mean": 0.35, "std": 0.26, "max": 13.8},
        "cosim_overhead": {"table1": {"ratio": 1.131, "cosim_s": 0.396, "bare_mujoco_s": 0.350}},
        "tables_regen_s": None,
        "optimality_gap": {
            "stages": 441,
            "median": 1.31,
            "mean": 1.96,
            "p90": 3.9,
            "max": 9.62,
            "share_within_1pct": 2 / 441,
            "histogram": {"bins": [1.0, 1.01, 10.0, None], "counts": [2, 439, 0]},
        },
    }
    text = format_markdown(b)
    assert text.startswith("`aafo-bench bench`, machine: x86_64, 2 cores, Python 3.11.7")
    lines = text.splitlines()
    assert (
        "| MPC solve, compiled kernel, every call | 17.9 | 1.85 | 35.7 | 99.29 / 70.66 / 396.9 "
        "| <= 20 mean, <= 100 max |"
    ) in lines
    assert "| MPC solve, Python reference | 475 | 15 | 584 |  |  |" in lines
    assert "| ESO update, Python observer | 2.05 | 0.71 | 21 | 42.8 / 3.7 / 89.5 | <= 5 |" in lines
    assert "* Table 1 MPC+ESO gait: 1.13x (0.396 s / 0.350 s)." in lines
    assert "| 1.31 | 1.96 | 3.90 | 9.62 | 0.5 % |" in lines
    assert "| gap | 1-1.01 | 1.01-10 | > 10 |" in lines and "| stages | 2 | 439 | 0 |" in lines
    assert "regenerate" not in text  # not measured


def test_markdown_has_the_sweeps_and_the_external_round_trips_when_measured():
    from aafo_bench.bench.format import _markdown_external, _markdown_sweeps

    sw = {"points": 64, "workers": 2, "duration_s": 0.5, "run_s_each_mean": 0.035,
          "target_efficiency": 0.85, "target_overhead_ms": 50.0,
          "local": {"efficiency": 0.801, "overhead_ms_per_point": 8.42},
          "dask": {"efficiency": 0.65, "overhead_ms_per_point": 19.1}}  # fmt: skip
    lines = _markdown_sweeps({"sweep_efficiency": sw})
    row = "| 0.5 s simulated (35 ms each) | 0.80, 8.4 ms per point | 0.65, 19.1 ms per point |"
    assert row in lines
    assert _markdown_sweeps({}) == [] and _markdown_external(None) == []
    ext = {"target_round_trip_us": 50.0, "target_realtime_factor": 10.0,
           "round_trip_us": {"python-poll_unix": {"median": 11.3, "mean": 12.5, "p99": 32.1}},
           "realtime_factor_100hz": {"client": "c", "sim_s": 4.4, "wall_s": 0.25, "factor": 17.6},
           "realtime": {"rate_hz": 1000.0, "jitter_us_std": 70.2, "jitter_us_max": 1604.0,
                        "deadline_misses": 0, "ticks": 2001}}  # fmt: skip
    lines = _markdown_external(ext)
    assert "| python-poll / unix | 11.3 | 12.5 | 32.1 |" in lines
    assert lines[-1].startswith("A 100 Hz external PD (c client): 4.4 s simulated in 0.25 s")
    assert _markdown_external({"skipped": "no clients"}) == []
