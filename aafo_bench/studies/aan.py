"""``reproduce aan``: assist-as-needed against full compensation (issue 13).

Each pair of ``scenarios/aan`` (``NAME__full.yaml``, ``NAME__aan.yaml``) has the same
wearer; the AAN run applies a share of the ESO's estimate that adapts once per stride.
The table gives, per pair, the device's share of the positive ankle work and the RMSE,
AAN over full, against the targets (at most 0.8x the work share, at most 2x the RMSE); the
figure the share, the wearer's effort, the device's work share and the error per stride.
"""

from __future__ import annotations

from pathlib import Path

from aafo_bench.scenario.loader import load_all, scenario_files
from aafo_bench.scenario.models import Scenario
from aafo_bench.studies.table import mrad, ratio, within

FOLDER = "aan"
TARGET_WORK_RATIO = 0.8
TARGET_RMSE_RATIO = 2.0


def pairs(folder: Path) -> list[str]:
    """The pairs' NAMEs: every ``NAME__full.yaml`` with its ``NAME__aan.yaml``."""
    names = {p.stem for p in scenario_files([folder])}
    return sorted(n[: -len("__full")] for n in names if n.endswith("__full") and
                  n[: -len("__full")] + "__aan" in names)  # fmt: skip


def scenarios(folder: Path, overrides: list[str] | None = None) -> list[Scenario]:
    """The pairs' runs, full then AAN; each run named by its file (``NAME__full``), with
    the command's ``--set`` overrides."""
    out = []
    for name in pairs(folder):
        for part in ("full", "aan"):
            path = folder / f"{name}__{part}.yaml"
            out.extend(load_all([path], [*(overrides or []), f"name={name}__{part}"]))
    return out


def rows(results: list[dict]) -> dict[str, list[dict]]:
    """``pairs``: per pair the ratios against the targets; ``strides``: per run per stride."""
    m = {r["scenario"]: r for r in results if r}
    names = sorted({n.rsplit("__", 1)[0] for n in m})
    out, strides = [], []
    for name in names:
        full, aan = m.get(f"{name}__full", {}), m.get(f"{name}__aan", {})
        row = {"pair": name}
        for key in ("device_work_share", "rmse_rad", "error_over_band_fraction"):
            row[f"{key}_full"], row[f"{key}_aan"] = full.get(key), aan.get(key)
        for key in ("mean_abs_current_a",):
            if key in full:
                row[f"{key}_full"], row[f"{key}_aan"] = full.get(key), aan.get(key)
        wf, wa, rf, ra = (row["device_work_share_full"], row["device_work_share_aan"],
                          row["rmse_rad_full"], row["rmse_rad_aan"])  # fmt: skip
        row["work_ratio"], row["rmse_ratio"] = ratio(wa, wf), ratio(ra, rf)
        row["met"] = within(
            (row["work_ratio"], TARGET_WORK_RATIO), (row["rmse_ratio"], TARGET_RMSE_RATIO)
        )
        out.append(row)
        for part, metrics in (("full", full), ("aan", aan)):
            a = metrics.get("assist", {})
            for n, share in enumerate(
                a.get("share_per_stride", [])[: len(a.get("rmse_per_stride_rad", []))]
            ):
                strides.append({
                    "pair": name, "run": part, "stride": n, "share": share,
                    "wearer_effort": a["wearer_effort_per_stride"][n]
                    if n < len(a.get("wearer_effort_per_stride", [])) else None,
                    "device_work_share": a["device_work_share_per_stride"][n],
                    "rmse_rad": a["rmse_per_stride_rad"][n],
                })  # fmt: skip
    return {"pairs": out, "strides": strides}


def report(tables: dict[str, list[dict]]) -> list:
    """The pairs as the lines of a generated region (``outputs.doc_regions``)."""
    from aafo_bench.studies.table import heading, markdown

    table = markdown(
        [
            ("pair", lambda r: r["pair"], ""),
            ("device work share full", lambda r: r["device_work_share_full"], ".3f"),
            ("device work share AAN", lambda r: r["device_work_share_aan"], ".3f"),
            ("work share AAN / full", lambda r: r["work_ratio"], ".2f"),
            ("RMSE full [mrad]", lambda r: mrad(r["rmse_rad_full"]), ".1f"),
            ("RMSE AAN [mrad]", lambda r: mrad(r["rmse_rad_aan"]), ".1f"),
            ("RMSE AAN / full", lambda r: r["rmse_ratio"], ".2f"),
            ("time over band full", lambda r: r["error_over_band_fraction_full"], ".2f"),
            ("time over band AAN", lambda r: r["error_over_band_fraction_aan"], ".2f"),
            ("current full [A]", lambda r: r.get("mean_abs_current_a_full"), ".3f"),
            ("current AAN [A]", lambda r: r.get("mean_abs_current_a_aan"), ".3f"),
            (f"met (work <= {TARGET_WORK_RATIO}x, RMSE <= {TARGET_RMSE_RATIO:g}x)",
             lambda r: r["met"], ""),
        ],
        tables["pairs"],
    )  # fmt: skip
    return [*heading("#### Assist-as-needed against full compensation"), *table]


def figure(tables: dict[str, list[dict]], path: Path) -> None:
    """Per stride: the share, the wearer's effort, the device's work share and the error."""
    from matplotlib.figure import Figure

    from aafo_bench.outputs.files import png, write_bytes_atomic

    names = [r["pair"] for r in tables["pairs"]]
    panels = (
        ("share", "ESO share lambda [-]"),
        ("wearer_effort", "wearer's effort [-]"),
        ("device_work_share", "device work share [-]"),
        ("rmse_rad", "RMS error [mrad]"),
    )
    fig = Figure(figsize=(4.2 * len(names), 9))
    axes = fig.subplots(len(panels), len(names), sharex="col", squeeze=False)
    for j, name in enumerate(names):
        for part, style in (("full", "--o"), ("aan", "-s")):
            rs = [r for r in tables["strides"] if r["pair"] == name and r["run"] == part]
            x = [r["stride"] + 1 for r in rs]
            for i, (key, label) in enumerate(panels):
                y = [None if r[key] is None else r[key] * (1e3 if key == "rmse_rad" else 1)
                     for r in rs]  # fmt: skip
                label_run = "full compensation" if part == "full" else "AAN"
                y = [v if v is not None else float("nan") for v in y]
                axes[i][j].plot(x, y, style, ms=3, label=label_run)
                axes[i][j].set_ylabel(label)
                axes[i][j].grid(alpha=0.3)
        axes[0][j].set_title(name, fontsize=9)
        axes[-1][j].set_xlabel("stride")
    axes[0][0].legend(fontsize=8)
    fig.suptitle("Assist-as-needed: per stride, full compensation against AAN")
    fig.tight_layout()
    write_bytes_atomic(path, png(fig, 110))
