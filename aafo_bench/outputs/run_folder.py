"""Run folders written as a unit, and one command at a time per output folder.

A run's files (metrics.json, scenario.json, samples.npz, recording.rrd) are written into
a hidden staging folder beside their final place, ``DIR/.<name>.tmp-<pid>-<token>``, and
moved into place in one step once all of them are complete: on Linux an atomic exchange
with the previous folder (``renameat2(RENAME_EXCHANGE)``), elsewhere two renames. A folder
under its final name is therefore always one complete run, and never a mixture of a new
run's metrics with an old run's samples or recording. An interrupted or failed command
leaves the previous complete folder; its staging folder is removed, or, after a
``kill -9``, by the next command into the same ``DIR``.

A command holds ``DIR/.aafo-bench.lock`` (``flock``) while it writes there; a second one
exits 2 saying who holds it. The kernel releases the lock when the holder dies. A command
removes its staging folders when it ends, however it ends (Ctrl-C, SIGTERM, a failure);
after a ``kill -9`` the next command into ``DIR`` does. The lock file itself stays: it is
empty of meaning once no process holds it.
"""

from __future__ import annotations

import contextlib
import ctypes
import ctypes.util
import errno
import json
import os
import secrets
import shutil
import sys
import time
from pathlib import Path

LOCK = ".aafo-bench.lock"
_STAGING = ".tmp-"
_AT_FDCWD = -100
_RENAME_EXCHANGE = 2


class OutputBusy(Exception):
    """Another command is writing into the same output folder (invalid input, exit 2)."""


def staging_dir(out_dir: Path, name: str) -> Path:
    """A fresh staging folder for run ``name`` under ``out_dir`` (created)."""
    path = out_dir / f".{name}{_STAGING}{os.getpid()}-{secrets.token_hex(4)}"
    path.mkdir(parents=True)
    return path


def _exchange(a: Path, b: Path) -> bool:
    """Swap two paths atomically (Linux ``renameat2``); False where it is not available."""
    if not sys.platform.startswith("linux"):
        return False
    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6", use_errno=True)
        fn = libc.renameat2
    except (OSError, AttributeError):
        return False
    fn.argtypes = [ctypes.c_int, ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p, ctypes.c_uint]
    if fn(_AT_FDCWD, os.fsencode(a), _AT_FDCWD, os.fsencode(b), _RENAME_EXCHANGE) == 0:
        return True
    err = ctypes.get_errno()
    if err in (errno.ENOSYS, errno.EINVAL, errno.ENOTSUP):  # old kernel or file system
        return False
    raise OSError(err, os.strerror(err), str(b))


def finalize(staging: Path, final: Path) -> None:
    """Move a complete staging folder to ``final``, replacing what was there in one step."""
    if not final.exists() and not final.is_symlink():
        os.rename(staging, final)
        return
    if final.is_dir() and not final.is_symlink() and _exchange(staging, final):
        shutil.rmtree(staging, ignore_errors=True)  # it now holds the previous run
        return
    aside = final.with_name(f".{final.name}{_STAGING}old-{secrets.token_hex(4)}")
    os.rename(final, aside)
    os.rename(staging, final)
    shutil.rmtree(aside, ignore_errors=True)


def discard(staging: Path | None) -> None:
    """Remove a staging folder (its run failed or was interrupted)."""
    if staging is not None:
        shutil.rmtree(staging, ignore_errors=True)


def clean_stale(out_dir: Path) -> list[Path]:
    """Remove staging folders and temporary files left by killed commands (lock held)."""
    removed = []
    if not out_dir.is_dir():
        return removed
    for p in out_dir.iterdir():
        if p.name.startswith(".") and _STAGING in p.name and p.name != LOCK:
            if p.is_dir() and not p.is_symlink():
                shutil.rmtree(p, ignore_errors=True)
            else:
                with contextlib.suppress(OSError):
                    p.unlink()
            removed.append(p)
    return removed


class OutputLock:
    """Hold ``out_dir/.aafo-bench.lock`` for the life of a command.

    Args:
        out_dir: the output folder (created if missing).
        command: what holds the lock, for the message a second command prints.

    Raises:
        OutputBusy: another live command holds it.
    """

    def __init__(self, out_dir: Path, command: str) -> None:
        self.out_dir, self.command = out_dir, command
        self._fd: int | None = None

    def __enter__(self) -> OutputLock:
        import fcntl

        # a symbolic link (dangling too) is followed: the lock and the runs go to its target
        Path(os.path.realpath(self.out_dir)).mkdir(parents=True, exist_ok=True)
        path = self.out_dir / LOCK
        fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            holder = _holder(fd)
            os.close(fd)
            raise OutputBusy(
                f"--out {self.out_dir}: another aafo-bench command is writing there ({holder}); "
                "wait for it to end or choose another --out"
            ) from None
        os.ftruncate(fd, 0)
        since = time.strftime("%Y-%m-%d %H:%M:%S")
        info = {"pid": os.getpid(), "command": self.command, "since": since}
        os.write(fd, json.dumps(info).encode())
        self._fd = fd
        clean_stale(self.out_dir)
        return self

    def __exit__(self, *exc) -> None:
        if self._fd is not None:
            # An interrupted or failed command leaves no staging folder of its own: the
            # holder's workers are stopped by now (the callers close their runs first).
            clean_stale(self.out_dir)
            os.close(self._fd)  # releases the flock; the file stays for the next command
            self._fd = None


def _holder(fd: int) -> str:
    try:
        info = json.loads(os.pread(fd, 4096, 0).decode() or "{}")
        return f"pid {info['pid']}, `{info['command']}`, since {info['since']}"
    except (OSError, ValueError, KeyError, TypeError):
        return "a process that did not say who it is"
