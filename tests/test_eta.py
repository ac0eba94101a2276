"""The per-run progress line's estimate of the time left, against hand computations."""

from __future__ import annotations

import pytest

from aafo_bench.loop.execute import Eta, summary_line
from aafo_bench.scenario.models import Scenario


def _sc(name: str, duration_s: float) -> Scenario:
    """A PD run without observer: its relative cost is duration x (1000 Python ticks per
    second x 10 + 1 / timestep physics steps), so twice the duration costs twice as much."""
    return Scenario(name=name, duration_s=duration_s, controller={"kind": "pd"})


def _done(wall_s: float) -> dict:
    return {"status": "ok", "wall_time_s": wall_s}


def test_after_the_first_of_a_parallel_folder_the_others_share_the_workers():
    """Four equal runs of 2 s on 2 workers: when the first finishes, three runs' work is
    left for two workers, 3 s (elapsed over finished runs said 2 s / 1 x 3 = 6 s)."""
    eta = Eta([_sc(f"r{k}", 1.0) for k in range(4)], jobs=2)
    assert eta.finished(0, _done(2.0)) == pytest.approx(3.0)
    assert eta.finished(1, _done(2.0)) == pytest.approx(2.0)  # 2 runs, 2 workers
    assert eta.finished(2, _done(2.0)) == pytest.approx(2.0)  # 1 run, 1 worker
    assert eta.finished(3, _done(2.0)) is None


def test_the_estimate_weighs_each_run_by_its_cost():
    """A 1 s run took 1 s; left: a 2 s run and a 1 s one (3 s of one process's work) on
    2 workers: 1.5 s."""
    eta = Eta([_sc("a", 1.0), _sc("b", 2.0), _sc("c", 1.0)], jobs=2)
    assert eta.finished(0, _done(1.0)) == pytest.approx(1.5)
    eta = Eta([_sc("a", 1.0), _sc("b", 2.0), _sc("c", 1.0)], jobs=1)
    assert eta.finished(0, _done(1.0)) == pytest.approx(3.0)


def test_a_failed_run_does_not_tell_the_speed():
    eta = Eta([_sc("a", 1.0), _sc("b", 1.0), _sc("c", 1.0)], jobs=1)
    assert eta.finished(0, {"status": "diverged", "wall_time_s": 0.01}) is None
    assert eta.finished(1, _done(2.0)) == pytest.approx(2.0)


def test_the_line_shows_the_estimate_until_the_last_run():
    m = {
        "scenario": "s",
        "controller": "PD",
        "disturbance": "none",
        "rmse_rad": 1e-3,
        "max_abs_error_rad": 2e-3,
        "wall_time_s": 1.0,
    }
    assert summary_line(1, 3, m, 12.0).endswith("(eta   12 s)")
    assert "eta" not in summary_line(1, 3, m, None)
    assert "eta" not in summary_line(3, 3, m, 0.0)
