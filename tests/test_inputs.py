"""Scenario inputs from files (``kind: file``) and the step-response metrics, against
independent references: analytic signals and the analytic second-order step response."""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from aafo_bench.loop.runner import run
from aafo_bench.outputs.metrics import compute_metrics, step_response
from aafo_bench.params import NOMINAL_ANKLE
from aafo_bench.scenario.loader import load_scenario
from aafo_bench.scenario.series_file import Interpolant, read_series


def write_csv(path: Path, t, v, header: str = "t_s,value") -> Path:
    path.write_text(
        header + "\n" + "".join(f"{float(a)!r},{float(b)!r}\n" for a, b in zip(t, v, strict=True))
    )
    return path


def cli(*args, cwd: Path) -> subprocess.CompletedProcess:
    cmd = [sys.executable, "-m", "aafo_bench", *map(str, args)]
    return subprocess.run(cmd, capture_output=True, text=True, cwd=cwd, timeout=120)


def test_linear_interpolation_and_its_slope(tmp_path):
    f = read_series(write_csv(tmp_path / "r.csv", [0.0, 1.0, 3.0], [0.0, 2.0, 1.0]))
    ip = Interpolant(f, "linear")
    np.testing.assert_allclose(ip([0.5, 2.0, -1.0, 9.0]), [1.0, 1.5, 0.0, 1.0])  # held outside
    np.testing.assert_allclose(ip.derivative([0.5, 2.0, -1.0, 9.0]), [2.0, -0.5, 0.0, 0.0])


def test_the_cubic_spline_recovers_a_smooth_signal_and_its_derivative(tmp_path):
    t = np.linspace(0.0, 2.0, 401)
    f = read_series(write_csv(tmp_path / "s.csv", t, 0.2 * np.sin(2 * np.pi * t)))
    ip = Interpolant(f, "cubic")
    tt = np.linspace(0.05, 1.95, 777)
    np.testing.assert_allclose(ip(tt), 0.2 * np.sin(2 * np.pi * tt), atol=1e-8)
    np.testing.assert_allclose(ip.derivative(tt), 0.4 * np.pi * np.cos(2 * np.pi * tt), atol=2e-5)


BAD = [
    ("", "empty"),
    ("time,value\n0,0\n1,1\n", "header must be 't_s,<value column>'"),
    ("t_s,a,b\n0,0,0\n1,1,1\n", "header must be"),
    ("t_s,v\n0,0\n", "1 data row(s)"),
    ("t_s,v\n0,0\n1,x\n", "row 3, column v: not a finite number ('x')"),
    ("t_s,v\n0,0\n1,nan\n", "row 3, column v: not a finite number"),
    ("t_s,v\n0,0\n0,1\n", "row 3: t_s = 0 does not increase"),
    ("t_s,v\n0,0\n1\n", "row 3: expected 2 values, got 1"),
]


@pytest.mark.parametrize(("text", "needle"), BAD)
def test_a_bad_series_file_is_one_input_error_naming_file_and_row(tmp_path, text, needle):
    (tmp_path / "r.csv").write_text(text)
    sc = tmp_path / "s.yaml"
    sc.write_text(
        "name: f\nduration_s: 1\ncontroller: {kind: pd}\nreference: {kind: file, path: r.csv}\n"
    )
    res = cli("run", sc, "--out", tmp_path / "o", cwd=tmp_path)
    assert res.returncode == 2, res.stderr
    assert f"{sc}: reference.path: {tmp_path / 'r.csv'}" in res.stderr and needle in res.stderr
    assert "Traceback" not in res.stderr and not (tmp_path / "o").exists()


def test_a_series_that_does_not_cover_the_run_is_refused(tmp_path):
    write_csv(tmp_path / "d.csv", [0.0, 0.5], [0.0, 1.0])
    sc = tmp_path / "s.yaml"
    sc.write_text(
        "name: f\nduration_s: 1\ncontroller: {kind: pd}\ndisturbance: {kind: file, path: d.csv}\n"
    )
    res = cli("run", sc, "--out", tmp_path / "o", cwd=tmp_path)
    assert res.returncode == 2 and "covers t = 0..0.5 s; the run needs 0..1 s" in res.stderr


def test_a_file_disturbance_is_what_the_file_says_at_every_hold_tick(tmp_path):
    """An impulse, read back from the run's true-disturbance signal at 1 kHz."""
    t = [0.0, 0.1, 0.101, 0.102, 0.3]
    tau = [0.0, 0.0, 25.0, 0.0, 0.0]
    write_csv(tmp_path / "kick.csv", t, tau, "t_s,torque_nm")
    sc_path = tmp_path / "s.yaml"
    sc_path.write_text(
        "name: kick\nduration_s: 0.3\ncontroller: {kind: pd}\n"
        "disturbance: {kind: file, path: kick.csv}\n"
    )
    sc = load_scenario(sc_path)
    res = run(sc)
    ts = res.samples["t"]
    np.testing.assert_allclose(res.samples["tau_dist"], np.interp(ts, t, tau), atol=1e-12)
    assert res.samples["angle"][-1] != 0.0  # and it kicked the foot


def test_a_file_reference_tracks_like_the_same_trajectory_given_analytically(tmp_path):
    """The gait, sampled at 2 ms into a file, against the gait itself: same tracking."""
    gait = load_scenario(
        Path(__file__).parents[1] / "scenarios/table1/pd_eso__gait.yaml",
        ["duration_s=2.2", "eso.rate_hz=200", "eso.alphas=[1,1,1]"],
    )
    from aafo_bench.loop.runner import gait_of

    g = gait_of(gait)
    t = np.arange(0.0, 2.2 + 1e-9, 0.002)
    write_csv(tmp_path / "gait.csv", t, g.angle(t), "t_s,angle_rad")
    data = gait.model_dump()
    data["reference"] = {"kind": "file", "path": str(tmp_path / "gait.csv")}
    from_file = type(gait).model_validate(data)
    a, b = compute_metrics(run(gait)), compute_metrics(run(from_file))
    assert b["rmse_rad"] == pytest.approx(a["rmse_rad"], rel=0.02)


def _second_order(zeta: float, wn: float, t: np.ndarray) -> np.ndarray:
    wd = wn * math.sqrt(1 - zeta * zeta)
    return 1 - np.exp(-zeta * wn * t) * (
        np.cos(wd * t) + zeta / math.sqrt(1 - zeta**2) * np.sin(wd * t)
    )


@pytest.mark.parametrize("zeta", [0.3, 0.6, 0.9])
def test_step_metrics_against_the_analytic_second_order_response(zeta):
    wn = 40.0
    t = np.arange(0.0, 1.0, 1e-5)
    t_step = 0.1
    y = np.where(t >= t_step, 0.1 * _second_order(zeta, wn, np.maximum(t - t_step, 0.0)), 0.0)
    got = step_response(t, y, t_step, 0.1)
    want_overshoot = 0.1 * math.exp(-math.pi * zeta / math.sqrt(1 - zeta * zeta))
    assert got["overshoot_rad"] == pytest.approx(want_overshoot, rel=1e-3)
    # rise and settling times from the analytic response on a far finer grid
    fine = np.linspace(0.0, 0.9, 2_000_001)
    s = _second_order(zeta, wn, fine)
    rise = fine[np.argmax(s >= 0.9)] - fine[np.argmax(s >= 0.1)]
    assert got["rise_time_s"] == pytest.approx(rise, abs=2e-5)
    final = _second_order(zeta, wn, np.array([0.9]))[0]
    outside = np.flatnonzero(np.abs(s - final) > 0.02)
    assert got["settling_time_s"] == pytest.approx(fine[outside[-1] + 1], abs=2e-5)


def test_step_metrics_of_a_pd_run_match_the_closed_loop_it_makes(tmp_path):
    """PD at 1 kHz on eq. 1: J th'' + (B + Kd) th' + (K + Kp) th = Kp r, nearly continuous."""
    sc = tmp_path / "s.yaml"
    sc.write_text(
        "name: st\nduration_s: 0.4\ncontroller: {kind: pd}\nplant: {timestep_s: 0.00002}\n"
        "reference: {kind: step, amplitude_rad: 0.1, time_s: 0.02}\n"
        "metrics: {sample_hz: 50000}\n"
    )
    res = cli("run", sc, "--out", tmp_path / "o", "--no-record", cwd=tmp_path)
    assert res.returncode == 0, res.stderr
    m = json.loads((tmp_path / "o" / "st" / "metrics.json").read_text())
    j, b, k = NOMINAL_ANKLE.inertia, NOMINAL_ANKLE.damping, NOMINAL_ANKLE.stiffness
    kp, kd = 200.0, 4.0
    wn = math.sqrt((k + kp) / j)
    zeta = (b + kd) / (2 * math.sqrt((k + kp) * j))
    gain = kp / (k + kp)
    fine = np.linspace(0.0, 0.38, 400_001)
    s = gain * _second_order(zeta, wn, fine)
    rise = fine[np.argmax(s >= 0.9 * gain)] - fine[np.argmax(s >= 0.1 * gain)]
    assert m["rise_time_s"] == pytest.approx(rise, rel=0.03)
    # the derivative kick of the sampled PD on a step adds to the overshoot: a loose bound
    want = gain * math.exp(-math.pi * zeta / math.sqrt(1 - zeta * zeta)) * 0.1
    assert m["overshoot_rad"] == pytest.approx(want, abs=2e-4)


def test_a_run_that_never_settles_has_a_null_settling_time_and_check_fails_it(tmp_path):
    sc = tmp_path / "s.yaml"
    sc.write_text(
        "name: slow\nduration_s: 0.03\ncontroller: {kind: pd}\n"
        "reference: {kind: step, amplitude_rad: 0.1, time_s: 0.02}\n"
        "expect: {settling_time_s: {max: 0.1}}\n"
    )
    res = cli("check", sc, "--out", tmp_path / "o", "--no-record", cwd=tmp_path)
    assert res.returncode == 1, res.stderr
    m = json.loads((tmp_path / "o" / "slow" / "metrics.json").read_text())
    assert m["settling_time_s"] is None
    assert "FAIL" in res.stdout


def test_dotted_keys_are_the_inverse_of_overrides():
    """Every leaf of a scenario under the dotted key ``--set`` takes: setting each one on an
    empty mapping rebuilds the scenario (compare, report and the sweep report read keys so)."""
    import json

    from aafo_bench.scenario.loader import apply_overrides, dotted, load_scenario
    from aafo_bench.scenario.models import validate
    from tests.conftest import SCENARIOS

    data = load_scenario(SCENARIOS / "table2" / "mpc_eso__heavy.yaml").model_dump(mode="json")
    flat = dotted(data)
    assert flat["plant.motor.current_limit_a"] == data["plant"]["motor"]["current_limit_a"]
    assert all("." in k or not isinstance(data[k], dict) for k in flat)
    rebuilt = apply_overrides({}, [f"{k}={json.dumps(v)}" for k, v in flat.items()])
    # (YAML 1.1 reads 1e-07 as text; the model reads the text as the number)
    assert validate(rebuilt).model_dump(mode="json") == data
    assert dotted(3.0, "a.") == {"a": 3.0}
