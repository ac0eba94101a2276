"""``aafo-bench reproduce``: run a paper table's scenarios and set each value beside the paper's."""

from __future__ import annotations

import math
import textwrap

from aafo_bench.paper import (
    CONTROLLERS_TABLE1,
    CONTROLLERS_TABLE2,
    DISTURBANCES_TABLE1,
    DISTURBANCES_TABLE2,
    TABLE1_RMSE_RAD,
    TABLE2,
    TIMING_US,
)
from aafo_bench.scenario.loader import InputError
from aafo_bench.scenario.models import Scenario

TABLES = {
    "table1": {
        "paper": {("rmse_rad", c, d): v for (c, d), v in TABLE1_RMSE_RAD.items()},
        "controllers": CONTROLLERS_TABLE1,
        "disturbances": DISTURBANCES_TABLE1,
        "metrics": ("rmse_rad",),
    },
    "table2": {
        "paper": TABLE2,
        "controllers": CONTROLLERS_TABLE2,
        "disturbances": DISTURBANCES_TABLE2,
        "metrics": ("rmse_rad", "mean_abs_current_a"),
    },
}

# How each table metric is printed: short name, scale from SI, unit.
METRIC_UNITS = {
    "rmse_rad": ("rmse", 1e3, "1e-3 rad"),
    "mean_abs_current_a": ("current", 1e3, "mA"),
}


def cells(table: str) -> list[tuple[str, str]]:
    """The table's (controller, disturbance) cells, in the paper's order."""
    spec = TABLES[table]
    return [(c, d) for c in spec["controllers"] for d in spec["disturbances"]]


def check_grid(table: str, scenarios: list[Scenario]) -> None:
    """Every cell of the paper's table has exactly one scenario, and nothing else is there."""
    want = set(cells(table))
    have: dict[tuple[str, str], str] = {}
    problems = []
    for sc in scenarios:
        cell = (sc.controller_label, sc.disturbance_label)
        if cell not in want:
            problems.append(f"scenario {sc.name}: {cell[0]} / {cell[1]} is not a cell of {table}")
        elif cell in have:
            problems.append(f"scenario {sc.name}: cell {cell} is also {have[cell]}")
        have[cell] = sc.name
    missing = sorted(want - set(have))
    if missing:
        problems.append(f"{table}: no scenario for " + ", ".join(f"{c} / {d}" for c, d in missing))
    if problems:
        raise InputError("\n".join(problems))


def rows(table: str, results: list[dict]) -> list[dict]:
    """One row per cell and metric: ours, the paper's, and ours / paper."""
    spec = TABLES[table]
    by_cell = {(m["controller"], m["disturbance"]): m for m in results}
    out = []
    for c, d in cells(table):
        for metric in spec["metrics"]:
            ours = by_cell[(c, d)][metric]
            paper = spec["paper"][(metric, c, d)]
            out.append(
                {
                    "controller": c,
                    "disturbance": d,
                    "metric": metric,
                    "ours": ours,
                    "paper": paper,
                    "ratio": None if ours is None else ours / paper,
                    "scenario": by_cell[(c, d)]["scenario"],
                }
            )
    return out


def timing_rows(results: list[dict]) -> list[dict]:
    """Per-call computation time of each controller part, pooled over the runs, with the paper's."""
    pooled: dict[str, dict[str, float]] = {}
    for part in TIMING_US:  # the parts the paper timed
        stats = [m["timing_us"][part] for m in results if part in m["timing_us"]]
        n = sum(s["calls"] for s in stats)
        if not n:
            continue
        mean = sum(s["mean"] * s["calls"] for s in stats) / n
        var = sum((s["std"] ** 2 + (s["mean"] - mean) ** 2) * s["calls"] for s in stats) / n
        pooled[part] = {"mean": mean, "std": math.sqrt(var), "max": max(s["max"] for s in stats)}
    return [
        {
            "part": p,
            **{f"ours_{k}": v for k, v in s.items()},
            **{f"paper_{k}": v for k, v in TIMING_US[p].items()},
        }
        for p, s in pooled.items()
    ]


def metric_unit(metric: str) -> tuple[str, float, str]:
    """How a table's metric is printed: its short name, the scale from SI and the unit."""
    return METRIC_UNITS.get(metric, (metric, 1.0, ""))


def timing_label(mpc_backends: set[str] | None = None) -> str:
    """What the per-call times are: where they were taken and what was timed."""
    backends = frozenset(mpc_backends or ())
    mpc = {
        frozenset(): "",
        frozenset({"numba"}): ", the MPC compiled with numba",
        frozenset({"python"}): ", the MPC in Python",
    }.get(backends, ", the MPC compiled or in Python as each scenario says")
    return (
        "Per-call computation time [us], ours / paper (C++, Core2 Quad 2.5 GHz). Ours: this "
        "machine, under whatever else ran on it; each call timed from the Python loop"
        f"{mpc} (the observer's updates inside the compiled loop are not timed)."
    )


def timing_markdown(t_rows: list[dict], mpc_backends: set[str] | None = None) -> str:
    """The per-call times as markdown, ours / paper, under ``timing_label``."""
    lines = [timing_label(mpc_backends), "", "| part | mean | std | max |", "|---|---|---|---|"]
    for r in t_rows:
        lines.append(
            f"| {r['part']} | {r['ours_mean']:.2f} / {r['paper_mean']:.2f} "
            f"| {r['ours_std']:.2f} / {r['paper_std']:.2f} "
            f"| {r['ours_max']:.1f} / {r['paper_max']:.1f} |"
        )
    return "\n".join(lines)


def _aligned(table: list[list[str]], right: set[int]) -> list[str]:
    """Rows of cells padded to their column's widest (right-aligned where asked)."""
    widths = [max(len(r[k]) for r in table) for k in range(len(table[0]))]
    return [
        " ".join(
            c.rjust(w) if k in right else c.ljust(w)
            for k, (c, w) in enumerate(zip(r, widths, strict=True))
        ).rstrip()
        for r in table
    ]


def format_table(
    table: str, table_rows: list[dict], t_rows: list[dict], mpc_backends: set[str] | None = None
) -> str:
    """The comparison as fixed-width text, each metric named with its unit."""
    cells = [["controller", "disturbance", "metric", "ours", "paper", "ratio"]]
    for r in table_rows:
        name, scale, unit = metric_unit(r["metric"])
        cells.append(
            [
                r["controller"],
                r["disturbance"],
                f"{name} [{unit}]" if unit else name,
                "failed" if r["ours"] is None else f"{r['ours'] * scale:.3f}",
                f"{r['paper'] * scale:.3f}",
                "-" if r["ratio"] is None else f"{r['ratio']:.2f}",
            ]
        )
    lines = [
        f"{table}: ours beside the paper's (ratio = ours / paper)",
        *_aligned(cells, {3, 4, 5}),
    ]
    if t_rows:
        lines += ["", *textwrap.wrap(timing_label(mpc_backends), 100)]
        t = [["part", "mean", "", "paper", "std", "", "paper", "max", "", "paper"]]
        for r in t_rows:
            t.append([r["part"]])
            for k, digits in (("mean", 2), ("std", 2), ("max", 1)):
                t[-1] += [f"{r[f'ours_{k}']:.{digits}f}", "/", f"{r[f'paper_{k}']:.{digits}f}"]
        lines += _aligned(t, {1, 3, 4, 6, 7, 9})
    return "\n".join(lines)
