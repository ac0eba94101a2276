"""Metrics: the real-time budget of each controller part."""

from __future__ import annotations

import numpy as np
import pytest

from aafo_bench.metrics import compute_metrics, timing_stats
from aafo_bench.runner import run
from aafo_bench.scenario import Scenario


def test_timing_counts_the_calls_over_their_budget():
    ns = np.array([1_000, 9_999_000, 10_000_000, 10_000_001, 25_000_000])  # 1 us ... 25 ms
    t = timing_stats(ns, budget_us=10_000.0)
    assert t["over_budget"] == 2  # strictly longer than the 10 ms period
    assert t["calls"] == 5 and t["max"] == 25_000.0 and t["budget_us"] == 10_000.0
    assert t["mean"] == pytest.approx(np.mean(ns) / 1e3, rel=1e-12)


def test_each_parts_budget_is_its_period():
    sc = Scenario(
        name="b",
        duration_s=0.05,
        controller={"kind": "mpc", "rate_hz": 100.0},
        eso={"enabled": True, "rate_hz": 2000.0},
        metrics={"settle_s": 0.0},
    )
    timing = compute_metrics(run(sc))["timing_us"]
    assert timing["mpc"]["budget_us"] == 10_000.0
    assert timing["eso"]["budget_us"] == 500.0
    # the compiled MPC (its kernels loaded when it is built) takes ~20 us of its 10 ms slot
    assert timing["mpc"]["over_budget"] == 0 and timing["mpc"]["calls"] == 6
