"""Run validated scenarios, in parallel over processes, and write their outputs atomically."""

from __future__ import annotations

import json
import os
import sys
import time
from collections.abc import Callable, Iterator
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

from aafo_bench.metrics import compute_metrics
from aafo_bench.runner import run
from aafo_bench.scenario import Scenario


def write_json_atomic(path: Path, payload: Any) -> None:
    """Write JSON through a temporary file and a rename, so no reader sees half a file."""
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.tmp{os.getpid()}")
    tmp.write_text(json.dumps(payload, indent=2, sort_keys=False) + "\n", encoding="utf-8")
    tmp.replace(path)


def run_one(sc: Scenario, out_dir: Path | None, progress: Callable | None = None) -> dict:
    """Run a scenario and, if ``out_dir`` is given, write ``out_dir/<name>/metrics.json``."""
    result = run(sc, progress=progress)
    metrics = compute_metrics(result)
    if out_dir is not None:
        folder = out_dir / sc.name
        write_json_atomic(folder / "metrics.json", metrics)
        (folder / "scenario.json").write_text(sc.model_dump_json(indent=2) + "\n")
    return metrics


def _tty_progress(name: str) -> Callable[[float], None] | None:
    if not sys.stderr.isatty():
        return None

    def show(fraction: float) -> None:
        sys.stderr.write(f"\r  {name}: {100 * fraction:5.1f} %")
        sys.stderr.flush()

    return show


def run_many(
    scenarios: list[Scenario], out_dir: Path | None, jobs: int | None = None
) -> Iterator[tuple[int, dict]]:
    """Yield ``(index, metrics)`` as scenarios finish (any order when run in parallel)."""
    jobs = max(1, min(jobs or os.cpu_count() or 1, len(scenarios)))
    if jobs == 1:
        for i, sc in enumerate(scenarios):
            progress = _tty_progress(sc.name)
            metrics = run_one(sc, out_dir, progress)
            if progress is not None:
                sys.stderr.write("\r\033[K")
            yield i, metrics
        return
    with ProcessPoolExecutor(max_workers=jobs) as pool:
        futures = {pool.submit(run_one, sc, out_dir): i for i, sc in enumerate(scenarios)}
        from concurrent.futures import as_completed

        for fut in as_completed(futures):
            yield futures[fut], fut.result()


def summary_line(k: int, n: int, metrics: dict, t0: float) -> str:
    """One line per finished scenario, with elapsed time and an estimate of what is left."""
    elapsed = time.perf_counter() - t0
    eta = elapsed / k * (n - k)
    return (
        f"[{k:>{len(str(n))}}/{n}] {metrics['scenario']:<34} {metrics['controller']:<13} "
        f"{metrics['disturbance']:<6} rmse {metrics['rmse_rad']:.3e} rad  "
        f"max {metrics['max_abs_error_rad']:.3e} rad  {metrics['wall_time_s']:5.1f} s"
        + (f"  (eta {eta:4.0f} s)" if k < n else "")
    )
