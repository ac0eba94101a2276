"""``reproduce``'s console table: aligned columns, each metric with its unit, values in that
unit (the paper's Table 2 in mA and 1e-3 rad as the reference)."""

from __future__ import annotations

import pytest

from aafo_bench.outputs.reproduce import format_table, rows, timing_rows
from aafo_bench.paper import CONTROLLERS_TABLE2, DISTURBANCES_TABLE2, TABLE2, TIMING_US


def _results(factor: float) -> list[dict]:
    """Every Table 2 cell at ``factor`` x the paper's values, with per-call times."""
    timing = {"mpc": {"mean": 17.9, "std": 1.85, "max": 12137.3, "calls": 661}}
    return [
        {
            "scenario": f"s_{c}_{d}",
            "controller": c,
            "disturbance": d,
            "rmse_rad": factor * TABLE2[("rmse_rad", c, d)],
            "mean_abs_current_a": factor * TABLE2[("mean_abs_current_a", c, d)],
            "timing_us": timing,
        }
        for c in CONTROLLERS_TABLE2
        for d in DISTURBANCES_TABLE2
    ]


def test_every_row_is_aligned_and_says_its_unit():
    results = _results(1.1)
    text = format_table("table2", rows("table2", results), timing_rows(results), {"numba"})
    lines = text.splitlines()
    header, body = lines[1], lines[2:18]
    assert header.split() == ["controller", "disturbance", "metric", "ours", "paper", "ratio"]
    assert len({len(line) for line in [header, *body]}) == 1  # every column padded alike
    for line in body:  # the ratio column ends where the header's does
        assert line.endswith("1.10")
    current = [ln for ln in body if "current [mA]" in ln]
    rmse = [ln for ln in body if "rmse [1e-3 rad]" in ln]
    assert len(current) == len(rmse) == 8
    first = current[0].split()
    want = 1.1 * TABLE2[("mean_abs_current_a", "MPC+ESO", "none")] * 1e3
    assert float(first[-3]) == pytest.approx(want, abs=1e-3)  # ours, in mA
    assert float(first[-2]) == pytest.approx(484.0)  # the paper's, in mA
    timing = [ln for ln in lines if ln.startswith("mpc ")]
    assert len(timing) == 1 and f"/ {TIMING_US['mpc']['mean']:.2f}" in timing[0]
    assert "the MPC compiled with numba" in " ".join(lines)
    assert "Python)" not in text
