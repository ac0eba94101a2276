"""Files written so that no reader ever sees half of one, and the rules of where they go.

A regular file (or a new one) is written under a temporary name in its folder and renamed
over its final name, so the final name holds either the old file or the whole new one;
the temporary file is removed on any error (a full disk included). A symbolic link is
written through, to its target (created if the link dangles). A device, a FIFO or this
process's own standard output is written directly (a rename would replace it).

Every failure is an ``OutputError`` naming the path and the system's reason, e.g.
``cannot write runs/x/samples.npz: No space left on device``; ``file_problem`` and
``folder_problem`` say before anything runs why a path could not be written.
"""

from __future__ import annotations

import itertools
import json
import os
import stat
import sys
from collections.abc import Callable
from pathlib import Path
from typing import IO, Any

import numpy as np

from aafo_bench.text import safe

_serial = itertools.count()


class OutputError(Exception):
    """An output that cannot be written: the path and why."""


def _fail(path: Path, exc: BaseException) -> OutputError:
    why = exc.strerror if isinstance(exc, OSError) and exc.strerror else str(exc)
    return OutputError(safe(f"cannot write {path}: {why}"))


def _own_stream(st: os.stat_result):
    """This process's stdout or stderr when ``st`` is the file behind it, else None."""
    for stream in (sys.stdout, sys.stderr):
        try:
            own = os.fstat(stream.fileno())
        except (AttributeError, OSError, ValueError):
            continue
        if (own.st_dev, own.st_ino) == (st.st_dev, st.st_ino):
            return stream
    return None


def write_with(path: Path, write: Callable[[IO[bytes]], None]) -> None:
    """Write ``path`` by calling ``write`` on a binary file, as the module says.

    Raises:
        OutputError: the path cannot be written, or writing failed (nothing is left
            under a temporary name, and the final name holds no partial file).
    """
    path = Path(path)
    try:
        st = os.stat(path)
    except FileNotFoundError:
        st = None  # a new file, or a symbolic link to one
    except OSError as exc:
        raise _fail(path, exc) from None
    if st is not None and stat.S_ISDIR(st.st_mode):
        raise OutputError(safe(f"cannot write {path}: it is a folder"))
    stream = _own_stream(st) if st is not None else None
    if stream is not None:  # in order with what the command prints there
        try:
            stream.flush()
            buffer = stream.buffer
            write(buffer)
            buffer.flush()
        except BrokenPipeError:
            raise  # the reader went away: the command line's own business (cli.main)
        except OSError as exc:
            raise _fail(path, exc) from None
        return
    if st is not None and not stat.S_ISREG(st.st_mode):  # a device, a FIFO
        try:
            with open(path, "wb") as f:
                write(f)
        except OSError as exc:
            raise _fail(path, exc) from None
        return
    _write_atomic(path, Path(os.path.realpath(path)), write)


def _write_atomic(path: Path, target: Path, write: Callable[[IO[bytes]], None]) -> None:
    tmp = target.with_name(f".{target.name[:80]}.{os.getpid()}.{next(_serial)}.tmp")
    try:
        target.parent.mkdir(parents=True, exist_ok=True)
        fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666)
    except OSError as exc:
        raise _fail(path, exc) from None
    try:
        with os.fdopen(fd, "wb") as f:
            write(f)
        os.replace(tmp, target)
    except BaseException as exc:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        if isinstance(exc, OSError):
            raise _fail(path, exc) from None
        raise


def png(fig, dpi: float | None = None) -> bytes:
    """A matplotlib figure as PNG bytes (to write with ``write_bytes_atomic``)."""
    import io

    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi)
    return buf.getvalue()


def write_bytes_atomic(path: Path, data: bytes) -> None:
    """Write ``data`` to ``path`` (atomically for a regular file; see ``write_with``)."""
    write_with(path, lambda f: f.write(data))


def _safe_strings(value: Any) -> Any:
    """``value`` with every string made encodable (``text.safe``), for JSON."""
    if isinstance(value, str):
        return safe(value)
    if isinstance(value, dict):
        return {_safe_strings(k): _safe_strings(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_safe_strings(v) for v in value]
    return value


def write_json_atomic(path: Path, payload: Any) -> None:
    """Write strict JSON (RFC 8259: no NaN or Infinity; a non-finite number is an error).

    Raises:
        OutputError: a value has no JSON form, or the file cannot be written.
    """
    try:
        text = json.dumps(_safe_strings(payload), indent=2, sort_keys=False, allow_nan=False)
    except ValueError as exc:  # NaN or Infinity, which JSON has no word for
        raise OutputError(f"cannot write {safe(str(path))}: {exc}") from None
    write_bytes_atomic(path, (text + "\n").encode("utf-8"))


def write_text_atomic(path: Path, text: str) -> None:
    """Write text as UTF-8 (a file name's undecodable byte is spelled ``\\xff``)."""
    write_bytes_atomic(path, safe(text).encode("utf-8"))


def write_samples(path: Path, samples: dict[str, np.ndarray]) -> None:
    """The samples dict as an ``.npz`` file (one array per signal), streamed to the file."""
    arrays = {k: np.asarray(v) for k, v in samples.items()}
    write_with(path, lambda f: np.savez(f, **arrays))


# What can be written where: checked before anything runs.


def _probe(folder: Path, cache: dict[Path, str | None]) -> str | None:
    """Why no file can be created in the existing ``folder`` (by trying), or None."""
    key = Path(os.path.realpath(folder))
    if key not in cache:
        probe = key / f".aafo-bench-probe.{os.getpid()}.{next(_serial)}"
        try:
            os.close(os.open(probe, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600))
            os.unlink(probe)
            cache[key] = None
        except OSError as exc:
            cache[key] = f"cannot create files in {folder} ({exc.strerror})"
    return cache[key]


def _under(path: Path, cache: dict[Path, str | None], what: str) -> str | None:
    """Why ``path`` (absent) cannot be made: its nearest existing ancestor, found through
    symbolic links as the writers follow them."""
    ancestor = Path(os.path.realpath(path)).parent
    while not os.path.lexists(ancestor) and ancestor != ancestor.parent:
        ancestor = ancestor.parent
    if not ancestor.is_dir():
        return f"cannot create a {what} under {ancestor}: it is not a folder"
    return _probe(ancestor, cache)


def _new(path: Path, cache: dict[Path, str | None], what: str) -> str | None:
    """Why the absent ``path`` (or the absent target of a symbolic link) cannot be made."""
    why = _under(path, cache, what)
    if why is not None and os.path.islink(path):
        return f"is a symbolic link to {os.path.realpath(path)}, which cannot be made: {why}"
    return why


def _stat(path: Path) -> tuple[os.stat_result | None, str | None]:
    try:
        return os.stat(path), None
    except (FileNotFoundError, NotADirectoryError):
        return None, None
    except OSError as exc:
        return None, f"cannot use it ({exc.strerror})"


def file_problem(path: Path, cache: dict[Path, str | None] | None = None) -> str | None:
    """Why ``write_with`` could not write ``path``, or None; writes nothing that stays.

    Args:
        path: the output file.
        cache: shared between calls, so that each folder is tried once.
    """
    cache = {} if cache is None else cache
    st, why = _stat(path)
    if why is not None:
        return why
    if st is None:
        return _new(path, cache, "file")
    if stat.S_ISDIR(st.st_mode):
        return "is a folder, expected a file name"
    if stat.S_ISREG(st.st_mode):
        return _probe(Path(os.path.realpath(path)).parent, cache)
    if stat.S_ISSOCK(st.st_mode):
        return "is a socket, not a file"
    if not os.access(path, os.W_OK):  # a device or a FIFO, written directly
        return "is not writable"
    return None


def folder_problem(path: Path, cache: dict[Path, str | None] | None = None) -> str | None:
    """Why files could not be written in the folder ``path`` (made if need be), or None."""
    cache = {} if cache is None else cache
    st, why = _stat(path)
    if why is not None:
        return why
    if st is None:
        return _new(path, cache, "folder")
    if not stat.S_ISDIR(st.st_mode):
        return "exists and is not a folder"
    return _probe(path, cache)
