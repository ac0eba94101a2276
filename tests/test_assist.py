"""Assist-as-needed and the wearer (issue 13), against their equations.

References: the rules written out by hand (the share's and the effort's update), the gait
moment itself (the wearer's torque), and the run's own samples re-scored independently
(each stride's RMS error, the positive work of the device and of the wearer).
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from aafo_bench.loop.extras import AssistAdapt
from aafo_bench.loop.runner import gait_of, run
from aafo_bench.outputs.metrics import compute_metrics
from aafo_bench.scenario.disturbances import Wearer
from aafo_bench.scenario.inputs import WearerDisturbance
from aafo_bench.scenario.loader import load_scenario
from tests.conftest import SCENARIOS

AAN = SCENARIOS / "aan" / "ankle_pd_eso_slacking__aan.yaml"


def test_the_share_follows_the_rule_on_a_hand_computed_stride():
    rule = AssistAdapt(dead_band=0.02, gain=10.0, forgetting=0.9)
    assert rule.update(0.5, 0.035) == pytest.approx(0.9 * 0.5 + 10.0 * 0.015)  # 0.6
    assert rule.update(0.5, 0.01) == pytest.approx(0.45)  # inside the band: it only fades
    assert rule.update(0.95, 0.2) == 1.0  # clipped
    assert AssistAdapt(0.0, 0.0, 0.0).update(0.7, 1.0) == 0.0


def test_the_wearer_is_the_gait_moment_less_their_effort():
    sc = load_scenario(AAN)
    gait = gait_of(sc)
    cfg = WearerDisturbance(kind="wearer", mass_kg=40.0, effort=0.3, forgetting=0.8,
                            gain_per_rad=10.0)  # fmt: skip
    w = Wearer(cfg, gait)
    t = np.linspace(0.0, 3.0 * gait.period_s, 301)
    moment = np.asarray(gait.moment_per_kg(t))
    np.testing.assert_allclose(w(t), -(1 - 0.3) * 40.0 * moment, rtol=0, atol=1e-12)
    w.on_stride(0.015)  # 0.8 * 0.3 + 10 * 0.015 = 0.39 from the second stride on
    w.on_stride(0.2)  # clipped at 1 from the third
    effort = np.where(t < gait.period_s, 0.3, np.where(t < 2 * gait.period_s, 0.39, 1.0))
    np.testing.assert_allclose(w(t[:-1]), (-(1 - effort) * 40.0 * moment)[:-1], atol=1e-12)
    np.testing.assert_allclose(w.own_torque(t[:-1]), (effort * 40.0 * moment)[:-1], atol=1e-12)
    still = Wearer(cfg.model_copy(update={"adapts": False}), gait)
    still.on_stride(0.5)
    assert still.efforts == [0.3, 0.3]


@pytest.fixture(scope="module")
def aan_run():
    sc = load_scenario(AAN, ["duration_s=4.4"])  # four strides
    result = run(sc)
    return sc, result, compute_metrics(result)


def test_each_stride_updates_share_and_effort_from_its_error(aan_run):
    sc, result, m = aan_run
    s, period = result.samples, sc.gait.period_s
    stride = np.floor(s["t"] / period + 1e-9).astype(int)
    a, w, d = sc.eso.assist, sc.disturbance, m["assist"]
    share, effort = [a.share], [w.effort]
    for n in range(4):
        e = (s["ref"] - s["angle"])[stride == n]
        rms = float(np.sqrt(np.mean(e * e)))
        assert d["rmse_per_stride_rad"][n] == pytest.approx(rms, rel=1e-12)
        share.append(
            min(
                max(a.forgetting * share[-1] + a.gain_per_rad * max(rms - a.dead_band_rad, 0), 0), 1
            )
        )
        effort.append(min(max(w.forgetting * effort[-1] + w.gain_per_rad * rms, 0), 1))
    assert d["share_per_stride"] == pytest.approx(share, rel=1e-12)
    assert d["wearer_effort_per_stride"] == pytest.approx(effort, rel=1e-12)
    # the recorded share and the torque on the ankle follow the strides
    np.testing.assert_array_equal(s["assist_share"], np.asarray(share)[stride])
    moment = np.asarray(gait_of(sc).moment_per_kg(s["t"]))
    want = -(1 - np.asarray(effort)[stride]) * w.mass_kg * moment
    np.testing.assert_allclose(s["tau_dist"][1:], want[1:], atol=1e-9)  # held at 1 kHz


def test_the_work_share_and_the_band_fraction_rescored_from_the_samples(aan_run):
    sc, result, m = aan_run
    s = result.samples
    window = s["t"] >= sc.metrics.settle_s - 1e-12
    omega = np.gradient(s["angle"], s["t"])
    dt = s["t"][1] - s["t"][0]
    device = np.sum(np.maximum(s["tau_a"] * omega, 0)[window]) * dt  # the ankle's actuator
    wearer = np.sum(np.maximum(s["wearer_nm"] * omega, 0)[window]) * dt
    assert m["device_work_share"] == pytest.approx(device / (device + wearer), rel=1e-9)
    err = (s["ref"] - s["angle"])[window]
    assert m["error_over_band_fraction"] == pytest.approx(np.mean(np.abs(err) > 0.02))
    np.testing.assert_array_equal(s["device_torque_nm"], s["tau_a"])


def test_assist_without_the_observer_exits_2(tmp_path):
    res = subprocess.run(
        [sys.executable, "-m", "aafo_bench", "run", str(AAN), "--set", "eso.enabled=false",
         "--out", str(tmp_path / "o")],
        cwd=tmp_path, capture_output=True, text=True, timeout=300,
    )  # fmt: skip
    assert res.returncode == 2 and "eso.assist" in res.stderr and "Traceback" not in res.stderr
    assert not (tmp_path / "o").exists()


def test_reproduce_aan_through_the_cli(tmp_path: Path):
    res = subprocess.run(
        [sys.executable, "-m", "aafo_bench", "reproduce", "aan", "--set", "duration_s=6.6",
         "--json", str(tmp_path / "a.json"), "--figure", str(tmp_path / "a.png"), "--jobs", "2"],
        cwd=tmp_path, capture_output=True, text=True, timeout=900,
    )  # fmt: skip
    assert res.returncode == 0, res.stderr
    tables = json.loads((tmp_path / "a.json").read_text())
    names = {p.stem.rsplit("__", 1)[0] for p in (SCENARIOS / "aan").glob("*__full.yaml")}
    assert {r["pair"] for r in tables["pairs"]} == names
    for r in tables["pairs"]:
        assert r["work_ratio"] == pytest.approx(
            r["device_work_share_aan"] / r["device_work_share_full"]
        )
    assert (tmp_path / "a.png").read_bytes()[:4] == b"\x89PNG"


def test_the_share_per_stride_is_in_the_recording(tmp_path: Path):
    from tests.test_recording import read_series

    res = subprocess.run(
        [sys.executable, "-m", "aafo_bench", "run", str(AAN), "--set", "duration_s=3.3",
         "--out", str(tmp_path / "o")],
        cwd=tmp_path, capture_output=True, text=True, timeout=300,
    )  # fmt: skip
    assert res.returncode == 0, res.stderr
    folder = tmp_path / "o" / "aan_ankle_pd_eso_slacking_aan"
    series, _ = read_series(folder / "recording.rrd")
    m = json.loads((folder / "metrics.json").read_text())
    t, share = series["/assist/share"]
    stride = np.floor(t / 1.1 + 1e-9).astype(int)
    np.testing.assert_array_equal(share, np.asarray(m["assist"]["share_per_stride"])[stride])
    assert "/torque/wearer" in series and "/torque/device" in series
