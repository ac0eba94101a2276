"""A sweep folder read back for ``report``: ``sweep.json`` and ``sweep.csv``, checked and
joined point by point.

The manifest (``sweep.json``) lists every point of the sweep with its base scenario and its
swept values, whether it ran or not; the table (``sweep.csv``) has a row per point that
ran, with its status and its metrics. A point of the manifest without a row has not run
(the sweep was stopped; running it again resumes it). The Monte Carlo keys are those of
the command's ``--sample`` options; the other swept keys, ``seed`` aside, are the grid.
Every problem is an ``InputError`` naming the file, so ``report`` exits 2 before it writes.
"""

from __future__ import annotations

import csv
import io
import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from aafo_bench.outputs.run_files import read_json
from aafo_bench.scenario.loader import InputError, dotted
from aafo_bench.text import cut, safe, short

MANIFEST, TABLE = "sweep.json", "sweep.csv"
TEXT_COLUMNS = ("point", "scenario", "status", "message")
DEFAULT_METRICS = ("rmse_rad", "max_abs_error_rad", "mean_abs_torque_nm",
                   "mean_abs_current_a", "peak_spring_torque_nm")  # fmt: skip
LABEL_METRICS = ("controller", "disturbance", "plant", "plant_variant")  # short base labels
MAX_CSV_BYTES = 512 * 2**20


@dataclass
class SweepPoint:
    """One point of the manifest, with its row of the table when it ran."""

    id: str
    scenario: str
    base: str
    values: dict[str, Any]
    status: str | None = None  # None: it has not run
    message: str = ""
    metrics: dict[str, float | None] = field(default_factory=dict)

    def value(self, metric: str) -> float | None:
        """The metric's finite value, or None (a failed point, an empty cell, NaN)."""
        v = self.metrics.get(metric)
        return v if v is not None and math.isfinite(v) else None


@dataclass
class Sweep:
    """A sweep folder: its points in the manifest's order, what was swept and how."""

    folder: Path
    command: list[str]
    keys: list[str]  # swept keys other than seed: the grid's, then the Monte Carlo ones
    sampled: list[str]  # the Monte Carlo keys among them
    points: list[SweepPoint]
    columns: list[str]  # the table's columns
    numeric: list[str]  # the columns that hold numbers (metrics, swept numbers)
    base_labels: dict[str, str] = field(default_factory=dict)

    @property
    def grid(self) -> list[str]:
        return [k for k in self.keys if k not in self.sampled]

    @property
    def bases(self) -> list[str]:
        return list(dict.fromkeys(p.base for p in self.points))

    def numeric_key(self, key: str) -> bool:
        """Whether every value of a swept key is a number (else it is drawn as categories)."""
        return all(
            isinstance(p.values.get(key), int | float) and not isinstance(p.values.get(key), bool)
            for p in self.points
        )

    def metrics(self) -> list[str]:
        """The default metrics this table has values of."""
        have = {c for c in self.numeric if any(p.value(c) is not None for p in self.points)}
        return [m for m in DEFAULT_METRICS if m in have]

    def command_text(self) -> str:
        words = ["aafo-bench", *self.command[1:]] if self.command else []
        import shlex

        return safe(shlex.join(words))


def _problem(path: Path, what: str) -> InputError:
    return InputError(safe(f"{path}: {what}"))


def sampled_keys(command: list[str]) -> list[str]:
    """The keys of the ``--sample KEY=DIST(a,b)`` options of a sweep's command line."""
    keys = []
    for i, word in enumerate(command):
        text = None
        if word == "--sample" and i + 1 < len(command):
            text = command[i + 1]
        elif word.startswith("--sample="):
            text = word.removeprefix("--sample=")
        if text is not None and "=" in text:
            keys.append(text.split("=", 1)[0].strip())
    return keys


def _manifest(folder: Path) -> tuple[list[str], list[str], list[SweepPoint]]:
    path = folder / MANIFEST
    data = read_json(path)
    if not isinstance(data, dict) or not isinstance(data.get("points"), list):
        raise _problem(path, "not a sweep manifest (an object with a list of points)")
    command = data.get("command", [])
    swept = data.get("swept", [])
    if not (isinstance(command, list) and all(isinstance(w, str) for w in command)):
        raise _problem(path, f"command: {short(command)} is not a list of words")
    if not (isinstance(swept, list) and all(isinstance(k, str) for k in swept)):
        raise _problem(path, f"swept: {short(swept)} is not a list of keys")
    points, seen = [], set()
    for i, p in enumerate(data["points"]):
        ok = isinstance(p, dict) and all(isinstance(p.get(k), str) for k in ("point", "scenario"))
        if not ok or not isinstance(p.get("values"), dict) or not isinstance(p.get("base"), str):
            raise _problem(path, f"points[{i}]: {short(p)} is not a point")
        if p["point"] in seen:
            raise _problem(path, f"points[{i}]: point {short(p['point'])} is listed twice")
        seen.add(p["point"])
        points.append(SweepPoint(p["point"], p["scenario"], p["base"], p["values"]))
    return command, swept, points


def _number(text: str) -> float | str | None:
    """A cell as a number, None when empty, or the text itself when it is not a number."""
    if text == "":
        return None
    try:
        return float(text)
    except ValueError:
        return text


def _table(folder: Path, points: list[SweepPoint]) -> tuple[list[str], list[str]]:
    """Fill each point's status, message and metrics from its row; the columns, and those
    of numbers."""
    path = folder / TABLE
    try:
        with path.open("rb") as f:
            raw = f.read(MAX_CSV_BYTES + 1)
    except OSError as exc:
        raise _problem(path, f"cannot read it ({exc.strerror or exc})") from None
    if len(raw) > MAX_CSV_BYTES:
        raise _problem(path, f"larger than {MAX_CSV_BYTES} bytes; not a table the bench wrote")
    try:
        reader = csv.reader(io.StringIO(raw.decode("utf-8"), newline=""))
        header = next(reader, [])
        rows = list(reader)
    except (UnicodeDecodeError, csv.Error) as exc:
        raise _problem(path, f"not a CSV table the bench wrote ({cut(str(exc))})") from None
    missing = [c for c in ("point", "status") if c not in header]
    if missing or len(set(header)) != len(header):
        why = f"no {', '.join(missing)} column" if missing else "a column is named twice"
        raise _problem(path, f"not a sweep table ({why})")
    by_id = {p.id: p for p in points}
    numeric = {c: True for c in header if c not in TEXT_COLUMNS}
    for n, row in enumerate(rows, start=2):
        if len(row) != len(header):
            raise _problem(path, f"line {n}: {len(row)} cells, the header has {len(header)}")
        cells = dict(zip(header, row, strict=True))
        point = by_id.get(cells["point"])
        if point is None:
            raise _problem(path, f"line {n}: point {short(cells['point'])} is not in {MANIFEST}")
        if point.status is not None:
            raise _problem(path, f"line {n}: point {short(point.id)} has a row already")
        point.status = cells["status"] or "ok"
        point.message = cells.get("message", "")
        for c in numeric:
            v = _number(cells[c])
            if isinstance(v, str):
                numeric[c] = False
            else:
                point.metrics[c] = v
    return header, [c for c, is_number in numeric.items() if is_number]


def _differ(dicts: list[dict[str, Any]], named: bool, limit: int = 3) -> list[str]:
    """Per dict, the values (``key=value`` when ``named``) of the keys whose values differ
    between them (at most ``limit`` keys, the rest counted)."""
    keys = list(dict.fromkeys(k for d in dicts for k in d))
    differ = [k for k in keys if len({json.dumps(d.get(k), sort_keys=True) for d in dicts}) > 1]
    out = []
    for d in dicts:
        words = [f"{k}={json.dumps(d.get(k))}" if named else str(d.get(k)) for k in differ]
        more = len(words) - limit
        out.append(", ".join(words[:limit]) + (f" (+{more} more)" if more > 0 else ""))
    return out


def base_labels(sweep: Sweep) -> dict[str, str]:
    """A legend per base scenario: what differs between the bases. First the short labels
    of their metrics (controller, disturbance, plant), else the scenario keys that differ
    (swept keys aside); the base's file name when its points' folders cannot be read."""
    bases = sweep.bases
    if len(bases) == 1:
        return {bases[0]: Path(bases[0]).stem}
    metrics, scenarios = {}, {}
    skip = {*sweep.keys, "seed", "name", "description"}
    for base in bases:
        for p in (p for p in sweep.points if p.base == base and p.status is not None):
            try:
                m = read_json(sweep.folder / p.scenario / "metrics.json")
                s = read_json(sweep.folder / p.scenario / "scenario.json")
            except InputError:
                continue
            if isinstance(m, dict) and isinstance(s, dict):
                metrics[base] = {k: m.get(k) for k in LABEL_METRICS}
                scenarios[base] = {k: v for k, v in dotted(s).items() if k not in skip}
                break
    labels = {b: Path(b).stem for b in bases}
    if len(metrics) == len(bases):
        short_labels = _differ([metrics[b] for b in bases], named=False)
        for texts in (short_labels, _differ([scenarios[b] for b in bases], named=True)):
            if all(texts) and len(set(texts)) == len(texts):
                labels = dict(zip(bases, texts, strict=True))
                break
    if len(set(labels.values())) < len(labels):
        labels = {b: f"{labels[b]} ({b})" for b in bases}
    return {b: safe(text) for b, text in labels.items()}


def read_sweep(folder: Path) -> Sweep:
    """A sweep folder, checked: the manifest, the table, and a legend per base.

    Raises:
        InputError: naming the file and what is wrong.
    """
    command, swept, points = _manifest(folder)
    columns, numeric = _table(folder, points)
    sampled = [k for k in sampled_keys(command) if k in swept]
    keys = [k for k in swept if k != "seed" and k not in sampled] + sampled
    sweep = Sweep(folder, command, keys, sampled, points, columns, numeric)
    sweep.base_labels = base_labels(sweep)
    return sweep


def check_metrics(sweep: Sweep, names: list[str]) -> list[str]:
    """The problems with ``--metric`` names for this sweep (one line each)."""
    problems = []
    for name in names:
        if name in sweep.numeric:
            continue
        have = ", ".join(c for c in sweep.numeric if c not in sweep.keys and c != "seed")
        why = "holds text, not numbers" if name in sweep.columns else "is not a column"
        problems.append(
            safe(f"--metric {cut(name, 60)}: {why} of {sweep.folder / TABLE} "
                 f"(its metrics: {cut(have, 300)})")
        )  # fmt: skip
    return problems
