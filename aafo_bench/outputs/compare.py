"""``aafo-bench compare``: runs side by side, in one figure, one table and one recording.

The legend is made of what differs between the runs' scenarios (``controller.kind=pd,
eso.enabled=true``), so two runs of the same scenario under two settings read as those
settings. The recording holds each run under its own root, ``runs/<label>/...``, with a
blueprint that draws the runs of each quantity in one plot.
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path
from typing import Any

import numpy as np

from aafo_bench.outputs.report import load_run
from aafo_bench.scenario.loader import dotted

PANELS = (  # (signal, label, unit scale, y label); a panel is drawn if a run has the signal
    ("angle", "ankle angle", 1.0, "angle [rad]"),
    ("error", "tracking error", 1e3, "ref - actual [1e-3 rad]"),
    ("tau_a", "actuator torque", 1.0, "tau_a = u - u_d [N m]"),
    ("motor_current_a", "motor current", 1.0, "current [A]"),
    ("tau_dist", "true disturbance (the springs, on the stand)", 1.0, "torque [N m]"),
)
METRICS = ("status", "rmse_rad", "max_abs_error_rad", "mean_abs_torque_nm", "peak_torque_nm",
           "mean_abs_current_a", "peak_current_a", "peak_spring_torque_nm",
           "rise_time_s", "settling_time_s", "overshoot_rad")  # fmt: skip


def labels(scenarios: list[dict], folders: list[Path]) -> list[str]:
    """A legend per run: the scenario keys whose values differ between the runs."""
    flats = [dotted({k: v for k, v in s.items() if k not in ("name", "description")})
             for s in scenarios]  # fmt: skip
    keys = sorted({k for f in flats for k in f})
    differ = [k for k in keys if len({json.dumps(f.get(k), sort_keys=True) for f in flats}) > 1]
    out = []
    for f, folder in zip(flats, folders, strict=True):
        text = ", ".join(f"{k}={json.dumps(f.get(k))}" for k in differ)
        out.append(text or folder.name)
    if len(set(out)) < len(out):  # identical settings: tell them apart by folder
        out = [f"{folder.name}: {t}" for t, folder in zip(out, folders, strict=True)]
    return out


def load(folders: list[Path]) -> list[dict[str, Any]]:
    """Each run's metrics, samples and scenario, with its legend."""
    runs = []
    for folder in folders:
        metrics, samples = load_run(folder)
        try:
            scenario = json.loads((folder / "scenario.json").read_text(encoding="utf-8"))
        except (OSError, ValueError):
            scenario = {"name": metrics.get("scenario", folder.name)}
        samples = dict(samples)
        samples["error"] = samples["ref"] - samples["angle"]
        runs.append({"folder": folder, "metrics": metrics, "samples": samples,
                     "scenario": scenario})  # fmt: skip
    for run, label in zip(runs, labels([r["scenario"] for r in runs], folders), strict=True):
        run["label"] = label
    return runs


def figure(runs: list[dict]):
    """The runs overlaid, one panel per quantity (a matplotlib ``Figure``)."""
    from matplotlib.figure import Figure

    panels = [p for p in PANELS if any(p[0] in r["samples"] for r in runs)]
    fig = Figure(figsize=(9.0, 2.3 * len(panels) + 1.0), dpi=100, layout="constrained")
    axes = fig.subplots(len(panels), 1, sharex=True, squeeze=False)[:, 0]
    for ax, (key, title, scale, ylabel) in zip(axes, panels, strict=True):
        if key == "angle":
            s = runs[0]["samples"]
            ax.plot(s["t"], s["ref"], color="0.2", ls="--", lw=1.2, label="reference")
        for r in runs:
            s = r["samples"]
            if key in s:
                ax.plot(s["t"], s[key] * scale, lw=0.9, label=r["label"])
        ax.set_title(title, fontsize=9, loc="left")
        ax.set_ylabel(ylabel)
        ax.grid(True, lw=0.3)
    axes[0].legend(fontsize=7, loc="upper right")
    axes[-1].set_xlabel("simulated time [s]")
    fig.suptitle(f"{len(runs)} runs compared")
    return fig


def markdown(runs: list[dict]) -> str:
    """The runs' metrics side by side, each beside the first run's, with the change."""
    names = [m for m in METRICS if any(m in r["metrics"] for r in runs)]
    head = "| metric | " + " | ".join(r["label"] for r in runs) + " |"
    lines = ["# Runs compared", "", *(f"{i + 1}. `{r['folder']}`: {r['label']}"
                                      for i, r in enumerate(runs)), "",
             head, "|---" * (len(runs) + 1) + "|"]  # fmt: skip
    for name in names:
        first = runs[0]["metrics"].get(name)
        cells = []
        for i, r in enumerate(runs):
            v = r["metrics"].get(name)
            text = "-" if v is None else (f"{v:.4g}" if isinstance(v, float) else str(v))
            if i and isinstance(v, float) and isinstance(first, float) and first != 0:
                text += f" ({100 * (v - first) / abs(first):+.1f} %)"
            cells.append(text)
        lines.append(f"| `{name}` | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def _slug(text: str, i: int) -> str:
    clean = "".join(c if c.isalnum() or c in "_-." else "_" for c in text)[:60]
    return f"run{i}_{clean}"


def write_recording(path: Path, runs: list[dict]) -> None:
    """One recording: each run under ``runs/<label>/``, a blueprint that overlays them.

    Raises:
        OutputError: it could not be written (nothing is left under a temporary name).
    """
    import rerun as rr
    import rerun.blueprint as rrb

    from aafo_bench.outputs.files import write_bytes_atomic
    from aafo_bench.outputs.recording import encode
    from aafo_bench.outputs.scene import TIMELINE

    digest = hashlib.sha256("".join(str(r["folder"].resolve()) for r in runs).encode())
    keys = [p[0] for p in PANELS] + ["ref"]
    views = []
    for key, title, _, _ in PANELS:
        contents = [f"+ /runs/{_slug(r['label'], i)}/{key}" for i, r in enumerate(runs)
                    if key in r["samples"]]  # fmt: skip
        if contents:
            views.append(rrb.TimeSeriesView(origin="/", contents=contents, name=title))
    blueprint = rrb.Blueprint(rrb.Grid(*views, grid_columns=2),
                              rrb.TimePanel(state="collapsed", timeline=TIMELINE))  # fmt: skip

    def log(rec) -> None:
        for i, r in enumerate(runs):
            root = f"runs/{_slug(r['label'], i)}"
            s = r["samples"]
            t = np.asarray(s["t"], dtype=float)
            for key in keys:
                if key not in s:
                    continue
                entity = f"{root}/{key}"
                rec.log(entity, rr.SeriesLines(names=f"{r['label']}: {key}"), static=True)
                values = np.asarray(s[key], dtype=float)
                rec.send_columns(entity, indexes=[rr.TimeColumn(TIMELINE, duration=t)],
                                 columns=rr.Scalars.columns(scalars=values))  # fmt: skip
            rec.log(f"{root}/metrics", rr.TextDocument(json.dumps(r["metrics"], indent=2)),
                    static=True)  # fmt: skip

    data = encode("aafo_bench_compare", f"compare-{digest.hexdigest()}", blueprint, log)
    write_bytes_atomic(path, data)


def write(folders: list[Path], out: Path, record: bool = True) -> list[Path]:
    """``out/compare.png``, ``compare.md`` and (with ``record``) ``compare.rrd``."""
    from aafo_bench.outputs.files import png, write_bytes_atomic, write_text_atomic

    runs = load(folders)
    written = [out / "compare.png", out / "compare.md"]
    write_bytes_atomic(written[0], png(figure(runs)))
    write_text_atomic(written[1], markdown(runs))
    if record:
        write_recording(out / "compare.rrd", runs)
        written.append(out / "compare.rrd")
    return written
