"""The recordings' writer process: rerun imported once, recordings written beside the runs."""

from __future__ import annotations

import os
import queue
import sys
import traceback
from pathlib import Path
from typing import TYPE_CHECKING

from aafo_bench.outputs.recording import payload, write_payload
from aafo_bench.processes import child_setup, mp_context, stop

if TYPE_CHECKING:
    from aafo_bench.results import RunResult


def write_checked(path: Path, data: dict) -> None:
    """Write a recording and read it back: a recording cut short (a full disk) is an error.

    Raises:
        OSError: it could not be written whole; the message is the reason alone
            (``File too large``), the caller names the file.
    """
    try:
        write_payload(path, data)
    except OSError as exc:  # a full disk, a file-size limit: nothing is left behind
        raise OSError(exc.strerror or str(exc)) from None
    except RuntimeError as exc:  # rerun's own errors
        raise OSError(f"rerun could not encode it ({exc})") from None
    from rerun.chunk import RrdReader

    try:
        if not RrdReader(path).recordings():
            raise OSError(f"{path}: the recording holds nothing after writing")
    except Exception as exc:  # rerun reports a cut-off file in its own ways
        path.unlink(missing_ok=True)
        raise OSError(f"it could not be read back ({exc})") from None


def _writer(todo, done) -> None:
    """The writer process: import rerun at once, then write each recording it is sent."""
    child_setup()
    os.environ.setdefault("RUST_LOG", "off")  # rerun's own log lines: the bench reports
    if hasattr(os, "nice"):
        os.nice(10)  # the simulations come first
    import rerun  # noqa: F401  (while the main process loads and starts simulating)

    while (job := todo.get()) is not None:
        path, data = job
        try:
            write_checked(Path(path), data)
            done.put((path, True, ""))
        except Exception as exc:
            text = str(exc) if isinstance(exc, OSError) else traceback.format_exc()
            done.put((path, False, text))


class RecordingFailed(OSError):
    """A recording could not be written (a full disk, a file-size limit, a writer that died)."""


class Recorder:
    """Writes recordings in one separate process, started before the runs are even loaded.

    Importing rerun takes about half a second; the writer process does it while this
    process validates the scenarios and simulates, so a recording costs the run only its
    own encoding. If rerun is imported here already, recordings are written here (a fork
    of a process that runs rerun's threads would not be safe). Each recording is read back
    once written; ``completed`` reports each one as it is done.
    """

    def __init__(self) -> None:
        self._proc = None
        self._pending: set[str] = set()
        self._finished: list[tuple[str, bool, str]] = []
        if "rerun" in sys.modules:
            return
        ctx = mp_context()
        self._todo, self._done = ctx.Queue(), ctx.Queue()
        self._proc = ctx.Process(
            target=_writer, args=(self._todo, self._done), name="aafo-bench-recorder", daemon=True
        )
        self._proc.start()

    def submit(self, path: Path, result: RunResult, metrics: dict, scenario_yaml: str) -> None:
        """Queue a recording (or write it now, without a writer process)."""
        if self._proc is None:
            try:
                write_checked(Path(path), payload(result, metrics, scenario_yaml))
                self._finished.append((str(path), True, ""))
            except OSError as exc:
                self._finished.append((str(path), False, str(exc)))
            return
        self._todo.put((str(path), payload(result, metrics, scenario_yaml)))
        self._pending.add(str(path))

    def completed(self, wait: bool = False) -> list[tuple[str, bool, str]]:
        """The recordings written since the last call: ``(path, ok, message)``.

        Args:
            wait: block until every queued recording is done.

        Raises:
            RecordingFailed: the writer process died.
        """
        out, self._finished = self._finished, []
        while self._pending:
            try:
                path, ok, message = self._done.get(timeout=0.5 if wait else 0.0)
            except queue.Empty:
                if not self._proc.is_alive():
                    raise RecordingFailed(
                        f"the recording writer died (exit code {self._proc.exitcode})"
                    ) from None
                if not wait:
                    break
                continue
            self._pending.discard(path)
            out.append((path, ok, message))
        return out

    def close(self) -> None:
        """Stop the writer process; what has not been waited for is dropped."""
        if self._proc is None:
            return
        if not self._pending and self._proc.is_alive():
            self._todo.put(None)
            self._proc.join(timeout=2.0)
        self._todo.cancel_join_thread()
        self._done.cancel_join_thread()
        stop([self._proc])
        self._proc = None
