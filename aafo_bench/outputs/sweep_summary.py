"""A sweep's points grouped and summarised: the median and the 10-90 % band of each metric
over the seeds and Monte Carlo samples of each base and grid point, as a markdown table.

The failed points are counted in every table and listed with their status and message;
they never enter a median. A point that has not run yet (the sweep was stopped) is counted
as such.
"""

from __future__ import annotations

import json
from typing import Any

import numpy as np

from aafo_bench.outputs.sweep_data import Sweep, SweepPoint
from aafo_bench.text import cut, safe

BAND = (10.0, 90.0)  # percentiles of the band [%]
MAX_LISTED = 50  # failed points listed in the summary


# How a metric is shown, by the suffix of its name: (scale from SI, unit).
UNITS = {"_rad": (1e3, "1e-3 rad"), "_a": (1.0, "A"), "_nm": (1.0, "N m")}


def unit(metric: str) -> tuple[float, str]:
    """``(scale, unit)`` a metric is shown in: rad as 1e-3 rad, A, N m; else as it is."""
    return next((u for suffix, u in UNITS.items() if metric.endswith(suffix)), (1.0, ""))


def axis_label(metric: str) -> str:
    _, text = unit(metric)
    return f"{metric} [{text}]" if text else metric


def value_text(value: Any) -> str:
    """A swept value as the legends and tables show it (its JSON)."""
    if isinstance(value, float):
        return f"{value:.6g}"
    return json.dumps(value, sort_keys=True)


def ok(p: SweepPoint) -> bool:
    return p.status == "ok"


def failed(p: SweepPoint) -> bool:
    return p.status is not None and p.status != "ok"


def groups(sweep: Sweep, keys: list[str]) -> dict[tuple, list[SweepPoint]]:
    """The points by base and by their values of ``keys`` (in the manifest's order)."""
    out: dict[tuple, list[SweepPoint]] = {}
    for p in sweep.points:
        key = (p.base, *(json.dumps(p.values.get(k), sort_keys=True) for k in keys))
        out.setdefault(key, []).append(p)
    return out


def values(points: list[SweepPoint], metric: str) -> np.ndarray:
    """The metric's finite values at the points that ran and succeeded."""
    return np.array([v for p in points if ok(p) and (v := p.value(metric)) is not None])


def band(vals: np.ndarray) -> tuple[float, float, float]:
    """``(median, 10th, 90th percentile)`` of values (numpy's linear interpolation)."""
    med, lo, hi = np.percentile(vals, [50.0, *BAND])
    return float(med), float(lo), float(hi)


def _num(v: float) -> str:
    return f"{v:.3g}"


def cell(vals: np.ndarray, scale: float, n_ok: int) -> str:
    """``median [p10, p90]`` (scaled), a single value alone, ``-`` for none."""
    if vals.size == 0:
        return "-"
    if vals.size == 1:
        text = _num(vals[0] * scale)
    else:
        med, lo, hi = band(vals)
        text = f"{_num(med * scale)} [{_num(lo * scale)}, {_num(hi * scale)}]"
    return text + (f" (n={vals.size})" if vals.size < n_ok else "")


def _md(text: str) -> str:
    return safe(text).replace("|", "\\|").replace("\n", " ")


def counts(sweep: Sweep) -> dict[str, int]:
    pts = sweep.points
    return {
        "points": len(pts),
        "ran": sum(p.status is not None for p in pts),
        "failed": sum(failed(p) for p in pts),
        "not run": sum(p.status is None for p in pts),
    }


def markdown(sweep: Sweep, metrics: list[str], title: str) -> str:
    """The sweep's summary: what ran, a row per base and grid point, the failed points."""
    n = counts(sweep)
    pooled = [w for w, on in (("Monte Carlo samples", sweep.sampled), ("seeds", _seeds(sweep)))
              if on]  # fmt: skip
    lines = [f"# Sweep `{_md(title)}`", ""]
    if sweep.command:
        lines += [f"`{_md(sweep.command_text())}`", ""]
    lines += [
        f"{n['points']} points: {n['ran']} ran, {n['failed']} failed, {n['not run']} not run"
        + (" yet (run the sweep again to resume)" if n["not run"] else "") + ".",
        "Grid keys: " + (", ".join(f"`{k}`" for k in sweep.grid) or "none")
        + "; Monte Carlo keys: " + (", ".join(f"`{k}`" for k in sweep.sampled) or "none")
        + "; seeds: " + ("yes" if _seeds(sweep) else "no") + ".",
        "",
    ]  # fmt: skip
    if pooled:
        lines += [
            f"Each cell: the median [10 %, 90 %] over the row's {' and '.join(pooled)} that "
            "succeeded; failed points are counted, never in a median.",
            "",
        ]
    head = ["base", *(f"`{k}`" for k in sweep.grid), "points", "failed"]
    head += ["not run"] if n["not run"] else []
    head += [f"`{m}`" + (f" [{unit(m)[1]}]" if unit(m)[1] else "") for m in metrics]
    lines += ["| " + " | ".join(head) + " |", "|---" * len(head) + "|"]
    for key, pts in groups(sweep, sweep.grid).items():
        n_ok = sum(ok(p) for p in pts)
        row = [_md(sweep.base_labels.get(key[0], key[0]))]
        row += [_md(value_text(pts[0].values.get(k))) for k in sweep.grid]
        row += [str(sum(p.status is not None for p in pts)), str(sum(failed(p) for p in pts))]
        row += [str(sum(p.status is None for p in pts))] if n["not run"] else []
        row += [cell(values(pts, m), unit(m)[0], n_ok) for m in metrics]
        lines.append("| " + " | ".join(row) + " |")
    lines.append("")
    bad = [p for p in sweep.points if failed(p)]
    if bad:
        head = "| point | base | values | status | message |"
        lines += [f"Failed points ({len(bad)}):", "", head, "|---|---|---|---|---|"]
        for p in bad[:MAX_LISTED]:
            where = ", ".join(f"{k}={value_text(v)}" for k, v in p.values.items())
            lines.append(
                f"| `{_md(p.id)}` | {_md(sweep.base_labels.get(p.base, p.base))} | "
                f"{_md(cut(where, 200))} | {_md(p.status or '')} | {_md(cut(p.message, 200))} |"
            )
        if len(bad) > MAX_LISTED:
            lines.append(f"\n... and {len(bad) - MAX_LISTED} more (sweep.csv has them all)")
        lines.append("")
    return "\n".join(lines)


def _seeds(sweep: Sweep) -> bool:
    return any("seed" in p.values for p in sweep.points)
