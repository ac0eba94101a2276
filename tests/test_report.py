"""``aafo-bench report``: one PNG per run, of the promised pixel size and not blank, named by
its folder; the paper-table markdown from ``report`` (from each table's own runs) and
``reproduce --markdown`` against the paper's values."""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pytest
import yaml
from matplotlib import image

from aafo_bench.outputs.report import (
    DPI,
    FIGSIZE_IN,
    complete_tables,
    format_markdown,
    table_problems,
    write_tables,
)
from aafo_bench.outputs.reproduce import rows
from aafo_bench.paper import (
    CONTROLLERS_TABLE1,
    CONTROLLERS_TABLE2,
    DISTURBANCES_TABLE1,
    DISTURBANCES_TABLE2,
    TABLE1_RMSE_RAD,
    TABLE2,
)
from tests.conftest import SCENARIOS
from tests.test_cli import run_main, write_scenario


@pytest.fixture(scope="module")
def runs(tmp_path_factory) -> Path:
    """Two short runs, without recordings."""
    from aafo_bench.cli.main import main

    tmp = tmp_path_factory.mktemp("runs")
    paths = [
        str(write_scenario(tmp / f"{src}.yaml", src, {"duration_s": 0.3, "metrics.settle_s": 0.1}))
        for src in ("mpc_eso__sine", "pd__none")
    ]
    out = tmp / "out"
    assert main(["run", *paths, "--out", str(out), "--no-record", "--quiet", "--jobs", "1"]) == 0
    return out


def test_report_writes_one_png_per_run(runs, tmp_path, capsys):
    out = tmp_path / "figs"
    rc, stdout, err = run_main(capsys, "report", str(runs), "--out", str(out))
    assert rc == 0, err
    pngs = sorted(out.glob("*.png"))
    assert [p.name for p in pngs] == ["t1_mpc_eso_sine.png", "t1_pd_none.png"]
    assert [Path(line) for line in stdout.split()] == pngs
    for p in pngs:
        assert p.stat().st_size > 10_000
        pixels = image.imread(p)
        h, w = pixels.shape[:2]
        assert (w, h) == (round(FIGSIZE_IN[0] * DPI), round(FIGSIZE_IN[1] * DPI))
        assert pixels[..., :3].std() > 0.05  # not blank
    assert not (out / "table1.md").exists()  # 2 of 24 cells
    assert "no table1.md: 22 of 24 cells missing" in err


def test_report_of_one_run_folder(runs, tmp_path, capsys):
    out = tmp_path / "one"
    rc, _, err = run_main(capsys, "report", str(runs / "t1_pd_none"), "--out", str(out))
    assert rc == 0, err
    assert [p.name for p in out.iterdir()] == ["t1_pd_none.png"]


@pytest.mark.parametrize("case", ["missing", "empty", "no-samples"])
def test_report_bad_input(runs, tmp_path, capsys, case):
    if case == "missing":
        arg, needle = tmp_path / "nope", "no such folder"
    elif case == "empty":
        arg, needle = tmp_path / "empty", "holds no run"
        arg.mkdir()
    else:
        arg, needle = tmp_path / "old", "no samples.npz"
        (arg / "r").mkdir(parents=True)
        (arg / "r" / "metrics.json").write_text("{}")
    out = tmp_path / "figs"
    rc, stdout, err = run_main(capsys, "report", str(runs), str(arg), "--out", str(out))
    assert rc == 2 and stdout == "" and needle in err and str(arg) in err
    assert not out.exists()


def shipped_cells(table: str) -> dict[tuple[str, str], str]:
    """Each cell of a table -> the name of its shipped scenario, read off the files: the
    controller from the file's stem (``mpc_eso_pme1__gait`` is MPC+ESO PME1 / gait)."""
    words = {"mpc": "MPC", "pd": "PD", "eso": "+ESO", "pme1": " PME1", "pme2": " PME2"}
    out = {}
    for path in sorted((SCENARIOS / table).glob("*.yaml")):
        controller, disturbance = path.stem.split("__")
        label = "".join(words[w] for w in controller.split("_"))
        out[(label, disturbance)] = yaml.safe_load(path.read_text())["name"]
    return out


def fake_results(factor: float = 2.0) -> list[dict]:
    """Every cell of Table 1, named as its shipped scenario, with ``factor`` times the
    paper's RMSE."""
    names = shipped_cells("table1")
    return [
        {
            "scenario": names[(c, d)],
            "controller": c,
            "disturbance": d,
            "plant": "ankle",
            "rmse_rad": factor * TABLE1_RMSE_RAD[(c, d)],
            "timing_us": {"pd": {"mean": 1.0, "std": 0.0, "max": 1.0, "calls": 1}},
        }
        for c in CONTROLLERS_TABLE1
        for d in DISTURBANCES_TABLE1
    ]


def fake_results2(factor: float = 3.0) -> list[dict]:
    """Every cell of Table 2 on the stand, ``factor`` times the paper's values."""
    names = shipped_cells("table2")
    return [
        {
            "scenario": names[(c, d)],
            "controller": c,
            "disturbance": d,
            "plant": "stand",
            "rmse_rad": factor * TABLE2[("rmse_rad", c, d)],
            "mean_abs_current_a": factor * TABLE2[("mean_abs_current_a", c, d)],
            "timing_us": {"pd": {"mean": 1.0, "std": 0.0, "max": 1.0, "calls": 1}},
        }
        for c in CONTROLLERS_TABLE2
        for d in DISTURBANCES_TABLE2
    ]


def fake_run(folder: Path, metrics: dict, edits: list[str] | None = None) -> Path:
    """A run folder as ``run`` writes it: metrics.json, a small samples.npz and, for a run
    of a shipped scenario, its scenario.json (with ``--set``-style ``edits``)."""
    from aafo_bench.outputs.report import shipped_files
    from aafo_bench.scenario.loader import load_scenario

    folder.mkdir(parents=True)
    (folder / "metrics.json").write_text(json.dumps(metrics))
    for table in ("table1", "table2"):
        if (path := shipped_files(table).get(metrics["scenario"])) is not None:
            sc = load_scenario(path, edits or [])
            (folder / "scenario.json").write_text(sc.model_dump_json(indent=2) + "\n")
    t = np.linspace(0.0, 1.0, 11)
    zero = np.zeros_like(t)
    np.savez(folder / "samples.npz", t=t, ref=np.sin(t), angle=np.sin(t) * 0.9, u=t, u_d=zero,
             tau_dist=zero)  # fmt: skip
    return folder


def parse_markdown(text: str) -> dict[str, list[str]]:
    """The first table of a markdown text: controller -> cells."""
    table = {}
    for line in text.splitlines():
        if line.startswith("| ") and not line.startswith("| controller"):
            cells = [c.strip() for c in line.strip("|").split("|")]
            table.setdefault(cells[0], cells[1:])
    return table


def test_format_markdown_against_the_paper():
    text = format_markdown(rows("table1", fake_results(2.0)))
    table = parse_markdown(text)
    assert set(CONTROLLERS_TABLE1) <= set(table)
    header = next(line for line in text.splitlines() if line.startswith("| controller"))
    assert [c.strip() for c in header.strip("|").split("|")][1:] == list(DISTURBANCES_TABLE1)
    for c in CONTROLLERS_TABLE1:
        for d, cell in zip(DISTURBANCES_TABLE1, table[c], strict=True):
            ours, paper, ratio = re.fullmatch(r"(\S+) / (\S+) \((\S+)\)", cell).groups()
            assert float(paper) == pytest.approx(TABLE1_RMSE_RAD[(c, d)] * 1e3, rel=5e-3)
            assert float(ours) == pytest.approx(2 * float(paper), rel=5e-3)
            assert ratio == "2.00"
    assert "| MPC | 4.18 / 2.09 (2.00) | 672 / 336 (2.00) | 1080 / 540 (2.00) |" in text


def test_tables_only_when_complete(tmp_path):
    results = fake_results()
    assert set(complete_tables(results)) == {"table1"}
    assert write_tables(results, tmp_path) == [tmp_path / "table1.md"]
    assert "MPC+ESO PME2" in (tmp_path / "table1.md").read_text()
    assert complete_tables(results[1:]) == {}
    assert complete_tables([*results, results[0]]) == {}  # a cell twice is ambiguous


def test_only_runs_of_the_tables_scenarios_belong_to_them():
    results = fake_results()
    custom = {**results[0], "scenario": "my_own_mpc"}  # the same cell, not the table's file
    assert set(complete_tables([*results, custom])) == {"table1"}
    point = {**results[0], "scenario": results[0]["scenario"] + "__0123456789ab"}  # a sweep's
    assert set(complete_tables([*results[1:], point])) == set()
    assert table_problems([point, custom]) == {}
    on_the_stand = {**results[0], "plant": "stand"}
    assert complete_tables([*results[1:], on_the_stand]) == {}


def test_a_folder_of_both_tables_runs_gives_both(tmp_path, capsys):
    runs = tmp_path / "runs"
    for m in [*fake_results(2.0), *fake_results2(3.0)]:
        fake_run(runs / m["scenario"], m)
    mine = {**fake_results()[4], "scenario": "mine"}  # a run of one's own, in a table's cell
    fake_run(runs / "nested" / "mine", mine)
    out = tmp_path / "rep"
    rc, stdout, err = run_main(capsys, "report", str(runs), "--out", str(out))
    assert rc == 0, err
    assert err == ""  # both tables complete; nothing said about the run of one's own
    assert len(stdout.split()) == 32 + 1 + 2
    assert (out / "nested" / "mine.png").is_file() and len(list(out.glob("*.png"))) == 32
    t1 = parse_markdown((out / "table1.md").read_text())
    for (c, d), v in TABLE1_RMSE_RAD.items():
        cell = t1[c][DISTURBANCES_TABLE1.index(d)]
        ours, paper, ratio = re.fullmatch(r"(\S+) / (\S+) \((\S+)\)", cell).groups()
        assert float(ours) == pytest.approx(2e3 * v, rel=5e-3) and ratio == "2.00"
        assert float(paper) == pytest.approx(1e3 * v, rel=5e-3)
    t2 = parse_markdown((out / "table2.md").read_text())  # its first table: rmse_rad
    for c in CONTROLLERS_TABLE2:
        for d, cell in zip(DISTURBANCES_TABLE2, t2[c], strict=True):
            ours = float(cell.split(" / ")[0])
            assert ours == pytest.approx(3e3 * TABLE2[("rmse_rad", c, d)], rel=5e-3)
            assert cell.endswith("(3.00)")


def test_a_table_with_runs_not_as_shipped_says_which_and_how(tmp_path, capsys):
    """A cell rerun later with another --set is named in table1.md and on stderr, so a
    folder of mixed settings is not taken for the paper's table; so are edits all share."""
    results = fake_results(2.0)
    redone = results[5]["scenario"]
    for m in results:
        edits = ["duration_s=2.2"] + (["controller.rate_hz=50"] if m["scenario"] == redone else [])
        fake_run(tmp_path / "runs" / m["scenario"], m, edits)
    out = tmp_path / "rep"
    rc, _, err = run_main(capsys, "report", str(tmp_path / "runs"), "--out", str(out))
    assert rc == 0, err
    text = (out / "table1.md").read_text()
    assert "Not run as shipped" in text
    assert "* all 24 runs: duration_s = 2.2 (shipped 4.4)" in text
    line = f"* {tmp_path / 'runs' / redone}: controller.rate_hz = 50.0 (shipped "
    assert line in text and text.count("controller.rate_hz") == 1
    assert err.count("warning: table1.md: not run as shipped") == 2, err
    # as shipped: nothing said
    for m in results:
        (tmp_path / "runs" / m["scenario"] / "scenario.json").unlink()
        (tmp_path / "again" / m["scenario"]).parent.mkdir(exist_ok=True)
        fake_run(tmp_path / "again" / m["scenario"], m)
    rc, _, err = run_main(capsys, "report", str(tmp_path / "again"), "--out", str(tmp_path / "r2"))
    assert rc == 0 and err == "", err
    assert "Not run as shipped" not in (tmp_path / "r2" / "table1.md").read_text()


def test_custom_runs_say_nothing_about_the_tables(tmp_path, capsys):
    base = fake_results()[13]  # PD+ESO / gait, say
    fake_run(tmp_path / "runs" / "my_pd", {**base, "scenario": "my_pd"})
    fake_run(tmp_path / "runs" / "sweep_point", {**base, "scenario": base["scenario"] + "__ab12"})
    rc, stdout, err = run_main(capsys, "report", str(tmp_path / "runs"), "--out",
                               str(tmp_path / "rep"))  # fmt: skip
    assert rc == 0 and err == "", err
    assert sorted(p.name for p in (tmp_path / "rep").iterdir()) == ["my_pd.png", "sweep_point.png"]
    assert len(stdout.split()) == 2


def test_an_incomplete_table_is_named_alone(tmp_path, capsys):
    for m in [*fake_results2()[1:], *fake_results()[:3]]:
        fake_run(tmp_path / "runs" / m["scenario"], m)
    rc, _, err = run_main(capsys, "report", str(tmp_path / "runs"), "--out", str(tmp_path / "r"))
    assert rc == 0
    assert "no table2.md: 1 of 8 cells missing (e.g. MPC+ESO / none)" in err
    assert "no table1.md: 21 of 24 cells missing" in err


def test_figures_are_named_by_their_folders(tmp_path, capsys):
    """Two runs of one scenario in two folders: two figures, each its own run's."""
    from aafo_bench.outputs.report import figure_png, load_run

    m = fake_results()[0]
    a = fake_run(tmp_path / "runs" / "day1" / "x", m)
    b = fake_run(tmp_path / "runs" / "day2" / "x", {**m, "rmse_rad": 1.0})
    c = fake_run(tmp_path / "other" / "day1" / "x", {**m, "rmse_rad": 2.0})
    d = fake_run(tmp_path / "more" / "day1" / "x", {**m, "rmse_rad": 3.0})
    out = tmp_path / "rep"
    rc, stdout, err = run_main(capsys, "report", str(tmp_path / "runs"), str(c), str(d),
                               "--out", str(out))  # fmt: skip
    assert rc == 0, err
    want = {a: out / "runs" / "day1" / "x.png", b: out / "day2" / "x.png",
            c: out / "other" / "day1" / "x.png", d: out / "more" / "day1" / "x.png"}  # fmt: skip
    assert sorted(Path(line) for line in stdout.split()) == sorted(want.values())
    for run, png in want.items():
        assert png.read_bytes() == figure_png(*load_run(run))


def test_reproduce_markdown(tmp_path, capsys):
    md, js = tmp_path / "t1.md", tmp_path / "t1.json"
    rc, _, err = run_main(
        capsys,
        "reproduce",
        "table1",
        "--set",
        "duration_s=0.02",
        "--set",
        "metrics.settle_s=0",
        "--json",
        str(js),
        "--markdown",
        str(md),
        "--quiet",
    )
    assert rc == 0, err
    table = parse_markdown(md.read_text())
    rows_ = json.loads(js.read_text())["rows"]
    assert len(rows_) == len(CONTROLLERS_TABLE1) * len(DISTURBANCES_TABLE1)  # not vacuous
    for r in rows_:
        cell = table[r["controller"]][DISTURBANCES_TABLE1.index(r["disturbance"])]
        assert cell.endswith(f"({r['ratio']:.2f})")
        paper = float(cell.split(" / ")[1].split(" (")[0])
        assert np.isclose(
            paper, TABLE1_RMSE_RAD[(r["controller"], r["disturbance"])] * 1e3, rtol=5e-3
        )


@pytest.mark.parametrize(
    ("plant", "disturbance", "controller", "says"),
    [
        ("ankle", "none", "PD", "PD, no disturbance"),
        ("ankle", "gait", "PD+ESO", "PD+ESO, gait disturbance"),
        ("stand", "heavy", "MPC+ESO", "MPC+ESO, heavy springs"),
        ("stand", "none", "PD+ESO", "PD+ESO, no springs"),
    ],
)
def test_the_figure_title_reads_naturally(plant, disturbance, controller, says):
    from aafo_bench.outputs.report import figure

    t = np.linspace(0.0, 1.0, 11)
    samples = {"t": t, "ref": t, "angle": t, "u_d": 0 * t, "tau_a": 0 * t, "u": 0 * t}
    metrics = {
        "scenario": "s",
        "controller": controller,
        "disturbance": disturbance,
        "plant": plant,
        "rmse_rad": 1e-3,
    }
    assert figure(metrics, samples).get_suptitle() == f"s: {says} - RMSE 1e-3 rad"
