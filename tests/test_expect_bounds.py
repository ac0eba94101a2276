"""The shipped `expect:` gates are what their files say: 1.25 x ours, two significant
figures up (``tools/expect_bounds.py`` writes them from a fresh run).

Each table's scenarios run once per session (``conftest.shipped``, shared with the table
tests), so this costs nothing beyond them.
"""

from __future__ import annotations

import importlib.util
import json
import subprocess
import sys

import pytest

from aafo_bench.scenario.loader import load_all
from tests.conftest import ROOT, SCENARIOS

GATED = ("rmse_rad", "mean_abs_current_a")
# 1.25 x ours rounded up to two significant figures lies in [1.25, 1.375) x ours; a
# rounding-level change may move ours by 1 % (the docs' check tolerance)
LOW, HIGH = 1.25 / 1.01, 1.25 * 1.1 * 1.01


def _tool():
    path = ROOT / "tools" / "expect_bounds.py"
    spec = importlib.util.spec_from_file_location("expect_bounds", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


@pytest.mark.parametrize("table", ["table1", "table2"])
def test_every_shipped_gate_is_1p25_times_ours_rounded_up(shipped, table):
    ours = shipped(table)
    off = {}
    for sc in load_all([SCENARIOS / table]):
        for key in GATED:
            bound = sc.expect.get(key)
            if bound is None:
                continue
            ratio = bound.max / ours[sc.name][key]
            if not LOW <= ratio < HIGH:
                off[(sc.name, key)] = (bound.max, round(ratio, 3))
    assert not off, f"regenerate with tools/expect_bounds.py: {off}"


@pytest.mark.parametrize(
    ("value", "gate", "text"),
    [(0.0722, 0.091, "0.091"), (0.000798, 0.0010, "0.0010"), (0.2, 0.25, "0.25"),
     (0.44, 0.55, "0.55"), (0.0072, 0.0090, "0.0090"), (8.0, 10.0, "10")],
)  # fmt: skip
def test_the_tool_rounds_1p25_times_up_to_two_significant_figures(value, gate, text):
    tool = _tool()
    assert tool.gate(value) == pytest.approx(gate, rel=1e-12)
    assert tool.text(tool.gate(value)) == text


def test_the_tool_rewrites_only_the_gated_numbers(tmp_path):
    """A run's metrics rewrite a copy of a shipped file: the two gates change, its
    comments and the closure bound do not; a run of another scenario version is refused."""
    src = (SCENARIOS / "table2" / "pd_eso__none.yaml").read_text()
    folder, runs = tmp_path / "sc", tmp_path / "runs"
    folder.mkdir()
    (folder / "s.yaml").write_text(src)
    (sc,) = load_all([folder / "s.yaml"])
    (runs / sc.name).mkdir(parents=True)
    labels = {"scenario": sc.name, "controller": "PD+ESO", "disturbance": "none"}
    metrics = {**labels, "rmse_rad": 0.08, "mean_abs_current_a": 0.5, "timing_us": {}}
    (runs / sc.name / "metrics.json").write_text(json.dumps(metrics))
    (runs / sc.name / "scenario.json").write_text(sc.model_dump_json(indent=2) + "\n")
    tool = [sys.executable, str(ROOT / "tools" / "expect_bounds.py"), str(runs), str(folder)]
    done = subprocess.run(tool, capture_output=True, text=True, cwd=ROOT, timeout=120)
    assert done.returncode == 0, done.stderr
    new = (folder / "s.yaml").read_text()
    assert "rmse_rad: {max: 0.10}" in new and "mean_abs_current_a: {max: 0.63}" in new
    old_lines = [ln for ln in src.splitlines() if "rmse_rad: {max" not in ln]
    new_lines = [ln for ln in new.splitlines() if "rmse_rad: {max" not in ln]
    assert [ln for ln in old_lines if "current_a: {max" not in ln] == [
        ln for ln in new_lines if "current_a: {max" not in ln
    ]
    again = subprocess.run(tool, capture_output=True, text=True, cwd=ROOT, timeout=120)
    assert again.returncode == 2 and "run it again" in again.stderr  # the file changed
    assert (folder / "s.yaml").read_text() == new
