"""Results that do not hang on rounding (docs/decisions.md D19, D20).

* The paper's solver makes an MPC run depend on rounding; the exact solver on the same
  loop does not, so the loop and the observer are not what amplifies.
* The MPC scenarios average replicates, as many as one run's spread needs: a 1e-9 change
  of a setting then moves Table 1's and Table 2's means by under 1 % (three standard errors
  of a difference of two means stay under 1 % in every replicated cell;
  ``tools/rounding.py`` measures every cell under six changes); PD+ESO runs do not move at
  all, with no replicates.
* Nothing that reaches a result goes through BLAS, whose kernel depends on the CPU, and the
  compiled kernels contain no fused multiply-add.
"""

from __future__ import annotations

import importlib.util
import io
import json
import math
import os
import platform
import re
import statistics
import subprocess
import sys

import pytest

from aafo_bench.loop.execute import run_many, run_pass
from aafo_bench.outputs.replicates import combine, expand, three_standard_errors
from aafo_bench.scenario.loader import load_all
from tests.conftest import ROOT, SCENARIOS

T1 = SCENARIOS / "table1"


def rmse(files, overrides=(), replicated=True) -> dict[str, float]:
    scenarios = load_all(files, list(overrides))
    runner = run_many if replicated else run_pass  # run_pass: each scenario once, as given
    runs = [m for _, m in sorted(runner(scenarios, None), key=lambda x: x[0])]
    return {sc.name: m["rmse_rad"] for sc, m in zip(scenarios, runs, strict=True)}


def test_the_paper_solver_not_the_loop_is_what_hangs_on_rounding():
    files = [T1 / "mpc_eso__sine.yaml"]
    base = ["replicates.count=1", "duration_s=2.2"]
    nudge = ["eso.omega0_rad_s=100.0000001"]
    paper = [rmse(files, base + n, replicated=False) for n in ([], nudge)]
    exact = [rmse(files, [*base, "controller.solver=exact", *n], False) for n in ([], nudge)]
    (name,) = paper[0]
    assert abs(exact[1][name] / exact[0][name] - 1) < 1e-6  # a continuous controller
    assert abs(paper[1][name] / paper[0][name] - 1) > 1e-4  # the paper's solver


def test_pd_eso_does_not_move_under_a_1e9_change():
    files = [T1 / "pd_eso__sine.yaml", T1 / "pd_eso_pme2__gait.yaml"]
    base = rmse(files, replicated=False)
    for change in ("eso.omega0_rad_s=100.0000001", "plant.damping_nms_per_rad=0.38000000038"):
        moved = rmse(files, [change], replicated=False)
        for name, value in base.items():
            assert abs(moved[name] / value - 1) < 1e-9, (name, change)


CHANGES = ("eso.omega0_rad_s=100.0000001", "plant.damping_nms_per_rad=0.38000000038")


def moved(shipped, table: str, stems, changes, metrics=("rmse_rad",)) -> dict[tuple, float]:
    """``moved / shipped - 1`` per (scenario, change, metric): each scenario run as shipped
    (``conftest.shipped``) and again under each 1e-9 change, replicated as shipped."""
    files = [SCENARIOS / table / f"{s}.yaml" for s in stems]
    base = shipped(table)
    out = {}
    for change in changes:
        scenarios = load_all(files, [change])
        for i, m in run_many(scenarios, None):
            name = scenarios[i].name
            for k in metrics:
                out[(name, change, k)] = m[k] / base[name][k] - 1
    return out


def test_a_1e9_change_moves_no_replicated_table1_mean_by_1_percent(shipped):
    """Representative cells (nominal gait, PME2 sine) and the three widest (PME1 sine, PME2
    undisturbed and sine; their files average more replicates), under a 1e-9 change of the
    observer and of the plant."""
    stems = ["mpc_eso__gait", "mpc_eso_pme1__sine", "mpc_eso_pme2__none", "mpc_eso_pme2__sine"]
    got = moved(shipped, "table1", stems, CHANGES)
    assert max(abs(v) for v in got.values()) < 0.01, got


T2_WIDEST = ["mpc_eso__none", "mpc_eso__heavy"]  # one run's sd 3.6-3.7 % (docs/table2.md)
T2_METRICS = ("rmse_rad", "mean_abs_current_a")


def test_a_1e9_change_moves_no_replicated_table2_mean_by_1_percent(shipped):
    """The stand's two widest MPC+ESO cells (their files average 288 replicates, sized so
    that three standard errors of the difference of two means stay under 1 %), RMSE and
    mean current, under a 1e-9 change of the observer. tools/rounding.py runs every cell
    under six changes (D20's table)."""
    got = moved(shipped, "table2", T2_WIDEST, CHANGES[:1], T2_METRICS)
    assert max(abs(v) for v in got.values()) < 0.01, got


@pytest.mark.parametrize("table", ["table1", "table2"])
def test_every_replicated_cell_has_enough_replicates_for_1_percent(shipped, table):
    """The sizing rule of the shipped files (D20): with each cell's own spread as the
    shipped run measured it, three standard errors of the difference of two means,
    ``3 sqrt(2) sd / sqrt(n)``, stay under 1 % for every reported metric."""
    metrics = ("rmse_rad",) if table == "table1" else T2_METRICS
    wide = {}
    for name, m in shipped(table).items():
        count = (m.get("replicates") or {}).get("count", 1)
        for metric in metrics if count > 1 else ():
            se3 = three_standard_errors(m, metric)
            if se3 is None or se3 >= 0.01:
                wide[(name, metric)] = (count, se3)
    assert not wide, wide


def test_replicates_multiply_the_setting_and_average_against_statistics():
    (sc,) = load_all([T1 / "mpc_eso__none.yaml"], ["replicates.count=3"])
    reps = expand(sc)
    assert [r.plant.inertia_kg_m2 / sc.plant.inertia_kg_m2 for r in reps] == [
        1.0 + 1e-7,
        1.0 + 2e-7,
    ]
    runs = [{"rmse_rad": v, "status": "ok", "seed": 0} for v in (1.0, 2.0, 4.0)]
    out = combine(sc, runs)
    assert out["rmse_rad"] == pytest.approx(statistics.mean([1.0, 2.0, 4.0]))
    spread = out["replicates"]["spread"]["rmse_rad"]
    assert spread["std"] == pytest.approx(statistics.stdev([1.0, 2.0, 4.0]))
    assert (spread["min"], spread["max"], out["replicates"]["count"]) == (1.0, 4.0, 3)
    failed = combine(sc, [*runs[:2], {"rmse_rad": 1.0, "status": "diverged", "seed": 0}])
    assert failed["status"] == "diverged"
    # 24 equal values: the mean is the value itself (fsum / 24 gives 0.05000000000000001)
    same = combine(sc, [{"sim_time_s": 0.05, "status": "ok", "seed": 0}] * 24)
    assert math.fsum([0.05] * 24) / 24 != 0.05
    assert same["sim_time_s"] == 0.05
    assert same["replicates"]["spread"]["sim_time_s"]["std"] == 0.0


def cli(*args, env=None):
    cmd = [sys.executable, "-m", "aafo_bench", *args]
    return subprocess.run(cmd, capture_output=True, text=True, cwd=ROOT, timeout=300, env=env)


def test_a_replicate_setting_that_is_not_a_number_is_an_input_error(tmp_path):
    done = cli("run", str(T1 / "pd__none.yaml"), "--set", "replicates.count=2",
               "--set", "replicates.setting=plant.variant", "--out", str(tmp_path))  # fmt: skip
    assert done.returncode == 2
    assert "replicates.setting" in done.stderr


def test_run_reports_the_replicates_progress_with_the_time_left(tmp_path):
    """The further replicates run before any scenario finishes: a line each tenth."""
    done = cli("run", str(T1 / "pd__none.yaml"), "--set", "replicates.count=21",
               "--duration", "0.02", "--no-record", "--out", str(tmp_path))  # fmt: skip
    assert done.returncode == 0, done.stderr
    lines = done.stdout.splitlines()
    progress = [ln for ln in lines if ln.startswith("  replicates ")]
    assert [ln.split()[1] for ln in progress] == [f"{2 * k}/20" for k in range(1, 11)]
    assert all("eta" in ln for ln in progress[:-1]) and "eta" not in progress[-1]
    assert lines.index(progress[-1]) < next(i for i, ln in enumerate(lines) if "[1/1]" in ln)


def test_the_replicates_time_left_is_the_pace_so_far():
    from aafo_bench.loop.execute import ReplicateProgress

    out, now = io.StringIO(), [0.0]
    progress = ReplicateProgress(out, clock=lambda: now[0])
    for done in range(1, 41):
        now[0] = 0.5 * done  # half a second per replicate
        progress(done, 40)
    lines = out.getvalue().splitlines()
    assert len(lines) == 10  # 4, 8, ..., 40
    assert lines[0].split() == ["replicates", "4/40", "(eta", "18", "s)"]  # 36 left x 0.5 s
    assert lines[-1].split() == ["replicates", "40/40"]


@pytest.mark.skipif(platform.machine() not in ("x86_64", "AMD64"), reason="x86 BLAS kernels")
def test_results_do_not_depend_on_the_blas_kernel(tmp_path):
    """OpenBLAS picks a kernel per CPU; forcing older ones changes no bit of a run."""
    out = {}
    for core in ("", "Prescott", "Nehalem"):
        env = {**os.environ, "OPENBLAS_CORETYPE": core} if core else dict(os.environ)
        folder = tmp_path / (core or "default")
        done = cli("run", str(T1 / "mpc_eso__sine.yaml"), "--set", "replicates.count=1",
                   "--duration", "1.5", "--no-record", "--out", str(folder), env=env)  # fmt: skip
        assert done.returncode == 0, done.stderr
        metrics = json.loads((folder / "t1_mpc_eso_sine" / "metrics.json").read_text())
        out[core] = (metrics["rmse_rad"], metrics["max_abs_error_rad"])
    assert len(set(out.values())) == 1, out


FMA_PROBE = """
import re, numpy as np
from controllers import eso_kernel, mpc_kernel
p = np.full(22, 0.5); p[7] = 1.0; p[14] = 1.0; p[15], p[16] = -1.0, 1.0
r, q = np.zeros(5), np.ones(5)
mpc_kernel.solve_paper(np.ones(3), 0.0, 0.0, r, 0.0, q, np.ones(3), np.ones(3), p,
                       3, 2, 1e-3, 1e-12, 1.0)
mpc_kernel.initial_horizon(0.0, 0.0, r, 3, 0.65, True, p)
eso_kernel.update(np.zeros(3), np.ones(13), 0.0, 0.0)
for f in (mpc_kernel.solve_paper, mpc_kernel.cost, mpc_kernel.initial_horizon, eso_kernel.update):
    for sig in f.signatures:
        asm, ir = f.inspect_asm(sig), f.inspect_llvm(sig)
        print(f.__name__, len(re.findall(r"vfn?m(add|sub)[0-9]+[sp]d", asm)),
              len(re.findall(r"(fadd|fsub|fmul|fdiv) (fast|contract|reassoc|afn)", ir)),
              len(re.findall(r"llvm[.](fma|fmuladd)", ir)))
"""


def test_the_compiled_kernels_contain_no_fused_multiply_add(tmp_path):
    """numba without fastmath emits no contraction flag, so LLVM fuses nothing, whatever
    the CPU: the kernels round every product as the Python reference does."""
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path)}  # compile afresh: inspectable
    done = subprocess.run([sys.executable, "-c", FMA_PROBE], capture_output=True, text=True,
                          cwd=ROOT, timeout=300, env=env)  # fmt: skip
    assert done.returncode == 0, done.stderr
    lines = [ln.split() for ln in done.stdout.splitlines() if re.match(r"^\w+ \d+ \d+ \d+$", ln)]
    assert {ln[0] for ln in lines} == {"solve_paper", "cost", "initial_horizon", "update"}
    assert all(ln[1:] == ["0", "0", "0"] for ln in lines), done.stdout


def _rounding_tool():
    spec = importlib.util.spec_from_file_location("rounding", ROOT / "tools" / "rounding.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_the_rounding_tool_takes_the_replicated_cells_and_counts_the_comparisons():
    """``tools/rounding.py`` (D20's measurements): the cells it perturbs are exactly the
    replicated ones, and its summary counts every comparison against 1 %."""
    tool = _rounding_tool()
    names = {f.stem for f in tool.replicated("table2")}
    assert names == {f"mpc_eso__{s}" for s in ("none", "light", "medium", "heavy")}
    assert {f.stem for f in tool.replicated("table1")} == {f.stem for f in T1.glob("mpc*.yaml")}
    rows = [
        {"cell": "MPC+ESO / none", "metric": "rmse_rad", "count": 8, "sd": 0.02,
         "worst": -0.012, "three_se": 0.03, "moves": [0.004, -0.012]},
        {"cell": "MPC+ESO / none", "metric": "mean_abs_current_a", "count": 8, "sd": 0.01,
         "worst": 0.002, "three_se": 0.015, "moves": [0.002, 0.001]},
    ]  # fmt: skip
    text = tool.markdown(rows, ["a=1", "b=2"])
    assert "| MPC+ESO / none | rmse | 8 | 2.00 % | -1.20 % | 3.00 % |" in text
    assert "Worst change 1.20 %; 3 of 4 comparisons within 1 % (2 changes: a=1, b=2)." in text


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (["table3"], "unknown table 'table3'"),
        (["--markdown-into", "no_such.md"], "--markdown-into no_such.md: no such file"),
        (["table2", "--markdown-into", "README.md"], "no region <!-- reproduce rounding table2"),
    ],
    ids=["table", "missing-file", "missing-region"],
)
def test_the_rounding_tool_refuses_bad_arguments_before_it_runs(args, needle):
    """Exit 2 with one line naming what is wrong, before any simulation (seconds, not the
    tool's quarter of an hour)."""
    done = subprocess.run([sys.executable, "tools/rounding.py", *args], capture_output=True,
                          text=True, cwd=ROOT, timeout=60)  # fmt: skip
    assert done.returncode == 2, done.stderr
    assert needle in done.stderr and "Traceback" not in done.stderr
    assert done.stdout == ""
