"""``bench --plot``: the figure carries the measurements and the paper's reference lines."""

from __future__ import annotations

import numpy as np

from aafo_bench.bench.plot import bench_figure, write_bench_figure
from aafo_bench.paper import TIMING_US


def _bench() -> dict:
    rng = np.random.default_rng(0)
    per_stage = rng.normal(18.0, 0.2, 441)
    return {
        "paper_us": TIMING_US,
        "mpc_solve_us": {
            "mean": float(per_stage.mean()),
            "max": float(per_stage.max()),
            "per_stage_us": per_stage.tolist(),
            "all_calls_us": np.concatenate([per_stage, per_stage, [4000.0]]).tolist(),
        },
        "optimality_gap": {"values": (1.0 + rng.exponential(0.8, 441)).tolist()},
        "cosim_overhead": {"table1": {"ratio": 1.12}, "table2": {"ratio": 1.15}},
    }


def test_the_figure_shows_the_measurements_beside_the_papers_figures():
    b = _bench()
    ax_mpc, ax_gap, ax_over = bench_figure(b).axes
    lines = {round(float(line.get_xdata()[0]), 2) for line in ax_mpc.get_lines()}
    assert {TIMING_US["mpc"]["mean"], TIMING_US["mpc"]["max"], 20.0, 100.0} <= lines
    # every stage, and every call (the 4 ms outlier included), lands in a bin
    per_stage, every = ax_mpc.containers[0], ax_mpc.patches[-1]
    assert sum(p.get_height() for p in per_stage) == 441
    v = every.get_path().vertices  # the step outline: (bin edge, count) pairs
    assert v[v[:, 0] >= 4000.0, 1].max() >= 1  # the outlier's bin holds a count
    assert sum(p.get_height() for p in ax_gap.patches) == 441
    assert [p.get_width() for p in ax_over.patches] == [1.12, 1.15]
    assert any(float(line.get_xdata()[0]) == 1.3 for line in ax_over.get_lines())


def test_sweeps_and_external_round_trips_get_panels_of_their_own():
    sw = {"points": 64, "workers": 2, "run_s_each_mean": 0.035, "target_efficiency": 0.85,
          "local": {"efficiency": 0.8}, "dask": {"efficiency": 0.7}}  # fmt: skip
    gait = {**sw, "run_s_each_mean": 0.27, "local": {"efficiency": 0.93},
            "dask": {"efficiency": 0.86}}  # fmt: skip
    trips = {
        "c_tcp": {"median": 57.0, "p99": 150.0},
        "python-poll_unix": {"median": 11.0, "p99": 33.0},
    }
    b = {**_bench(), "sweep_efficiency": sw, "sweep_efficiency_gait": gait,
         "external": {"round_trip_us": trips, "target_round_trip_us": 50.0}}  # fmt: skip
    axes = bench_figure(b).axes
    assert len(axes) == 5
    ax_sweep, ax_ext = axes[3], axes[4]
    assert [p.get_width() for p in ax_sweep.patches] == [0.8, 0.7, 0.93, 0.86]
    labels = [t.get_text() for t in ax_sweep.get_yticklabels()]
    assert labels == ["local, 64 x 35 ms", "dask, 64 x 35 ms", "local, 64 x 270 ms",
                      "dask, 64 x 270 ms"]  # fmt: skip
    assert any(float(line.get_xdata()[0]) == 0.85 for line in ax_sweep.get_lines())
    assert [p.get_width() for p in ax_ext.patches] == [57.0, 11.0]
    p99 = next(line for line in ax_ext.get_lines() if line.get_label() == "p99")
    assert list(p99.get_xdata()) == [150.0, 33.0]
    assert any(float(line.get_xdata()[0]) == 50.0 for line in ax_ext.get_lines())
    assert len(bench_figure(_bench()).axes) == 3  # not measured: no empty panels


def test_the_figure_is_written_as_a_png(tmp_path):
    path = tmp_path / "sub" / "bench.png"
    write_bench_figure(path, _bench())
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert not list(path.parent.glob(".*tmp*"))  # written through a rename
