"""``aafo-bench report``: one PNG per run, of the promised pixel size and not blank; the
paper-table markdown from ``report`` and ``reproduce --markdown`` against the paper's values."""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pytest
from matplotlib import image

from aafo_bench.outputs.report import (
    DPI,
    FIGSIZE_IN,
    complete_tables,
    format_markdown,
    write_tables,
)
from aafo_bench.outputs.reproduce import rows
from aafo_bench.paper import CONTROLLERS_TABLE1, DISTURBANCES_TABLE1, TABLE1_RMSE_RAD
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


def fake_results(factor: float = 2.0) -> list[dict]:
    """Every cell of Table 1 with ``factor`` times the paper's RMSE."""
    return [
        {
            "scenario": f"s_{c}_{d}",
            "controller": c,
            "disturbance": d,
            "rmse_rad": factor * TABLE1_RMSE_RAD[(c, d)],
            "timing_us": {"pd": {"mean": 1.0, "std": 0.0, "max": 1.0, "calls": 1}},
        }
        for c in CONTROLLERS_TABLE1
        for d in DISTURBANCES_TABLE1
    ]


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
