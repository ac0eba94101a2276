"""What ``report`` is given: run folders and sweep folders, found under its paths, and the
names their outputs get, one file per run.

A run folder holds ``metrics.json``; a sweep folder holds ``sweep.json`` and
``sweep.csv`` (``aafo-bench sweep``). A path is either, or a folder searched for them
(hidden folders, such as the staging folders of a run being written, are skipped). A run's
figure is named by its folder's path relative to the path it was found under, so two runs
of one scenario in two folders get two files; where two runs found under different paths
would still share a name, enough of their folders' parents are added to tell them apart.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path

from aafo_bench.scenario.loader import InputError
from aafo_bench.text import safe

SWEEP_FILES = ("sweep.json", "sweep.csv")
MAX_DEPTH = 8  # folders below a path that are searched for runs


def is_run(path: Path) -> bool:
    return (path / "metrics.json").exists()


def is_sweep(path: Path) -> bool:
    return all((path / f).is_file() for f in SWEEP_FILES)


@dataclass
class Found:
    """Runs and sweeps found, each with its name (its path relative to its argument)."""

    runs: list[tuple[Path, tuple[str, ...]]] = field(default_factory=list)
    sweeps: list[tuple[Path, tuple[str, ...]]] = field(default_factory=list)


def _absolute(path: Path) -> Path:
    """``path`` made absolute with ``..`` removed, symbolic links kept (their names)."""
    return Path(os.path.abspath(path))


def _own_name(path: Path) -> tuple[str, ...]:
    return (_absolute(path).name or "run",)


def discover(paths: list[Path], sweeps: bool = True) -> Found:
    """The run folders (and, with ``sweeps``, the sweep folders) among and under ``paths``.

    A sweep folder is not searched for its points' runs when ``sweeps`` is set: ``report``
    draws a sweep as a sweep. The same folder given twice is found once.

    Raises:
        InputError: a path that does not exist, holds no run, or a run without samples.npz.
    """
    found, problems, seen = Found(), [], set()

    def add(kind: list, folder: Path, name: tuple[str, ...]) -> None:
        key = folder.resolve()
        if key not in seen:
            seen.add(key)
            kind.append((folder, name))

    def walk(folder: Path, rel: tuple[str, ...], depth: int, visited: set[Path]) -> int:
        n = 0
        try:
            children = sorted(d for d in folder.iterdir() if d.is_dir())
        except OSError:
            return 0
        for d in children:
            if d.name.startswith("."):
                continue
            if is_run(d):
                add(found.runs, d, (*rel, d.name))
                n += 1
            elif sweeps and is_sweep(d):
                add(found.sweeps, d, (*rel, d.name))
                n += 1
            elif depth < MAX_DEPTH and d.resolve() not in visited:
                n += walk(d, (*rel, d.name), depth + 1, visited | {d.resolve()})
        return n

    for p in paths:
        if is_run(p):
            add(found.runs, p, _own_name(p))
        elif sweeps and is_sweep(p):
            add(found.sweeps, p, _own_name(p))
        elif p.is_dir():
            if not walk(p, (), 1, {p.resolve()}):
                problems.append(f"{p}: holds no run (no metrics.json in it or its subfolders)")
        elif p.exists():
            problems.append(f"{p}: not a run folder (expected DIR/<name> with metrics.json)")
        else:
            problems.append(f"{p}: no such folder")
    for run, _ in found.runs:
        if not (run / "samples.npz").exists():
            problems.append(
                f"{run}: no samples.npz (written by `aafo-bench run` since recordings "
                "were added; run the scenario again)"
            )
    if problems:
        raise InputError(safe("\n".join(problems)))
    return found


def unique_names(items: list[tuple[Path, tuple[str, ...]]]) -> list[tuple[str, ...]]:
    """Each item's name, lengthened by its folder's parents where two names are the same.

    Args:
        items: ``(folder, name)``, the name being the folder's last parts.
    """
    full = [_absolute(folder).parts[1:] for folder, _ in items]
    size = [len(name) for _, name in items]
    while True:
        names = [f[-k:] for f, k in zip(full, size, strict=True)]
        groups: dict[tuple[str, ...], list[int]] = {}
        for i, name in enumerate(names):
            groups.setdefault(name, []).append(i)
        clashes = [ix for ix in groups.values() if len(ix) > 1]
        grown = False
        for ix in clashes:
            for i in ix:
                if size[i] < len(full[i]):
                    size[i] += 1
                    grown = True
        if not clashes or not grown:
            return names


def figure_paths(runs: list[tuple[Path, tuple[str, ...]]], out: Path) -> list[Path]:
    """Where each run's figure goes: ``out/<name>.png``, a nested name in subfolders."""
    return [
        out.joinpath(*name[:-1], name[-1] + ".png") for name in unique_names(runs)
    ]  # fmt: skip


def sweep_dirs(sweeps: list[tuple[Path, tuple[str, ...]]], out: Path) -> list[Path]:
    """Where each sweep's figures go: ``out`` itself for one sweep, else ``out/<name>``."""
    if len(sweeps) == 1:
        return [out]
    return [out.joinpath(*name) for name in unique_names(sweeps)]
