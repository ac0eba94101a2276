"""``aafo-bench report SWEEP_DIR``: what each figure draws, read back from the matplotlib
Figure (its lines, bands, dots and crosses), and each row of sweep.md, against the
sweep's own sweep.csv and sweep.json read here independently (csv, json, numpy)."""

from __future__ import annotations

import csv
import json
import re
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from matplotlib import image

from aafo_bench.outputs.sweep_data import read_sweep
from aafo_bench.outputs.sweep_report import figure, parse_mark
from tests.conftest import SCENARIOS

BASES = [SCENARIOS / "table1" / "pd__sine.yaml", SCENARIOS / "table1" / "pd_eso__sine.yaml"]
LABELS = {"pd__sine": "PD", "pd_eso__sine": "PD+ESO"}  # the bases' controllers
SHORT = ["--set", "duration_s=0.4", "--set", "metrics.settle_s=0.1"]
DEFAULTS = ["rmse_rad", "max_abs_error_rad", "mean_abs_torque_nm", "mean_abs_current_a",
            "peak_spring_torque_nm"]  # fmt: skip


def cli(*args, cwd: Path) -> subprocess.CompletedProcess:
    cmd = [sys.executable, "-m", "aafo_bench", *map(str, args)]
    return subprocess.run(cmd, capture_output=True, text=True, cwd=cwd, timeout=600)


@pytest.fixture(scope="module")
def grid(tmp_path_factory) -> Path:
    """Two bases x kp 100, 200, 1e12 (which diverges) x 3 seeds with sensor noise."""
    tmp = tmp_path_factory.mktemp("grid")
    r = cli("sweep", *BASES, "-s", "controller.kp_nm_per_rad=100,200,1e12", "--seeds", "3",
            "--set", "sensors.angle_noise_rad=1e-4", *SHORT, "--out", tmp / "grid", "--quiet",
            cwd=tmp)  # fmt: skip
    assert r.returncode == 1, r.stderr  # the 1e12 points diverge
    return tmp / "grid"


@pytest.fixture(scope="module")
def mc(tmp_path_factory) -> Path:
    """Two bases x 25 Monte Carlo draws of the true plant's J and B."""
    tmp = tmp_path_factory.mktemp("mc")
    r = cli("sweep", *BASES, "--sample", "plant.true_inertia_scale=uniform(0.7,1.3)",
            "--sample", "plant.true_damping_scale=uniform(0.5,1.5)", "--samples", "25", *SHORT,
            "--out", tmp / "mc", "--quiet", cwd=tmp)  # fmt: skip
    assert r.returncode == 0, r.stderr
    return tmp / "mc"


def table(folder: Path) -> list[dict]:
    """sweep.csv's rows, each with its base's label from sweep.json."""
    manifest = json.loads((folder / "sweep.json").read_text())
    base = {p["point"]: LABELS.get(Path(p["base"]).stem, Path(p["base"]).stem)
            for p in manifest["points"]}  # fmt: skip
    with (folder / "sweep.csv").open(newline="") as f:
        rows = list(csv.DictReader(f))
    for r in rows:
        r["label"] = base[r["point"]]
    return rows


def artist(fig, gid: str):
    found = fig.findobj(lambda a: a.get_gid() == gid)
    assert len(found) >= 1, gid
    return found


def test_grid_lines_are_the_medians_and_bands_of_the_seeds(grid):
    rows = table(grid)
    fig = figure(read_sweep(grid), "rmse_rad")
    for label in LABELS.values():
        mine = [r for r in rows if r["label"] == label]
        ok = {kp: [1e3 * float(r["rmse_rad"]) for r in mine
                   if r["status"] == "ok" and float(r["controller.kp_nm_per_rad"]) == kp]
              for kp in (100.0, 200.0)}  # fmt: skip
        assert all(len(v) == 3 for v in ok.values())
        (line,) = artist(fig, f"median:{label}")
        assert list(line.get_xdata()) == [100.0, 200.0]
        np.testing.assert_allclose(line.get_ydata(), [np.median(ok[kp]) for kp in ok], rtol=1e-12)
        (band,) = artist(fig, f"band:{label}")
        vertices = np.concatenate([p.vertices for p in band.get_paths()])
        for kp, vals in ok.items():
            ys = vertices[np.isclose(vertices[:, 0], kp), 1]
            lo, hi = np.percentile(vals, [10, 90])
            assert ys.min() == pytest.approx(lo, rel=1e-12)
            assert ys.max() == pytest.approx(hi, rel=1e-12)
        failed = [r for r in mine if r["status"] != "ok"]
        assert len(failed) == 3 and {r["status"] for r in failed} == {"diverged"}
        (crosses,) = artist(fig, f"failed:{label}")
        assert sorted(crosses.get_offsets()[:, 0]) == [1e12] * 3
    assert "6 failed" in fig._suptitle.get_text()


def _numbers(cell: str) -> list[float]:
    return [float(x) for x in re.findall(r"[-+0-9.e]+", cell)]


def test_the_summary_rows_are_the_tables_numbers(grid, tmp_path):
    r = cli("report", grid, "--out", tmp_path / "rep", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    md = (tmp_path / "rep" / "sweep.md").read_text()
    lines = [ln for ln in md.splitlines() if ln.startswith("| PD")]
    head = next(ln for ln in md.splitlines() if ln.startswith("| base"))
    columns = [c.strip() for c in head.strip("|").split("|")]
    rows = table(grid)
    assert len(lines) == 6  # 2 bases x 3 values of kp
    for line in lines:
        cells = dict(zip(columns, [c.strip() for c in line.strip("|").split("|")], strict=True))
        kp = float(cells["`controller.kp_nm_per_rad`"])
        mine = [r for r in rows if r["label"] == cells["base"]
                and float(r["controller.kp_nm_per_rad"]) == kp]  # fmt: skip
        assert int(cells["points"]) == len(mine) == 3
        assert int(cells["failed"]) == sum(r["status"] != "ok" for r in mine)
        for metric in ("rmse_rad", "max_abs_error_rad", "mean_abs_torque_nm"):
            cell = next(v for k, v in cells.items() if k.startswith(f"`{metric}`"))
            vals = [float(r[metric]) for r in mine if r["status"] == "ok"]
            if not vals:
                assert cell == "-"
                continue
            scale = 1e3 if metric.endswith("_rad") else 1.0
            want = scale * np.percentile(vals, [50, 10, 90])
            np.testing.assert_allclose(_numbers(cell), want, rtol=6e-3)
    listed = re.findall(r"^\| `([0-9a-f]{12})` \|", md, flags=re.M)
    assert sorted(listed) == sorted(r["point"] for r in rows if r["status"] != "ok")


def test_monte_carlo_panels_hold_every_point_and_the_maps_their_plane(mc):
    rows = table(mc)
    sweep = read_sweep(mc)
    assert sweep.sampled == ["plant.true_inertia_scale", "plant.true_damping_scale"]
    marks = [parse_mark("PME1:plant.true_inertia_scale=1.33,plant.true_damping_scale=1")]
    fig = figure(sweep, "rmse_rad", marks)
    for label in LABELS.values():
        mine = [r for r in rows if r["label"] == label]
        assert len(mine) == 25 and all(r["status"] == "ok" for r in mine)
        dots = artist(fig, f"points:{label}")
        assert len(dots) == 2  # a panel per sampled key
        for key, panel in zip(sweep.sampled, dots, strict=True):
            want = sorted((float(r[key]), 1e3 * float(r["rmse_rad"])) for r in mine)
            got = sorted(map(tuple, panel.get_offsets()))
            np.testing.assert_allclose(got, want, rtol=1e-12)
        trends = artist(fig, f"trend:{label}")
        assert [len(t.get_xdata()) for t in trends] == [10, 10]
        (plane,) = artist(fig, f"map:{label}")
        xy = plane.get_offsets()
        by_place = {(float(r[sweep.sampled[0]]), float(r[sweep.sampled[1]])):
                    1e3 * float(r["rmse_rad"]) for r in mine}  # fmt: skip
        assert len(xy) == len(by_place)
        for (x, y), c in zip(xy, plane.get_array(), strict=True):
            assert by_place[(x, y)] == pytest.approx(c, rel=1e-12)
    stars = [a for a in artist(fig, "mark:PME1") if hasattr(a, "get_offsets")]
    assert [tuple(s.get_offsets()[0]) for s in stars] == [(1.33, 1.0)] * 2  # in both maps
    lines = [a for a in artist(fig, "mark:PME1") if hasattr(a, "get_xdata")]
    assert sorted(line.get_xdata()[0] for line in lines) == [1.0, 1.33]


def test_report_draws_each_default_metric_the_table_has(grid, tmp_path):
    rows = table(grid)
    want = [m for m in DEFAULTS if rows[0].get(m) is not None and any(r[m] for r in rows)]
    assert "rmse_rad" in want and "mean_abs_current_a" not in want  # the ankle has no motor
    r = cli("report", grid, "--out", tmp_path / "rep", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    files = sorted(p.name for p in (tmp_path / "rep").iterdir())
    assert files == sorted([f"sweep_{m}.png" for m in want] + ["sweep.md"])
    assert [Path(line).name for line in r.stdout.split()] == [
        *(f"sweep_{m}.png" for m in want), "sweep.md"]  # fmt: skip
    pixels = image.imread(tmp_path / "rep" / "sweep_rmse_rad.png")
    assert pixels[..., :3].std() > 0.05  # not blank
    r = cli("report", grid, "--metric", "timing_us.pd.mean", "--out", tmp_path / "one",
            cwd=tmp_path)  # fmt: skip
    assert r.returncode == 0, r.stderr
    assert sorted(p.name for p in (tmp_path / "one").iterdir()) == [
        "sweep.md", "sweep_timing_us.pd.mean.png"]  # fmt: skip


@pytest.mark.parametrize(
    ("args", "needle"),
    [(["--metric", "rmse_rad", "--metric", "nope"], "--metric nope: is not a column of"),
     (["--metric", "message"], "--metric message: holds text, not numbers"),
     (["--mark", "X:plant.mass=1"], "--mark X: plant.mass is not a numeric swept key"),
     (["--mark", "nonsense"], "--mark nonsense: expected LABEL:KEY=NUMBER")],
)  # fmt: skip
def test_bad_metrics_and_marks_are_exit_2_and_write_nothing(grid, tmp_path, args, needle):
    r = cli("report", grid, *args, "--out", tmp_path / "rep", cwd=tmp_path)
    assert r.returncode == 2 and needle in r.stderr, r.stderr
    assert len(r.stderr.strip().splitlines()) == 1
    assert not (tmp_path / "rep").exists()


def test_metric_without_a_sweep_is_exit_2(grid, tmp_path):
    run = next(p for p in grid.iterdir() if (p / "metrics.json").is_file())
    r = cli("report", run, "--metric", "rmse_rad", "--out", tmp_path / "rep", cwd=tmp_path)
    assert r.returncode == 2 and "--metric: applies to sweep folders" in r.stderr


def _copy_tables(src: Path, dst: Path, drop: int = 0) -> list[dict]:
    """sweep.json and sweep.csv alone (no point folders), ``drop`` ok rows left out."""
    dst.mkdir()
    shutil.copy(src / "sweep.json", dst / "sweep.json")
    with (src / "sweep.csv").open(newline="") as f:
        reader = csv.DictReader(f)
        rows, fields = list(reader), reader.fieldnames
    dropped = [r for r in rows if r["status"] == "ok"][:drop]
    with (dst / "sweep.csv").open("w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=fields)
        w.writeheader()
        w.writerows(r for r in rows if r not in dropped)
    return dropped


def test_a_stopped_sweep_counts_the_points_not_run(grid, tmp_path):
    dropped = _copy_tables(grid, tmp_path / "stopped", drop=2)
    r = cli("report", tmp_path / "stopped", "--out", tmp_path / "rep", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    md = (tmp_path / "rep" / "sweep.md").read_text()
    assert "18 points: 16 ran, 6 failed, 2 not run yet" in md
    fig = figure(read_sweep(tmp_path / "stopped"), "rmse_rad")
    assert "16 points ran, 6 failed, 2 not run" in fig._suptitle.get_text()
    assert len(dropped) == 2


def test_a_damaged_table_is_exit_2_naming_it(grid, tmp_path):
    _copy_tables(grid, tmp_path / "bad")
    text = (tmp_path / "bad" / "sweep.csv").read_text()
    (tmp_path / "bad" / "sweep.csv").write_text(text + "ffffffffffff" + "," * text.count(",", 0,
                                                text.index("\n")) + "\n")  # fmt: skip
    r = cli("report", tmp_path / "bad", "--out", tmp_path / "rep", cwd=tmp_path)
    assert r.returncode == 2 and "bad/sweep.csv: line 20: point 'ffffffffffff'" in r.stderr
    assert not (tmp_path / "rep").exists()


def _hand_made(folder: Path, swept: list[str], points: list[dict]) -> Path:
    """A sweep folder in the bench's format: sweep.json and sweep.csv."""
    folder.mkdir()
    manifest = {"command": ["x", "sweep"], "swept": swept, "points": [
        {"point": f"{i:012x}", "scenario": f"s__{i:012x}", "base": p["base"],
         "values": p["values"]} for i, p in enumerate(points)]}  # fmt: skip
    (folder / "sweep.json").write_text(json.dumps(manifest))
    keys = [k for k in swept if k != "seed"]
    lines = ["point,scenario," + "".join(f"{k}," for k in keys) + "seed,status,message,rmse_rad"]
    for i, p in enumerate(points):
        vals = "".join(f"{json.dumps(p['values'][k])}," for k in keys)
        seed = p["values"].get("seed", 0)
        lines.append(f"{i:012x},s__{i:012x},{vals}{seed},ok,,{p['rmse']}")
    (folder / "sweep.csv").write_text("\n".join(lines) + "\n")
    return folder


def test_categories_and_bases_alone_are_drawn_at_their_places(tmp_path):
    pts = [{"base": "a.yaml", "values": {"eso.enabled": e}, "rmse": v}
           for e, v in ((False, 0.004), (True, 0.002))]  # fmt: skip
    fig = figure(read_sweep(_hand_made(tmp_path / "cat", ["eso.enabled"], pts)), "rmse_rad")
    (line,) = artist(fig, "median:a")
    assert list(line.get_xdata()) == [0.0, 1.0] and list(line.get_ydata()) == [4.0, 2.0]
    ticks = [t.get_text() for t in fig.axes[0].get_xticklabels()]
    assert ticks == ["false", "true"]
    pts = [
        {"base": b, "values": {"seed": s}, "rmse": v}
        for b, s, v in (("a.yaml", 0, 0.001), ("a.yaml", 1, 0.003), ("b.yaml", 0, 0.005))
    ]
    fig = figure(read_sweep(_hand_made(tmp_path / "seeds", ["seed"], pts)), "rmse_rad")
    (a,) = artist(fig, "median:a")
    (b,) = artist(fig, "median:b")
    assert list(a.get_ydata()) == [2.0] and list(b.get_ydata()) == [5.0]  # median of 1 and 3
    assert a.get_xdata()[0] < b.get_xdata()[0]  # the bases side by side
    (band,) = artist(fig, "band:a")  # the seeds' 10-90 % as a bar
    (segment,) = band.get_segments()
    np.testing.assert_allclose(sorted(segment[:, 1]), np.percentile([1.0, 3.0], [10, 90]))


def test_several_sweeps_go_to_folders_of_their_own(grid, mc, tmp_path):
    r = cli("report", grid, mc, "--metric", "rmse_rad", "--out", tmp_path / "rep", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    for name in ("grid", "mc"):
        assert sorted(p.name for p in (tmp_path / "rep" / name).iterdir()) == [
            "sweep.md", "sweep_rmse_rad.png"]  # fmt: skip
