"""Running a sweep's missing points: on local processes, or on a Dask cluster.

Either way each point's folder is written as a unit under the sweep's folder (staging,
then one rename), by this process only. The numbers do not depend on the executor: a
point is the same scenario run by the same code, with BLAS on one thread.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Callable
from pathlib import Path

from aafo_bench.loop.execute import run_many
from aafo_bench.outputs.files import OutputError, write_bytes_atomic
from aafo_bench.outputs.run_folder import discard, finalize, staging_dir
from aafo_bench.sweep.points import Point


class SweepError(RuntimeError):
    """A point could not be run or written (a worker lost, a full disk): exit 1."""


def run_local(points: list[Point], out: Path, jobs: int | None, recorder, progress) -> None:
    """The points on this machine's processes (``loop.execute.run_many``)."""
    runs = run_many(
        [p.scenario for p in points], out, jobs,
        sources=[p.source for p in points], recorder=recorder,
    )  # fmt: skip
    try:
        for i, metrics in runs:
            progress(points[i], metrics)
    finally:
        runs.close()  # interrupted: the workers stop before the lock is let go


def run_dask(
    points: list[Point], out: Path, address: str, record: bool, progress, retries: int = 2
) -> None:
    """The points on the Dask cluster at ``address`` (``dask scheduler``/``dask worker``).

    Raises:
        SweepError: the scheduler cannot be reached, or a point failed on every retry.
    """
    from distributed import Client, as_completed

    from aafo_bench import plugins
    from aafo_bench.sweep.remote import Task, run_task

    shipped = tuple(plugins.loaded_files())
    try:
        client = Client(address, timeout="15s")
    except (OSError, TimeoutError) as exc:
        raise SweepError(f"--scheduler {address}: cannot reach the scheduler ({exc})") from None
    by_key = {f"aafo-bench-{p.id}": p for p in points}
    errors = []
    try:
        futures = [
            client.submit(run_task, Task(p.scenario.model_dump(), shipped, record, p.source),
                          key=key, retries=retries, pure=False)
            for key, p in by_key.items()
        ]  # fmt: skip
        for fut in as_completed(futures):
            point = by_key[fut.key]
            try:
                done = fut.result()
            except Exception as exc:  # the worker raised or died on every retry
                errors.append(f"point {point.id} ({point.name}): {type(exc).__name__}: {exc}")
                continue
            _place(out, point, done["files"], errors)
            progress(point, done["metrics"])
    except BaseException:
        client.cancel(futures)
        raise
    finally:
        client.close()
    if errors:
        raise SweepError("\n".join(errors))


def _place(out: Path, point: Point, files: dict[str, bytes], errors: list[str]) -> None:
    stage = None
    try:
        stage = staging_dir(out, point.name)
        for name, data in files.items():
            write_bytes_atomic(stage / name, data)
        finalize(stage, out / point.name)
    except (OSError, OutputError) as exc:
        discard(stage)
        errors.append(str(exc) if isinstance(exc, OutputError)
                      else f"cannot write {out / point.name}: {exc.strerror or exc}")  # fmt: skip


def progress_bar(total: int, quiet: bool, stream=sys.stderr) -> Callable:
    """A progress line: points done, failed, elapsed and an estimate of what is left."""
    t0 = time.perf_counter()
    state = {"done": 0, "failed": 0, "last": 0.0}
    tty = stream.isatty()

    def show(point: Point, metrics: dict) -> None:
        state["done"] += 1
        state["failed"] += metrics.get("status", "ok") != "ok"
        done, now = state["done"], time.perf_counter()
        if quiet or (not tty and now - state["last"] < 5.0 and done < total):
            return
        state["last"] = now
        elapsed = now - t0
        eta = elapsed / done * (total - done)
        width = 30
        bar = "#" * round(width * done / total) + "-" * (width - round(width * done / total))
        line = (f"[{bar}] {done}/{total} points, {state['failed']} failed, {elapsed:.0f} s"
                + (f", about {eta:.0f} s left" if done < total else ""))  # fmt: skip
        stream.write(("\r\033[K" + line) if tty else line + "\n")
        if tty and done == total:
            stream.write("\n")
        stream.flush()

    return show
