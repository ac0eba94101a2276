"""``aafo-bench report SWEEP_DIR``: each metric of a sweep drawn against each swept key, and
the sweep's summary table.

One figure per metric, ``sweep_<metric>.png``, with a panel per swept key (``seed``
aside). Against a grid key, each line is a base scenario (and a value of each other grid
key that varies on its own), the median over the seeds and Monte Carlo samples at each
value with their 10-90 % band; against a Monte Carlo key, every point is a dot, with the
median of each tenth of the key's range as a line. With two numeric keys, a map per base
puts the points in their plane, coloured by the metric. Failed points are crosses at the
foot of each panel (at their key's value), counted in the title; ``--mark`` names points
of the plane (the paper's PME1 and PME2) drawn on every panel. ``sweep.md`` is the table
(``sweep_summary``). The artists carry ``gid``s (``median:<line>``, ``band:<line>``,
``points:<line>``, ``trend:<line>``, ``failed:<line>``, ``map:<base>``, ``mark:<label>``)
so what a figure shows can be read back from it.
"""

from __future__ import annotations

import json
import math
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from aafo_bench.outputs.sweep_data import Sweep, SweepPoint, check_metrics
from aafo_bench.outputs.sweep_summary import (
    axis_label,
    band,
    counts,
    failed,
    groups,
    markdown,
    ok,
    unit,
    value_text,
)
from aafo_bench.scenario.loader import InputError
from aafo_bench.text import cut, safe

DPI = 100
PANEL_IN = (5.0, 3.6)
MAX_COLUMNS = 3
TREND_MIN = 20  # points of a line in a Monte Carlo panel before its binned median is drawn
TREND_BINS = 10
SUMMARY = "sweep.md"
_UNSAFE = re.compile(r"[^A-Za-z0-9_.-]")


@dataclass(frozen=True)
class Mark:
    """A named point of the swept keys' space, drawn on the figures (``--mark``)."""

    label: str
    at: dict[str, float]


def parse_mark(text: str) -> Mark:
    """``LABEL:KEY=V[,KEY=V...]``, e.g. ``PME1:plant.true_inertia_scale=1.33``."""
    label, sep, rest = text.partition(":")
    at: dict[str, float] = {}
    for item in rest.split(",") if sep else []:
        key, eq, value = item.partition("=")
        try:
            number = float(value)
        except ValueError:
            number = math.nan
        if not eq or not key.strip() or not math.isfinite(number):
            at = {}
            break
        at[key.strip()] = number
    if not label.strip() or not at:
        raise InputError(safe(f"--mark {cut(text, 80)}: expected LABEL:KEY=NUMBER[,KEY=NUMBER]"))
    return Mark(label.strip(), at)


def check(sweep: Sweep, metrics: list[str], marks: list[Mark]) -> None:
    """``--metric`` names and ``--mark`` keys against the sweep, or one ``InputError``."""
    problems = check_metrics(sweep, metrics)
    for m in marks:
        for key in m.at:
            if key not in sweep.keys or not sweep.numeric_key(key):
                problems.append(
                    safe(f"--mark {cut(m.label, 40)}: {cut(key, 60)} is not a numeric swept "
                         f"key of {sweep.folder} (its keys: {', '.join(sweep.keys) or 'none'})")
                )  # fmt: skip
    if problems:
        raise InputError("\n".join(problems))


def file_name(metric: str) -> str:
    return f"sweep_{_UNSAFE.sub('_', metric)}.png"


class _Colours:
    """One colour per line label, the same in every panel of a figure."""

    def __init__(self) -> None:
        from matplotlib import colormaps

        self.cycle = colormaps["tab10"].colors
        self.given: dict[str, tuple] = {}

    def __call__(self, label: str) -> tuple:
        return self.given.setdefault(label, self.cycle[len(self.given) % len(self.cycle)])


def _dependent(sweep: Sweep, key: str, other: str) -> bool:
    """Whether ``other`` takes one value per value of ``key`` (zipped, or Monte Carlo)."""
    seen: dict[str, str] = {}
    for p in sweep.points:
        k = json.dumps(p.values.get(key), sort_keys=True)
        o = json.dumps(p.values.get(other), sort_keys=True)
        if seen.setdefault(k, o) != o:
            return False
    return True


def _wide(sweep: Sweep, key: str) -> bool:
    """Whether a numeric key's values are positive and span two decades or more (log x)."""
    if not sweep.numeric_key(key):
        return False
    xs = [float(p.values[key]) for p in sweep.points]
    return min(xs) > 0 and max(xs) >= 100 * min(xs)


def _label(sweep: Sweep, group: tuple, keys: list[str]) -> str:
    base = sweep.base_labels.get(group[0], group[0])
    parts = [f"{k}={value_text(json.loads(v))}" for k, v in zip(keys, group[1:], strict=True)]
    return ", ".join([base, *parts]) if parts else base


def _x(sweep: Sweep, key: str | None) -> tuple[dict[str, float], list[str] | None]:
    """Each point's x in a key's panel; tick labels when the key's values are categories
    (or when there is no key: the bases)."""
    if key is None:
        bases = sweep.bases
        return {p.id: float(bases.index(p.base)) for p in sweep.points}, [
            sweep.base_labels.get(b, b) for b in bases
        ]
    if sweep.numeric_key(key):
        return {p.id: float(p.values[key]) for p in sweep.points}, None
    cats = list(dict.fromkeys(json.dumps(p.values.get(key), sort_keys=True) for p in sweep.points))
    return {
        p.id: float(cats.index(json.dumps(p.values.get(key), sort_keys=True))) for p in sweep.points
    }, [value_text(json.loads(c)) for c in cats]


def _failed_crosses(ax, pts: list[SweepPoint], x: dict[str, float], colour, label: str,
                    row: int) -> None:  # fmt: skip
    bad = [x[p.id] for p in pts if failed(p)]
    if bad:  # at the foot of the panel, which is widened to hold them
        ax.update_datalim([(v, 0.0) for v in bad], updatey=False)
        y = 0.03 + 0.04 * (row % 6)  # each line's crosses a little above the last's
        ax.scatter(bad, [y] * len(bad), marker="x", s=40, color=colour, lw=1.5, clip_on=False,
                   transform=ax.get_xaxis_transform(), zorder=5, gid=f"failed:{label}")  # fmt: skip


def _band_panel(ax, sweep, metric, key, colours) -> None:
    scale = unit(metric)[0]
    x, ticks = _x(sweep, key)
    others = [k for k in sweep.grid if k != key and not _dependent(sweep, key, k)]
    groups_ = groups(sweep, others)
    dodge = 0.08 if ticks is not None and len(groups_) > 1 else 0.0
    for i, (group, pts) in enumerate(groups_.items()):
        label = _label(sweep, group, others)
        colour = colours(label)
        shift = dodge * (i - (len(groups_) - 1) / 2)
        by_x: dict[float, list[float]] = {}
        for p in pts:
            v = p.value(metric)
            if ok(p) and v is not None:
                by_x.setdefault(x[p.id], []).append(v * scale)
        xs = sorted(by_x)
        stats = [band(np.array(by_x[v])) for v in xs]
        med = [s[0] for s in stats]
        lo, hi = [s[1] for s in stats], [s[2] for s in stats]
        xd = [v + shift for v in xs]
        line = ticks is None and len(xs) > 1
        ax.plot(xd, med, marker="o", ms=4, lw=1.4 if line else 0, color=colour, label=label,
                gid=f"median:{label}")  # fmt: skip
        if any(len(by_x[v]) > 1 for v in xs):
            if line:
                ax.fill_between(xd, lo, hi, color=colour, alpha=0.2, lw=0, gid=f"band:{label}")
            else:
                ax.vlines(xd, lo, hi, color=colour, lw=3, alpha=0.4, gid=f"band:{label}")
        few = [(v + shift, y) for v in xs if len(by_x[v]) < 5 for y in by_x[v]]
        if few and any(len(by_x[v]) > 1 for v in xs):
            ax.scatter(*zip(*few, strict=True), s=8, color=colour, alpha=0.6,
                       gid=f"points:{label}")  # fmt: skip
        _failed_crosses(ax, pts, {k: v + shift for k, v in x.items()}, colour, label, i)
    if ticks is not None:
        ax.set_xticks(range(len(ticks)), [cut(t, 30) for t in ticks], fontsize=8)


def _scatter_panel(ax, sweep, metric, key, colours) -> None:
    scale = unit(metric)[0]
    x, _ = _x(sweep, key)
    for i, (group, pts) in enumerate(groups(sweep, sweep.grid).items()):
        label = _label(sweep, group, sweep.grid)
        colour = colours(label)
        good = [(x[p.id], v * scale) for p in pts if ok(p) and (v := p.value(metric)) is not None]
        if good:
            xs, ys = (np.array(a) for a in zip(*good, strict=True))
            ax.scatter(xs, ys, s=9, color=colour, alpha=0.55, lw=0, label=label,
                       gid=f"points:{label}")  # fmt: skip
            if xs.size >= TREND_MIN:
                tx, ty = trend(xs, ys)
                ax.plot(tx, ty, color=colour, lw=1.6, gid=f"trend:{label}")
        _failed_crosses(ax, pts, x, colour, label, i)


def trend(xs: np.ndarray, ys: np.ndarray, bins: int = TREND_BINS):
    """The median of x and of y in each tenth of the points, ordered by x."""
    order = np.argsort(xs, kind="stable")
    parts = np.array_split(order, bins)
    return (np.array([np.median(xs[p]) for p in parts if p.size]),
            np.array([np.median(ys[p]) for p in parts if p.size]))  # fmt: skip


def _marks_1d(ax, key: str | None, marks: list[Mark]) -> None:
    for m in marks:
        if key in m.at:
            ax.axvline(m.at[key], color="0.25", ls=":", lw=1.0, gid=f"mark:{m.label}")
            ax.text(m.at[key], 0.98, f" {m.label}", transform=ax.get_xaxis_transform(),
                    va="top", ha="left", fontsize=8, color="0.25")  # fmt: skip


def _maps(subfig, sweep: Sweep, metric: str, keys: list[str], marks: list[Mark]) -> None:
    """Per base, the points in the plane of two numeric keys, coloured by the metric (the
    median over seeds where points share a place)."""
    from matplotlib.colors import Normalize

    scale = unit(metric)[0]
    bases = sweep.bases
    axes = subfig.subplots(1, len(bases), squeeze=False)[0]
    cells = {}
    for base in bases:
        at: dict[tuple[float, float], list[float]] = {}
        for p in sweep.points:
            v = p.value(metric)
            if p.base == base and ok(p) and v is not None:
                at.setdefault((p.values[keys[0]], p.values[keys[1]]), []).append(v * scale)
        cells[base] = at
    every = [float(np.median(v)) for at in cells.values() for v in at.values()]
    norm = Normalize(min(every), max(every)) if every else Normalize(0, 1)
    image = None
    for ax, base in zip(axes, bases, strict=True):
        at = cells[base]
        label = sweep.base_labels.get(base, base)
        if at:
            xy = np.array(list(at))
            c = [float(np.median(v)) for v in at.values()]
            image = ax.scatter(xy[:, 0], xy[:, 1], c=c, norm=norm, cmap="viridis", s=16,
                               lw=0, gid=f"map:{label}")  # fmt: skip
        bad = [p for p in sweep.points if p.base == base and failed(p)]
        if bad:
            ax.scatter([p.values[keys[0]] for p in bad], [p.values[keys[1]] for p in bad],
                       marker="x", color="tab:red", s=40, gid=f"failed:{label}")  # fmt: skip
        for m in marks:
            if all(k in m.at for k in keys):
                ax.scatter([m.at[keys[0]]], [m.at[keys[1]]], marker="*", s=180, color="white",
                           edgecolor="black", lw=1.0, zorder=6, gid=f"mark:{m.label}")  # fmt: skip
                ax.annotate(m.label, (m.at[keys[0]], m.at[keys[1]]), xytext=(6, 4),
                            textcoords="offset points", fontsize=8)  # fmt: skip
        ax.set_title(cut(label, 60), fontsize=9)
        ax.set_xlabel(keys[0], fontsize=8)
        ax.set_ylabel(keys[1], fontsize=8)
        ax.grid(True, lw=0.3)
    if image is not None:
        subfig.colorbar(image, ax=list(axes), label=axis_label(metric), shrink=0.9)


def figure(sweep: Sweep, metric: str, marks: list[Mark] = (), title: str = ""):
    """A metric against every swept key (a ``matplotlib.figure.Figure``, no pyplot state)."""
    from matplotlib.figure import Figure
    from matplotlib.lines import Line2D

    keys: list[str | None] = list(sweep.keys) or [None]
    cols = min(len(keys), MAX_COLUMNS)
    rows = math.ceil(len(keys) / cols)
    plane = [k for k in sweep.keys if sweep.numeric_key(k)]
    maps = len(sweep.keys) == 2 and len(plane) == 2
    width = PANEL_IN[0] * max(cols, len(sweep.bases) if maps else 1)
    height = PANEL_IN[1] * (rows + maps) + 0.9
    fig = Figure(figsize=(width, height), dpi=DPI, layout="constrained")
    top, bottom = fig.subfigures(2, 1, height_ratios=[rows, 1]) if maps else (fig, None)
    axes = top.subplots(rows, cols, squeeze=False).ravel()
    colours = _Colours()
    for ax, key in zip(axes, keys, strict=False):
        if key in sweep.sampled:
            _scatter_panel(ax, sweep, metric, key, colours)
        else:
            _band_panel(ax, sweep, metric, key, colours)
        _marks_1d(ax, key, marks)
        if key is not None and _wide(sweep, key):
            ax.set_xscale("log")
        ax.set_xlabel((key or "base") + (" (Monte Carlo)" if key in sweep.sampled else ""))
        ax.set_ylabel(axis_label(metric))
        ax.grid(True, lw=0.3)
    for ax in axes[len(keys) :]:
        ax.set_visible(False)
    if maps:
        _maps(bottom, sweep, metric, plane, marks)
    n = counts(sweep)
    handles = [Line2D([], [], color=c, marker="o", lw=1.4, label=cut(label, 80))
               for label, c in colours.given.items()]  # fmt: skip
    if n["failed"]:
        handles.append(Line2D([], [], color="0.3", marker="x", lw=0, label="failed point"))
    fig.legend(handles=handles, loc="outside lower center", ncols=min(len(handles), 4),
               fontsize=8, frameon=False)  # fmt: skip
    fig.suptitle(
        f"{axis_label(metric)} over {cut(title or sweep.folder.name, 60)}: {n['ran']} points"
        f" ran, {n['failed']} failed" + (f", {n['not run']} not run" if n["not run"] else ""),
        fontsize=11,
    )
    return fig


def outputs(
    sweep: Sweep, metrics: list[str], marks: list[Mark], out: Path, title: str
) -> dict[Path, bytes]:
    """Every file of the sweep's report, drawn in memory: ``out/sweep_<metric>.png`` per
    metric and ``out/sweep.md``."""
    from aafo_bench.outputs.files import png

    files: dict[Path, bytes] = {}
    for metric in metrics:
        files[out / file_name(metric)] = png(figure(sweep, metric, marks, title), DPI)
    files[out / SUMMARY] = markdown(sweep, metrics, title).encode("utf-8")
    return files
