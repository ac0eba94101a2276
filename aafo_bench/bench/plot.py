"""``aafo-bench bench --plot FILE``: the benchmark as one figure.

Three panels: the MPC's per-solve time beside the paper's C++ mean and maximum and the
targets; the distribution of the paper solver's optimality gap; and the co-simulation
overhead of each measured scenario against the 1.3x target. When the bench measured them,
two more: the sweeps' parallel efficiency (local processes and Dask, short points and
Table 1-length ones) against its target, and the external controller's lock-step round
trip per client (median, and p99 as a tick) against its target.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from aafo_bench.bench.format import MPC_TARGET_MAX_US, MPC_TARGET_MEAN_US, OVERHEAD_TARGET


def bench_figure(b: dict):
    """The figure (a ``matplotlib.figure.Figure``, no pyplot state) of a ``run_bench`` result."""
    from matplotlib.figure import Figure

    sweeps = [sw for sw in (b.get("sweep_efficiency"), b.get("sweep_efficiency_gait")) if sw]
    trips = (b.get("external") or {}).get("round_trip_us") or {}
    extra = bool(sweeps) + bool(trips)
    fig = Figure(figsize=(8.0, 9.0 + 2.8 * extra), dpi=100, layout="constrained")
    axes = list(fig.subplots(3 + extra, 1))
    ax_mpc, ax_gap, ax_over = axes[:3]
    paper = b["paper_us"]["mpc"]

    us = np.asarray(b["mpc_solve_us"]["per_stage_us"], dtype=float)
    every = np.asarray(b["mpc_solve_us"]["all_calls_us"], dtype=float)
    bins = np.geomspace(max(us.min() * 0.8, 1e-3), max(1e3, every.max() * 1.1), 70)
    ax_mpc.hist(us, bins=bins, color="C0", label="per stage, the fastest of its solves")
    ax_mpc.hist(every, bins=bins, histtype="step", color="C3", label="every call")
    for x, style, label in (
        (paper["mean"], "-", f"paper C++ mean {paper['mean']} us"),
        (paper["max"], "--", f"paper C++ max {paper['max']} us"),
        (MPC_TARGET_MEAN_US, ":", f"target mean {MPC_TARGET_MEAN_US:g} us"),
        (MPC_TARGET_MAX_US, "-.", f"target max {MPC_TARGET_MAX_US:g} us"),
    ):
        ax_mpc.axvline(x, color="k", linestyle=style, linewidth=1.0, label=label)
    ax_mpc.set_xscale("log")
    ax_mpc.set_xlabel("MPC solve [us]")
    ax_mpc.set_ylabel("solves")
    ax_mpc.set_yscale("log")
    ax_mpc.set_ylim(bottom=0.8)  # a single slow call stays visible
    ax_mpc.set_title(
        f"MPC over {us.size} Table 1 stages: every call mean {every.mean():.1f} us, "
        f"max {every.max():.1f} us;\nper stage the fastest, max {us.max():.1f} us",
        fontsize=10,
    )
    ax_mpc.legend(fontsize=7)

    g = np.asarray(b["optimality_gap"]["values"], dtype=float)
    ax_gap.hist(g, bins=np.geomspace(1.0, max(10.0, g.max() * 1.05), 40), color="C1")
    ax_gap.axvline(float(np.median(g)), color="k", linewidth=1.0, label="median")
    ax_gap.set_xscale("log")
    ax_gap.set_xlabel("paper solver's cost / optimal cost [-]")
    ax_gap.set_ylabel("stages")
    ax_gap.set_title("Optimality gap of the paper's solver (exact solver as the optimum)")
    ax_gap.legend(fontsize=7)

    names = list(b["cosim_overhead"])
    ratios = [b["cosim_overhead"][k]["ratio"] for k in names]
    ax_over.barh(names, ratios, color="C2")
    ax_over.axvline(1.0, color="k", linewidth=0.8)
    ax_over.axvline(OVERHEAD_TARGET, color="k", linestyle="--", linewidth=1.0, label="target")
    ax_over.set_xlim(0.0, max(1.5, max(ratios) * 1.1))
    ax_over.set_xlabel("co-simulation wall time / bare MuJoCo stepping [-]")
    ax_over.set_title("Co-simulation overhead")
    ax_over.legend(fontsize=7)
    rest = axes[3:]
    if sweeps:
        _sweeps(rest.pop(0), sweeps)
    if trips:
        _trips(rest.pop(0), trips, b["external"]["target_round_trip_us"])
    return fig


def _sweeps(ax, sweeps: list[dict]) -> None:
    labels, values = [], []
    for sw in sweeps:
        for where in ("local", "dask"):
            labels.append(f"{where}, {sw['points']} x {sw['run_s_each_mean'] * 1e3:.0f} ms")
            values.append(sw[where]["efficiency"])
    ax.barh(labels, values, color="C4")
    ax.axvline(sweeps[0]["target_efficiency"], color="k", linestyle="--", linewidth=1.0,
               label="target")  # fmt: skip
    ax.set_xlim(0.0, 1.0)
    ax.set_xlabel(f"parallel efficiency on {sweeps[0]['workers']} workers [-]")
    ax.set_title("Sweeps: sum of the points' own times / (workers x wall time)")
    ax.legend(fontsize=7)


def _trips(ax, trips: dict, target_us: float) -> None:
    names = list(trips)
    med = [trips[k]["median"] for k in names]
    ax.barh(names, med, color="C5", label="median")
    ax.plot([trips[k]["p99"] for k in names], names, "k|", markersize=12, label="p99")
    ax.axvline(target_us, color="k", linestyle="--", linewidth=1.0, label="target")
    ax.set_xlabel("lock-step round trip per tick, localhost [us]")
    ax.set_title("External controller (client / socket)")
    ax.legend(fontsize=7)


def write_bench_figure(path: Path, b: dict) -> None:
    """Write the figure as a PNG, through a temporary file and a rename."""
    from aafo_bench.outputs.files import png, write_bytes_atomic

    write_bytes_atomic(path, png(bench_figure(b)))
