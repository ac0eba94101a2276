"""``aafo-bench report``: figures like the paper's Figs. 7 and 10, and tables as markdown.

A run folder (``DIR/<name>``) holds ``metrics.json`` and ``samples.npz``; ``report`` draws
one PNG per run from them (no recording needed): reference against actual angle, the
tracking error, the ESO's estimated disturbance against the true one, and the motor
current where the run has one (else the actuator torque). A run belongs to a paper table
when it is a run of one of the table's shipped scenarios (its name, its plant and its
cell); when the runs given hold every cell of a table, it also writes ``<table>.md`` with
ours, the paper's and the ratio, from that table's runs alone.
"""

from __future__ import annotations

import functools
from pathlib import Path
from typing import Any

import numpy as np

from aafo_bench.outputs.run_files import read_metrics, read_samples
from aafo_bench.scenario.loader import InputError, dotted

FIGSIZE_IN = (8.0, 10.0)
DPI = 100


def find_runs(paths: list[Path]) -> list[Path]:
    """Run folders among and under ``paths`` (``report_paths.discover``; a sweep folder's
    points are runs here).

    Raises:
        InputError: a path that does not exist, holds no run, or a run without samples.npz.
    """
    from aafo_bench.outputs.report_paths import discover

    return [run for run, _ in discover(paths, sweeps=False).runs]


def load_run(run: Path) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
    """``metrics.json`` and ``samples.npz`` of a run folder, checked (``run_files``).

    Raises:
        InputError: naming the file and what is wrong.
    """
    return read_metrics(run), read_samples(run)


def load_runs(runs: list[Path]) -> list[tuple[dict[str, Any], dict[str, np.ndarray]]]:
    """Every run read and checked: one line per run that cannot be (``InputError``)."""
    loaded, problems = [], []
    for run in runs:
        try:
            loaded.append(load_run(run))
        except InputError as exc:
            problems.append(str(exc))
    if problems:
        raise InputError("\n".join(problems))
    return loaded


def figure(metrics: dict[str, Any], samples: dict[str, np.ndarray]):
    """A 4x1 panel figure of a run (a ``matplotlib.figure.Figure``, no pyplot state)."""
    from matplotlib.figure import Figure

    s = samples
    t = s["t"]
    fig = Figure(figsize=FIGSIZE_IN, dpi=DPI, layout="constrained")
    ax = fig.subplots(4, 1, sharex=True)
    window = metrics.get("rmse_window_s", [t[0], t[-1]])
    rmse = metrics.get("rmse_rad")
    rmse = float("nan") if rmse is None else rmse  # null: a run that failed before scoring

    ax[0].plot(t, s["ref"], color="0.2", lw=1.2, ls="--", label="reference")
    ax[0].plot(t, s["angle"], color="tab:blue", lw=1.0, label="actual")
    ax[0].set_ylabel("ankle angle [rad]")
    ax[0].legend(loc="upper right", fontsize=8)

    err = (s["ref"] - s["angle"]) * 1e3
    ax[1].plot(t, err, color="tab:red", lw=0.9)
    ax[1].axhline(0.0, color="0.5", lw=0.5)
    ax[1].set_ylabel("tracking error\nref - actual [1e-3 rad]")
    ax[1].text(
        0.01,
        0.95,
        f"RMSE {rmse * 1e3:.3g}e-3 rad over [{window[0]:g}, {window[1]:g}] s (shaded)",
        transform=ax[1].transAxes,
        va="top",
        fontsize=8,
        bbox={"facecolor": "white", "edgecolor": "0.7", "alpha": 0.9},
    )

    if "tau_dist" in s:
        ax[2].plot(t, s["tau_dist"], color="0.2", lw=1.2, ls="--", label="true tau_dist")
    if "u_d" in s:
        has_eso = "observer" in metrics.get("components", {})
        label = "estimated u_d (ESO)" if has_eso else "u_d (no ESO: 0)"
        ax[2].plot(t, s["u_d"], color="tab:green", lw=1.0, label=label)
    ax[2].set_ylabel("disturbance [N m]")
    ax[2].legend(loc="upper right", fontsize=8)

    if "motor_current_a" in s:
        ax[3].plot(t, s["motor_current_a"], color="tab:purple", lw=0.9, label="motor current")
        ax[3].set_ylabel("motor current [A]")
    else:
        if "tau_a" in s:
            ax[3].plot(t, s["tau_a"], color="tab:purple", lw=0.9, label="actuator tau_a = u - u_d")
        if "u" in s:
            ax[3].plot(t, s["u"], color="tab:orange", lw=0.8, alpha=0.8, label="controller u")
        ax[3].set_ylabel("torque [N m]")
    ax[3].legend(loc="upper right", fontsize=8)
    ax[3].set_xlabel("simulated time [s]")

    for a in ax:
        a.axvspan(window[0], window[1], color="0.92", zorder=0)
        a.grid(True, lw=0.3)
        a.set_xlim(t[0], t[-1])
    what = "springs" if metrics.get("plant") == "stand" else "disturbance"
    label = metrics.get("disturbance", "?")
    load = {"none": f"no {what}", "file": f"{what} from a file"}.get(label, f"{label} {what}")
    fig.suptitle(
        f"{metrics.get('scenario', '?')}: {metrics.get('controller', '?')}, {load}"
        f" - RMSE {rmse * 1e3:.3g}e-3 rad"
    )
    return fig


def figure_png(metrics: dict, samples: dict) -> bytes:
    """A run (``load_run``'s metrics and samples) drawn as PNG bytes."""
    from aafo_bench.outputs.files import png

    return png(figure(metrics, samples), DPI)


def format_markdown(
    table_rows: list[dict],
    t_rows: list[dict] | None = None,
    table: str = "table1",
    mpc_backends: set[str] | None = None,
) -> str:
    """A paper table's comparison as markdown: rows controllers, columns disturbances.

    Args:
        table_rows: rows as ``reproduce.rows`` makes them (controller, disturbance, metric,
            ours, paper, ratio).
        t_rows: optional per-call timing rows as ``reproduce.timing_rows`` makes them.
        table: the table's name, for the heading.
        mpc_backends: the MPC's ``controller.backend`` in the runs, for the timing's label.
    """
    from aafo_bench.outputs.doc_regions import render
    from aafo_bench.outputs.doc_tables import grid
    from aafo_bench.outputs.reproduce import timing_markdown

    lines = [f"# {table}: ours / paper (ratio)", "", render(grid(table_rows)), ""]
    if t_rows:
        lines += [timing_markdown(t_rows, mpc_backends), ""]
    return "\n".join(lines)


TABLE_PLANTS = {"table1": "ankle", "table2": "stand"}  # the plant of each table's runs


@functools.cache
def shipped_files(table: str) -> dict[str, Path]:
    """A paper table's shipped scenarios by name: ``scenarios/<table>/*.yaml``."""
    from aafo_bench.resources import scenarios_dir
    from aafo_bench.scenario.loader import read_yaml

    names = {}
    for path in sorted((scenarios_dir() / table).glob("*.yaml")):
        try:
            data = read_yaml(path)
        except InputError:
            continue
        names[str(data.get("name", path.stem)) if isinstance(data, dict) else path.stem] = path
    return names


def table_scenarios(table: str) -> frozenset[str]:
    """The names of a paper table's shipped scenarios (``scenarios/<table>/*.yaml``)."""
    return frozenset(shipped_files(table))


def not_as_shipped(run: Path, metrics: dict, table: str) -> dict[str, tuple[Any, Any]]:
    """How the run in folder ``run``, one of ``table``'s, was not run with its shipped
    scenario as it now reads: each differing key of its scenario.json, with (its value,
    the shipped value); empty when it was run as shipped."""
    from aafo_bench.outputs.run_files import read_json
    from aafo_bench.scenario.loader import load_scenario

    path = shipped_files(table)[metrics["scenario"]]
    shipped = dotted(load_scenario(path).model_dump(mode="json"))
    try:
        ran = read_json(run / "scenario.json")
    except InputError:
        return {"scenario.json": ("unreadable", "a scenario")}
    ran = dotted(ran) if isinstance(ran, dict) else {}
    keys = sorted(k for k in set(shipped) | set(ran) if shipped.get(k) != ran.get(k))
    return {k: (ran.get(k), shipped.get(k)) for k in keys}


def _said(diffs: dict[str, tuple[Any, Any]], shown: int = 3) -> str:
    from aafo_bench.text import short

    keys = list(diffs)
    text = ", ".join(
        f"{k} = {short(diffs[k][0], 40)} (shipped {short(diffs[k][1], 40)})" for k in keys[:shown]
    )
    return text + (f" and {len(keys) - shown} more" if len(keys) > shown else "")


def belongs(metrics: dict, table: str) -> bool:
    """Whether a run is one of a paper table's: a run of one of the table's shipped
    scenarios (by name), on the table's plant, in one of its cells. A run of anything else
    (a sweep's point, a scenario of your own) belongs to no table."""
    from aafo_bench.outputs.reproduce import cells

    return (
        metrics.get("scenario") in table_scenarios(table)
        and metrics.get("plant", TABLE_PLANTS.get(table)) == TABLE_PLANTS.get(table)
        and (metrics.get("controller"), metrics.get("disturbance")) in set(cells(table))
    )


def complete_tables(results: list[dict]) -> dict[str, list[dict]]:
    """For each paper table whose every cell has exactly one of its runs in ``results``,
    those runs.

    Returns:
        table name -> the metrics of its cells; tables with a missing or doubled cell are left
        out (see ``table_problems`` for why).
    """
    return {t: runs for t, (runs, why) in _tables(results).items() if not why}


def table_problems(results: list[dict]) -> dict[str, str]:
    """Why a table that has some of its runs in ``results`` is not complete (a table none
    of whose runs is there is not mentioned)."""
    return {t: why for t, (runs, why) in _tables(results).items() if why and runs}


def _tables(results: list[dict]) -> dict[str, tuple[list[dict], str]]:
    from aafo_bench.outputs.reproduce import TABLES, cells

    out = {}
    for table in TABLES:
        grid = cells(table)
        by_cell: dict[tuple[str, str], list[dict]] = {}
        for m in results:
            if belongs(m, table):
                by_cell.setdefault((m["controller"], m["disturbance"]), []).append(m)
        missing = [f"{c} / {d}" for c, d in grid if (c, d) not in by_cell]
        doubled = [f"{c} / {d}" for (c, d), ms in by_cell.items() if len(ms) > 1]
        unscored = [
            f"{m['scenario']} has no {k}"
            for ms in by_cell.values()
            for m in ms
            for k in TABLES[table]["metrics"]
            if k not in m
        ]
        why = ""
        if missing:
            why = f"{len(missing)} of {len(grid)} cells missing (e.g. {missing[0]})"
        elif doubled:
            why = f"cells with more than one run: {', '.join(doubled)}"
        elif unscored:
            why = f"runs without the table's metrics: {', '.join(unscored)}"
        out[table] = ([ms[0] for ms in by_cell.values()], why)
    return out


def table_notes(runs: list[Path], results: list[dict]) -> dict[str, list[str]]:
    """Per complete paper table, what of its runs was not run with the shipped scenarios
    as they now read (a ``--set``, a ``--duration``, an older file): first what all of
    them share, then each run that differs from the others too."""
    notes: dict[str, list[str]] = {}
    for table, members in complete_tables(results).items():
        got = [
            (run, not_as_shipped(run, m, table))
            for run, m in zip(runs, results, strict=True)
            if any(m is x for x in members)
        ]
        first = got[0][1] if got else {}
        common = {k: v for k, v in first.items() if all(d.get(k) == v for _, d in got)}
        lines = [f"all {len(got)} runs: {_said(common)}"] if common else []
        for run, d in got:
            if own := {k: v for k, v in d.items() if k not in common}:
                lines.append(f"{run}: {_said(own)}")
        if lines:
            notes[table] = lines
    return notes


def table_texts(
    results: list[dict], out: Path, notes: dict[str, list[str]] | None = None
) -> dict[Path, str]:
    """``out/<table>.md`` and its markdown for every complete paper table among ``results``."""
    from aafo_bench.outputs.reproduce import rows, timing_rows

    texts = {}
    for table, runs in complete_tables(results).items():
        text = format_markdown(rows(table, runs), timing_rows(runs), table)
        if lines := (notes or {}).get(table):
            text += "\nNot run as shipped (these cells are not the paper's setting):\n\n"
            text += "".join(f"* {line}\n" for line in lines)
        texts[out / f"{table}.md"] = text
    return texts


def write_tables(results: list[dict], out: Path) -> list[Path]:
    """Write ``out/<table>.md`` for every complete paper table among ``results``."""
    from aafo_bench.outputs.files import write_text_atomic

    texts = table_texts(results, out)
    for path, text in texts.items():
        write_text_atomic(path, text)
    return list(texts)
