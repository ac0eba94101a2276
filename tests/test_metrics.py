"""Metrics: the real-time budget of each controller part."""

from __future__ import annotations

import numpy as np
import pytest

from aafo_bench.loop.runner import run
from aafo_bench.outputs.metrics import compute_metrics, timing_stats
from aafo_bench.scenario.models import Scenario
from tests.conftest import paper_mpc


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
    res = run(sc)
    timing = compute_metrics(res)["timing_us"]
    assert timing["mpc"]["budget_us"] == 10_000.0
    assert timing["eso"]["budget_us"] == 500.0
    assert timing["mpc"]["calls"] == 6
    # counted from the raw per-call times, not asserted against the clock
    assert timing["mpc"]["over_budget"] == int(np.sum(res.timing_ns["mpc"] > 10_000_000))


def test_the_compiled_mpc_loads_its_kernels_when_it_is_built(monkeypatch):
    """So that numba's start-up never counts as the first timed solve (no clock involved)."""
    from controllers.mpc import CompiledMPCController

    calls = []
    original = CompiledMPCController.step

    def spy(self, *args, **kw):
        calls.append(args)
        return original(self, *args, **kw)

    monkeypatch.setattr(CompiledMPCController, "step", spy)
    mpc = paper_mpc(backend="numba")
    assert len(calls) == 1  # one solve while being built
    assert mpc.last is None  # and it leaves no result behind


def test_the_largest_error_over_the_window_and_over_the_whole_run():
    """By hand: errors ref - angle = 0.1, 0, -0.02, 0.01 at t = 0, 0.5, 1, 1.5 s; the
    window [1, 1.5] s holds the last two."""
    from aafo_bench.results import RunResult

    sc = Scenario(name="w", duration_s=1.5, controller={"kind": "pd"}, metrics={"settle_s": 1.0})
    samples = {
        "t": np.array([0.0, 0.5, 1.0, 1.5]),
        "ref": np.array([0.1, 0.0, 0.0, 0.0]),
        "angle": np.array([0.0, 0.0, 0.02, -0.01]),
        "tau_a": np.zeros(4),
    }
    m = compute_metrics(RunResult(scenario=sc, samples=samples, timing_ns={}, wall_time_s=1.0))
    assert m["max_abs_error_rad"] == pytest.approx(0.02)
    assert m["max_abs_error_whole_run_rad"] == pytest.approx(0.1)
    assert m["rmse_rad"] == pytest.approx(((0.02**2 + 0.01**2) / 2) ** 0.5)
