"""Controllers outside the process (``controller: {kind: external}``): real bench and client
processes over real sockets, held to the in-process PD, an independent path to the same
numbers. Lock-step runs must be bit-identical to it; the reference clients (Python with the
standard library only, and portable C) and the handshake, preview and diagnostics are
checked here; the faults are in ``test_external_faults.py``.

Every process is started in its own session and killed at the end of its test; every wait
has a timeout, so a hang fails a test instead of blocking the suite. No test asserts a time.
"""

from __future__ import annotations

import functools
import json
import os
import random
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np
import pytest

from aafo_bench.loop.runner import gait_of, run
from aafo_bench.loop.stack import nominal_plant, reference_on
from aafo_bench.scenario.loader import load_scenario, with_duration
from aafo_bench.scenario.reference import make_reference
from tests.conftest import ROOT, SCENARIOS

EXAMPLES = ROOT / "examples" / "external"
PD_YAML = EXAMPLES / "pd_external.yaml"
PD_CLIENT = EXAMPLES / "pd_client.py"
PD_C = EXAMPLES / "pd_client.c"
FAKE = Path(__file__).with_name("test_external_fake_client.py")
IN_PROCESS = SCENARIOS / "table1" / "pd_eso__gait.yaml"
COMMON = ("t", "ref", "angle", "velocity", "u", "u_d", "tau_a", "tau_dist")
TIMEOUT_S = 180  # for any one process: a hang fails the test


def free_port() -> int:
    """A free port below the ephemeral range, where a client that retries connecting
    before the bench listens cannot end up connected to itself."""
    rng = random.Random()
    for _ in range(1000):
        port = rng.randrange(20000, 32000)
        with socket.socket() as s:
            try:
                s.bind(("127.0.0.1", port))
            except OSError:
                continue
            return port
    raise RuntimeError("no free port in 20000-32000")


@pytest.fixture
def tcp() -> str:
    return f"tcp://127.0.0.1:{free_port()}"


@pytest.fixture
def sockdir():
    """A short folder for Unix sockets (their paths hold at most 107 bytes)."""
    folder = Path(tempfile.mkdtemp(prefix="aafo", dir="/tmp"))
    yield folder
    shutil.rmtree(folder, ignore_errors=True)


@pytest.fixture
def procs():
    """``start(*cmd)``: a process in its own session, killed (group and all) at teardown."""
    started: list[subprocess.Popen] = []

    def start(*cmd, cwd=None) -> subprocess.Popen:
        p = subprocess.Popen(
            [str(c) for c in cmd], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
            cwd=cwd, start_new_session=True,
        )  # fmt: skip
        started.append(p)
        return p

    yield start
    for p in started:
        if p.poll() is None:
            os.killpg(p.pid, signal.SIGKILL)
        p.communicate(timeout=30)


def bench(start, out: Path, *args, scenario: Path = PD_YAML) -> subprocess.Popen:
    """``aafo-bench run`` of ``scenario`` as a separate process."""
    cmd = [sys.executable, "-m", "aafo_bench", "run", scenario, "--out", out, "--no-record"]
    return start(*cmd, *args, cwd=out.parent)


def finish(p: subprocess.Popen) -> tuple[int, str, str]:
    out, err = p.communicate(timeout=TIMEOUT_S)
    return p.returncode, out, err


def client(start, address: str, *args) -> subprocess.Popen:
    return start(sys.executable, FAKE, "--address", address, *args)


@functools.cache
def in_process(duration: float | None = None):
    """The shipped PD+ESO run in this process: the numbers the external runs must give."""
    sc = load_scenario(IN_PROCESS)
    return run(sc if duration is None else with_duration(sc, duration))


def load_run(folder: Path) -> tuple[dict, dict]:
    m = json.loads((folder / "metrics.json").read_text())
    with np.load(folder / "samples.npz") as npz:
        return m, {k: npz[k] for k in npz.files}


def assert_bit_identical(samples: dict, ref_samples: dict, n: int | None = None) -> None:
    """The signals both runs have, equal to the last bit (over the first ``n`` samples)."""
    shared = [k for k in ref_samples if k in samples]
    assert set(COMMON) <= set(shared)
    for key in shared:
        a, b = samples[key], ref_samples[key][: n if n is not None else None]
        assert a.shape == b.shape and a.tobytes() == b.tobytes(), key


@pytest.mark.parametrize("wait", [[], ["--poll"]], ids=["sleeping", "polling"])
def test_the_paper_pd_over_tcp_is_bit_identical_to_the_in_process_pd(tmp_path, procs, tcp, wait):
    """pd_external.yaml against Table 1's PD+ESO cell: the bench first, then the client
    (which sleeps in recv, or polls its socket)."""
    b = bench(procs, tmp_path / "out", "--set", f"controller.address={tcp}")
    c = procs(sys.executable, PD_CLIENT, "--address", tcp, *wait)
    rc, _, err = finish(b)
    assert rc == 0, err
    crc, _, cerr = finish(c)
    assert crc == 0 and "session 1 ended after 4401 observations" in cerr, cerr
    m, samples = load_run(tmp_path / "out" / "pd_external_gait")
    ref = in_process()
    assert m["status"] == "ok" and m["controller"] == "EXTERNAL+ESO"
    assert m["rmse_rad"] == pytest.approx(json.loads(json.dumps(_rmse(ref))), abs=1e-9)
    assert_bit_identical(samples, ref.samples)
    # the client's diagnostic, recorded like a plug-in's: th_d - th at each tick (1 kHz)
    np.testing.assert_array_equal(samples["external_error_rad"], samples["ref"] - samples["angle"])
    e = m["external"]
    assert e["ticks"] == 4401 and e["deadline_misses"] == 0 and e["refused_clients"] == 0
    assert e["late_replies_discarded"] == 0 and e["round_trip_us_max"] > 0
    assert e["jitter_us_std"] is None  # lock-step: no pacing, no jitter
    assert m["timing_us"]["external"]["calls"] == 4401


def _rmse(result) -> float:
    from aafo_bench.outputs.metrics import compute_metrics

    return compute_metrics(result)["rmse_rad"]


def test_the_client_may_start_first_and_serve_several_runs(tmp_path, procs, sockdir):
    """The Python client over a Unix socket, started before the bench, serving two runs."""
    address = f"unix://{sockdir / 'bench.sock'}"
    c = procs(sys.executable, PD_CLIENT, "--address", address, "--sessions", "2")
    for i in range(2):
        out = tmp_path / f"out{i}"
        b = bench(procs, out, "--set", f"controller.address={address}", "--duration", "0.4")
        rc, _, err = finish(b)
        assert rc == 0, err
        assert not (sockdir / "bench.sock").exists()  # removed at the end of the run
        _, samples = load_run(out / "pd_external_gait")
        assert_bit_identical(samples, in_process(0.4).samples)
    crc, _, cerr = finish(c)
    assert crc == 0 and cerr.count("ended after 401 observations") == 2, cerr


@pytest.fixture(scope="module")
def c_client(tmp_path_factory) -> Path:
    cc = shutil.which("cc")
    if cc is None:
        pytest.skip("no C compiler (cc) here")
    exe = tmp_path_factory.mktemp("c") / "pd_client"
    flags = ["-std=c99", "-O2", "-Wall", "-Wextra", "-pedantic", "-Werror", "-ffp-contract=off"]
    res = subprocess.run(
        [cc, *flags, "-o", str(exe), str(PD_C)], capture_output=True, text=True, timeout=120
    )
    assert res.returncode == 0, res.stderr
    return exe


@pytest.mark.parametrize("kind", ["tcp", "unix"])
def test_the_c_client_is_bit_identical_to_the_in_process_pd(
    tmp_path, procs, c_client, sockdir, kind
):
    address = f"tcp://127.0.0.1:{free_port()}" if kind == "tcp" else f"unix://{sockdir}/c.sock"
    c = procs(c_client, "--address", address)
    b = bench(procs, tmp_path / "out", "--set", f"controller.address={address}", "--duration", "1")
    rc, _, err = finish(b)
    assert rc == 0, err
    assert finish(c)[0] == 0
    m, samples = load_run(tmp_path / "out" / "pd_external_gait")
    assert m["external"]["ticks"] == 1001
    assert_bit_identical(samples, in_process(1.0).samples)
    np.testing.assert_array_equal(samples["external_error_rad"], samples["ref"] - samples["angle"])
    assert not (sockdir / "c.sock").exists()


def test_the_handshake_carries_the_version_rates_plant_and_preview(tmp_path, procs, tcp):
    """What a client is told, field by field, against the scenario's nominal plant; and the
    preview it is sent at each tick against the reference itself."""
    offsets = [0.0, 0.013, 0.05]
    hello = tmp_path / "hello.json"
    c = client(procs, tcp, "--echo-preview", "--dump-hello", hello)
    b = bench(
        procs, tmp_path / "out", "--duration", "0.3", "--set", f"controller.address={tcp}",
        "--set", f"controller.preview_s={offsets}", "--set", "controller.rate_hz=500",
    )  # fmt: skip
    rc, _, err = finish(b)
    assert rc == 0, err
    assert finish(c)[0] == 0
    h = json.loads(hello.read_text())
    sc = load_scenario(PD_YAML)
    plant = nominal_plant(sc)
    fb = plant.four_bar
    assert (h["magic"], h["version"], h["flags"], h["n_preview"]) == (0x4F464141, 1, 0, 3)
    assert h["length"] == 160 + 8 * 3
    _, samples = load_run(tmp_path / "out" / "pd_external_gait")
    th0 = float(samples["ref"][0])  # what reset is given: the reference at t = 0
    ref = make_reference(sc.reference, gait_of(sc))
    om0 = float(ref.velocity(np.zeros(1))[0])
    want = [
        500.0, 1 / 500.0, 5.0, plant.inertia_kg_m2, plant.damping_nms_per_rad,
        plant.stiffness_nm_per_rad, fb.crank_m, fb.coupler_m, fb.rocker_m, *fb.crank_pivot_m,
        fb.rocker_angle0_rad, float(fb.branch), *fb.working_range_rad, th0, om0, *offsets,
    ]  # fmt: skip
    assert h["doubles"] == want  # exactly: doubles travel as doubles
    # the preview, as the loop computes it for an in-process controller, to the last bit
    ticks = np.arange(round(0.3 * 500) + 1) * (20 * 1e-4)
    _, _, preview = reference_on(ref, ticks, np.asarray(offsets))
    for i in range(len(offsets)):
        np.testing.assert_array_equal(samples[f"external_p{i}"][::2], preview[:, i])


def test_realtime_late_replies_are_held_counted_and_discarded(tmp_path, procs, tcp):
    """A client that sleeps two periods before every 10th reply, paced to the wall clock."""
    c = client(procs, tcp, "--slow-every", "10", "--slow-s", "0.02")
    b = bench(
        procs, tmp_path / "out", "--realtime", "--duration", "0.6",
        "--set", f"controller.address={tcp}", "--set", "controller.rate_hz=100",
        "--set", "metrics.sample_hz=100",
    )  # fmt: skip
    rc, _, err = finish(b)
    assert rc == 0, err
    assert finish(c)[0] == 0
    m, s = load_run(tmp_path / "out" / "pd_external_gait")
    e = m["external"]
    assert e["ticks"] == 61
    assert e["deadline_misses"] >= 6  # ticks 9, 19, ..., 59 at least (slower machines: more)
    assert 1 <= e["late_replies_discarded"] <= e["deadline_misses"]
    assert e["jitter_us_std"] is not None and e["round_trip_us_max"] is not None
    missed = s["external_deadline_missed"].astype(bool)
    assert int(missed.sum()) == e["deadline_misses"]
    # a missed tick holds the previous command; a tick on time is the PD of that tick
    held = np.flatnonzero(missed)
    before = np.where(held > 0, s["u"][held - 1], 0.0)  # before the first reply: 0
    np.testing.assert_array_equal(s["u"][held], before)
    ok = ~missed
    pd = 200.0 * (s["ref"] - s["angle"]) + 4.0 * (_ref_velocity(61, 100) - s["velocity"])
    np.testing.assert_array_equal(s["u"][ok], pd[ok])


def _ref_velocity(ticks: int, every: int) -> np.ndarray:
    """The reference velocity at the controller's ticks, as the loop computes it."""
    sc = load_scenario(PD_YAML)
    ref = make_reference(sc.reference, gait_of(sc))
    times = np.arange(ticks) * (every * sc.plant.timestep_s)
    return np.asarray(reference_on(ref, times, np.zeros(0))[1])


def test_check_bounds_an_external_run_after_its_probe_session(tmp_path, procs, tcp):
    """``check`` probes the scenario (a one-tick session) before the run: two sessions."""
    c = procs(sys.executable, PD_CLIENT, "--address", tcp, "--sessions", "2")
    cmd = [
        sys.executable, "-m", "aafo_bench", "check", PD_YAML, "--duration", "0.5", "--no-record",
        "--set", f"controller.address={tcp}", "--out", tmp_path / "out",
        "--set", "expect={rmse_rad: {max: 0.012}, external.deadline_misses: {max: 0}}",
    ]  # fmt: skip
    rc, out, err = finish(procs(*cmd, cwd=tmp_path))
    assert rc == 0, err
    assert "external.deadline_misses" in out and "2 bounds, 0 failed" in out
    crc, _, cerr = finish(c)
    assert crc == 0 and "ended after 1 observations" in cerr and "ended after 501" in cerr


def test_on_the_stand_the_observer_and_the_dnsea_command_stay_in_the_bench(tmp_path, procs, tcp):
    """Table 2's PD+ESO (light springs), the PD external and fed the observer's velocity:
    every signal of the stand (motor, springs, DN-SEA) bit-identical to the in-process PD."""
    shipped = SCENARIOS / "table2" / "pd_eso__light.yaml"
    c = procs(sys.executable, PD_CLIENT, "--address", tcp, "--velocity", "estimate")
    external = f"controller={{kind: external, rate_hz: 1000, address: '{tcp}'}}"
    b = bench(procs, tmp_path / "out", "--duration", "1", "--set", external, scenario=shipped)
    rc, _, err = finish(b)
    assert rc == 0, err
    assert finish(c)[0] == 0
    m, samples = load_run(tmp_path / "out" / load_scenario(shipped).name)
    assert m["controller"] == "EXTERNAL+ESO" and m["external"]["ticks"] == 1001
    ref = run(with_duration(load_scenario(shipped), 1.0))
    stand = {"motor_command_rad", "motor_angle_rad", "motor_current_a", "spring_light_nm"}
    assert stand <= set(samples) & set(ref.samples)
    assert_bit_identical(samples, ref.samples)
