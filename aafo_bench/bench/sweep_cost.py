"""How well sweeps use their workers: parallel efficiency and the cost per point.

A sweep of short runs (the PD+ESO gait scenario of Table 1, 0.5 s each, over 64 gains; and
again with Table 1's 4.4 s, where the fixed costs are amortised) runs once
point by point in this process, which gives each point's own time, and then as a sweep
on two workers: on the local process pool, and on a local Dask cluster (Dask's own
``LocalCluster``, one thread per worker process). The efficiency is the sum of the
points' own times over (workers x the sweep's wall time); the overhead per point is what
the sweep spends beyond that, per point: scheduling, sending results back, writing each
folder as a unit.
"""

from __future__ import annotations

import tempfile
import time
from pathlib import Path

from aafo_bench.loop.runner import run
from aafo_bench.outputs.metrics import compute_metrics
from aafo_bench.resources import scenarios_dir
from aafo_bench.sweep import axes, points
from aafo_bench.sweep.execute import run_dask, run_local

WORKERS = 2
TARGET_EFFICIENCY = 0.85
TARGET_OVERHEAD_MS = 50.0
BASE = "table1/pd_eso__gait.yaml"
GAIT_S = 4.4  # a Table 1 run's simulated time [s]


def sweep_points(n: int, duration_s: float) -> list[points.Point]:
    gains = tuple(float(x) for x in range(100, 100 + 2 * n, 2))
    grid = axes.combine([axes.Axis("controller.kp_nm_per_rad", gains)], False)
    edits = [f"duration_s={duration_s}", "metrics.settle_s=0"]
    return points.build([scenarios_dir() / BASE], edits, grid, [{}], None)


def _measure(points_: list[points.Point], own_s: float, go) -> dict:
    with tempfile.TemporaryDirectory(prefix="aafo-bench-sweep-") as tmp:
        t0 = time.perf_counter()
        go(Path(tmp))
        wall = time.perf_counter() - t0
    n = len(points_)
    return {
        "wall_s": wall,
        "efficiency": own_s / (WORKERS * wall),
        "overhead_ms_per_point": (WORKERS * wall - own_s) / n * 1e3,
    }


def _warm() -> None:
    """On a worker: load the kernels and the imports once, as a long sweep would have."""
    from aafo_bench.scenario.loader import load_scenario

    run(load_scenario(scenarios_dir() / BASE, ["duration_s=0.05", "metrics.settle_s=0"]))


def sweep_efficiency(n: int = 64, duration_s: float = 0.5) -> dict:
    """Parallel efficiency and overhead per point of ``n`` short runs, local and on Dask."""
    pts = sweep_points(n, duration_s)
    run(pts[0].scenario)  # warm-up: kernels, imports
    t0 = time.perf_counter()
    for p in pts:
        compute_metrics(run(p.scenario))
    own = time.perf_counter() - t0
    quiet = lambda point, metrics: None  # noqa: E731
    local = _measure(pts, own, lambda out: run_local(pts, out, WORKERS, None, quiet))
    from distributed import LocalCluster

    with LocalCluster(n_workers=WORKERS, threads_per_worker=1, processes=True,
                      dashboard_address=None) as cluster:  # fmt: skip
        from distributed import Client

        address = cluster.scheduler_address
        with Client(address) as client:
            client.run(_warm)
        dask = _measure(pts, own, lambda out: run_dask(pts, out, address, False, quiet))
    return {
        "points": n,
        "duration_s": duration_s,
        "workers": WORKERS,
        "run_s_each_mean": own / n,
        "own_s_total": own,
        "local": local,
        "dask": dask,
        "target_efficiency": TARGET_EFFICIENCY,
        "target_overhead_ms": TARGET_OVERHEAD_MS,
    }
