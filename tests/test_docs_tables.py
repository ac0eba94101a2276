"""The docs' generated tables (``reproduce --markdown-into / --check-markdown``).

References: hand-made markdown and hand computations of the check's tolerance, the paper's
own values (on which every claim of the paper holds), and run folders made from the
paper's values. The comparison of the shipped docs with a fresh run is `.ci/run`'s step
(it reuses the runs of the `check` step); here the documented tables are held to the
paper's values they quote.
"""

from __future__ import annotations

import json
import math
import re
from pathlib import Path

import pytest

from aafo_bench.outputs import claims
from aafo_bench.outputs.claims import Cells, paper_cells
from aafo_bench.outputs.doc_regions import Num, _half_unit, compare, find, render, rewrite
from aafo_bench.outputs.doc_tables import region_names
from aafo_bench.paper import TABLE1_RMSE_RAD, TABLE2
from aafo_bench.scenario.loader import load_all
from tests.conftest import ROOT, SCENARIOS
from tests.test_cli import run_main

TEXT = """Intro, 1.5 and 42 stay.

<!-- reproduce table1 -->
old 1
<!-- /reproduce table1 -->

A quoted marker `<!-- reproduce table1 -->` is none.
<!-- reproduce table2 -->
kept
<!-- /reproduce table2 -->
"""


def test_rewrite_replaces_the_named_regions_and_nothing_else():
    got = rewrite(TEXT, {"table1": "new\nlines"})
    assert got == TEXT.replace("old 1\n", "\nnew\nlines\n\n")
    assert set(find(TEXT)) == {"table1", "table2"}


@pytest.mark.parametrize(
    ("text", "why"),
    [
        ("<!-- reproduce table1 -->\nx\n", "never closed"),
        ("<!-- /reproduce table1 -->\n", "not open"),
        ("<!-- reproduce table1 -->\n<!-- reproduce table2 -->\n", "opens inside"),
        ("<!-- reproduce table1 -->\n<!-- /reproduce table1 -->\n" * 2, "a second region"),
    ],
)
def test_markers_must_pair(text, why):
    with pytest.raises(ValueError, match=why):
        find(text, "doc.md")


def test_half_a_unit_of_the_last_printed_digit():
    assert _half_unit("0.38") == pytest.approx(0.005)
    assert _half_unit("101") == 0.5
    assert _half_unit("1.6e-05") == pytest.approx(5e-7)


def _check(doc: str, *parts, tol: float = 0.01) -> list[str]:
    return compare(doc, [("| a | ", *parts, " |")], tol, "doc.md")


def test_each_number_is_held_to_the_tolerance_plus_its_rounding():
    fresh = Num(100.0, ".1f")  # allowed: 1 % of 100 + half of 0.1 = 1.05
    assert _check("| a | 100.9 |", fresh) == []
    assert _check("| a | 98.96 |", fresh) != []  # 1.04 > 1 % + half of 0.01
    (problem,) = _check("| a | 101.1 |", fresh)
    assert "row 'a', 'column 1'" in problem and "documented 101.1" in problem
    three = Num(101.49, ".0f")  # allowed: 1.0149 + 0.5
    assert _check("| a | 103 |", three) == [] and _check("| a | 104 |", three) != []
    assert _check("| a | 1.6e-05 |", Num(1.64e-5, ".1e", 0.5)) == []


def test_a_count_moves_only_by_its_slack():
    assert _check("| a | 18 |", Num(17, "d", 0.0)) != []
    assert _check("| a | 18 |", Num(17, "d", 0.0, slack=1)) == []


def test_words_and_lines_must_match():
    (problem,) = _check("| b | 100.0 |", Num(100.0, ".1f"))
    assert "documented '| b | 100.0 |'" in problem and "fresh '| a | 100.0 |'" in problem
    assert "2 lines documented, 1 fresh" in compare("x\ny", [("x",)], 0.01, "doc.md")[0]


def test_a_replicated_cell_gets_three_standard_errors_of_a_difference_of_means():
    spread = {"count": 8, "spread": {"rmse_rad": {"std": 0.04}}}
    cells = Cells({("A", "none"): {"rmse_rad": 2.0, "replicates": spread}}, tol=0.01)
    # 3 * sqrt(2) * 0.04 / sqrt(8) / 2.0 = 0.03
    assert cells.tol("A", "none") == pytest.approx(0.03)
    spread["spread"]["rmse_rad"]["std"] = 0.001  # 0.00075 < 0.01
    assert cells.tol("A", "none") == 0.01


@pytest.mark.parametrize("table", ["table1", "table2"])
def test_every_claim_of_the_paper_holds_on_the_papers_values(table):
    found = getattr(claims, table)(paper_cells(table))
    assert len(found) >= 6
    for c in found:
        assert c.holds and c.total > 0, c.text
    if table == "table1":
        assert sum(c.total for c in found if c.paper) == 22  # as the paper's text counts


def test_claims_count_by_hand():
    cells = paper_cells("table1")
    for d in ("none", "gait", "sine"):  # PD+ESO at half MPC+ESO: MPC+ESO below it nowhere
        cells.by_cell[("PD+ESO", d)]["rmse_rad"] = 0.5 * cells("MPC+ESO", d)
    cells.by_cell[("PD+ESO PME1", "none")]["rmse_rad"] = 0.995 * cells("MPC+ESO PME1", "none")
    cells.base = 0.01
    first = claims.table1(cells)[0]
    assert (first.held, first.total, first.near) == (2, 6, 1)  # PME1 gait and sine hold


def test_cells_within_a_factor_of_1p5_by_hand():
    rows = [
        {"controller": "A", "disturbance": d, "metric": "rmse_rad", "ratio": r}
        for d, r in zip("wxyz", (1.0, 1.6, 0.66, 0.67), strict=True)
    ]
    cells = Cells({("A", d): {"rmse_rad": 1.0} for d in "wxyz"}, tol=0.01)
    got = claims.within(cells, rows)
    # 1.0 and 0.67 inside; near: 0.67 (0.0033 from 1/1.5, within 0.0067), not 0.66 (0.0067
    # from it, beyond 0.0066) nor 1.6
    assert (got.held, got.total, got.near) == (2, 4, 1)


DOCS = {
    "README.md": ["table1", "table2"],
    "docs/table1.md": region_names("table1"),
    "docs/table2.md": region_names("table2"),
}
CELL = re.compile(r"(\S+) / (\S+) \((\S+)\)")


@pytest.mark.parametrize("doc", sorted(DOCS))
def test_the_documented_tables_quote_the_paper_and_count_their_cells(doc):
    """Independent of the code that wrote them: each documented grid cell's paper value is
    the paper's, its ratio is its two numbers' to their rounding, and the documented count
    of cells within x1.5 is that of the documented ratios."""
    text = (ROOT / doc).read_text(encoding="utf-8")
    regions = find(text, doc)
    assert set(DOCS[doc]) <= set(regions)
    for name in DOCS[doc]:
        start, end = regions[name]
        body = text[start:end]
        assert body.strip(), name
        if name not in ("table1", "table2"):
            continue
        ratios, metric, header = [], None, []
        for line in body.splitlines():
            if line.startswith("`"):
                metric = line.split("`")[1]
            elif line.startswith("| controller"):
                header = [c.strip() for c in line.strip("|").split("|")][1:]
            elif line.startswith("| ") and metric:
                cells = [c.strip() for c in line.strip("|").split("|")]
                for d, cell in zip(header, cells[1:], strict=True):
                    ours, paper, ratio = (float(x) for x in CELL.fullmatch(cell).groups())
                    if name == "table1":
                        want = TABLE1_RMSE_RAD[(cells[0], d)]
                    else:
                        want = TABLE2[(metric, cells[0], d)]
                    assert paper == pytest.approx(want * 1e3, rel=5e-3), (cells[0], d)
                    assert ratio == pytest.approx(ours / paper, rel=0.01, abs=0.006)
                    ratios.append(ratio)
        count = re.search(r"\*\*(\d+) of (\d+)\*\* cells", body)
        assert count is not None
        assert int(count[2]) == len(ratios) == (24 if name == "table1" else 16)
        assert int(count[1]) == sum(1 / 1.5 <= r <= 1.5 for r in ratios)


def _fake_runs(folder: Path, factor: float = 2.0) -> list:
    """Run folders of the shipped Table 1 scenarios, each with ``factor`` x the paper's RMSE."""
    scenarios = load_all([SCENARIOS / "table1"])
    for sc in scenarios:
        run = folder / sc.name
        run.mkdir(parents=True)
        (run / "scenario.json").write_text(sc.model_dump_json(indent=2) + "\n")
        cell = (sc.controller_label, sc.disturbance_label)
        metrics = {
            "scenario": sc.name,
            "controller": cell[0],
            "disturbance": cell[1],
            "rmse_rad": factor * TABLE1_RMSE_RAD[cell],
            "timing_us": {},
        }
        (run / "metrics.json").write_text(json.dumps(metrics))
    return scenarios


def _scale(folder: Path, name: str, factor: float) -> None:
    path = folder / name / "metrics.json"
    m = json.loads(path.read_text())
    m["rmse_rad"] *= factor
    path.write_text(json.dumps(m))


def test_markdown_into_and_check_markdown_from_run_folders(tmp_path, capsys):
    runs, doc = tmp_path / "runs", tmp_path / "doc.md"
    _fake_runs(runs)
    before = "Words 3.1 stay.\n\n<!-- reproduce table1 -->\n<!-- /reproduce table1 -->\n\nEnd 7.\n"
    doc.write_text(before)
    args = ("reproduce", "table1", "--from-runs", str(runs), "--quiet")
    rc, _, err = run_main(capsys, *args, "--markdown-into", str(doc))
    assert rc == 0, err
    text = doc.read_text()
    assert text.startswith("Words 3.1 stay.\n\n<!-- reproduce table1 -->\n")
    assert text.endswith("<!-- /reproduce table1 -->\n\nEnd 7.\n")
    assert "| MPC | 4.18 / 2.09 (2.00) | 672 / 336 (2.00) | 1080 / 540 (2.00) |" in text
    assert "**0 of 24** cells" in text  # twice the paper's: none within x1.5

    check = (*args, "--check-markdown", str(doc))
    assert run_main(capsys, *check)[0] == 0
    _scale(runs, "t1_mpc_none", 1.005)  # 0.5 %: within 1 %
    assert run_main(capsys, *check)[0] == 0
    _scale(runs, "t1_mpc_none", 1.02)
    rc, out, _ = run_main(capsys, *check)
    assert rc == 1 and "differs:" in out and "row 'MPC', 'none'" in out
    rc, out, _ = run_main(capsys, *check, "--tolerance", "0.05")
    assert rc == 0, out


def test_docs_options_are_checked_before_anything_runs(tmp_path, capsys):
    runs, doc = tmp_path / "runs", tmp_path / "doc.md"
    scenarios = _fake_runs(runs)
    doc.write_text("no region\n")
    args = ("reproduce", "table1", "--from-runs", str(runs))
    rc, _, err = run_main(capsys, *args, "--check-markdown", str(doc))
    assert rc == 2 and "holds no region of table1" in err
    doc.write_text("<!-- reproduce table1 typo -->\n<!-- /reproduce table1 typo -->\n")
    rc, _, err = run_main(capsys, *args, "--markdown-into", str(doc))
    assert rc == 2 and "no region 'table1 typo'" in err
    doc.write_text("<!-- reproduce table1 -->\n<!-- /reproduce table1 -->\n")
    rc, _, err = run_main(capsys, *args, "--markdown-into", str(doc), "--set", "seed=1")
    assert rc == 2 and "not with --set" in err
    (runs / scenarios[0].name / "scenario.json").write_text("{}\n")
    rc, _, err = run_main(capsys, *args, "--markdown-into", str(doc))
    assert rc == 2 and "run from another version of scenario" in err
    assert doc.read_text() == "<!-- reproduce table1 -->\n<!-- /reproduce table1 -->\n"


def test_a_generated_region_renders_what_it_compares():
    lines = [
        (
            "x ",
            Num(math.pi, ".2f"),
            " y",
        )
    ]
    assert render(lines) == "x 3.14 y"
    assert compare(render(lines), lines, 0.0, "doc.md") == []
