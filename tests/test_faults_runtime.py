"""Fault injection while commands run: signals to the process group and to the main
process, a file-size limit as the full disk, concurrent commands into one --out, and kills
at random moments. Each leaves either the previous complete run folder or the new one,
never a mixture, and no process behind."""

from __future__ import annotations

import json
import os
import resource
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from tests.conftest import SCENARIOS

PD = SCENARIOS / "table1" / "pd_eso__gait.yaml"
HANG_S = 20.0  # a command that has not ended by then hangs (the measured time is printed)


def start(*args, cwd: Path, **kw) -> subprocess.Popen:
    cmd = [sys.executable, "-m", "aafo_bench", *map(str, args)]
    return subprocess.Popen(cmd, cwd=cwd, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, start_new_session=True, **kw)  # fmt: skip


def run_cli(*args, cwd: Path, **kw) -> subprocess.CompletedProcess:
    cmd = [sys.executable, "-m", "aafo_bench", *map(str, args)]
    return subprocess.run(cmd, cwd=cwd, capture_output=True, text=True, timeout=300, **kw)


def group_left(pgid: int) -> list[str]:
    """The processes of a group still alive (the group leader's children included)."""
    out = subprocess.run(["pgrep", "-g", str(pgid)], capture_output=True, text=True)
    return out.stdout.split()


def wait_for_runs(out: Path, n: int, p: subprocess.Popen) -> None:
    """Wait until ``n`` run folders exist (so the command is mid-way) or it ended."""
    t0 = time.monotonic()
    while time.monotonic() - t0 < HANG_S and p.poll() is None:
        if sum(1 for d in out.glob("t1_*") if d.is_dir()) >= n:
            return
        time.sleep(0.05)


def snapshot(folder: Path) -> dict[str, bytes]:
    return {f.name: f.read_bytes() for f in sorted(folder.iterdir())}


def assert_complete(folder: Path) -> None:
    """A run folder is one run: its metrics are the metrics of its samples."""
    names = {f.name for f in folder.iterdir()}
    assert {"metrics.json", "scenario.json", "samples.npz"} <= names, (folder, names)
    m = json.loads((folder / "metrics.json").read_text())
    with np.load(folder / "samples.npz") as s:
        w = s["t"] >= m["rmse_window_s"][0] - 1e-12
        err = s["ref"][w] - s["angle"][w]
        own = m["rmse_rad"]
        if "replicates" in m:  # the metrics are means: the samples are replicate 0's
            own = m["replicates"]["spread"]["rmse_rad"]["values"][0]
        assert float(np.sqrt(np.mean(err * err))) == own
    sc = json.loads((folder / "scenario.json").read_text())
    assert sc["name"] == m["scenario"] == folder.name


@pytest.mark.parametrize(
    ("sig", "target", "code"),
    [(signal.SIGINT, "group", 130), (signal.SIGTERM, "main", 143), (signal.SIGTERM, "group", 143)],
)
def test_a_signal_ends_the_whole_command_promptly_and_leaves_no_process(tmp_path, sig, target,
                                                                        code):  # fmt: skip
    out = tmp_path / "out"
    p = start("run", SCENARIOS / "table1", "--out", out, "--jobs", "2", cwd=tmp_path)
    wait_for_runs(out, 2, p)
    assert p.poll() is None, p.communicate()
    pgid = os.getpgid(p.pid)
    t0 = time.monotonic()
    os.killpg(pgid, sig) if target == "group" else os.kill(p.pid, sig)
    _, err = p.communicate(timeout=HANG_S)
    took = time.monotonic() - t0
    print(f"{signal.Signals(sig).name} to the {target}: ended in {took:.2f} s")
    assert p.returncode == code, err
    assert "Traceback" not in err
    time.sleep(0.5)
    assert group_left(pgid) == []
    for d in out.glob("t1_*"):  # every folder under its final name is complete
        assert_complete(d)
    # and the command took its staging folders with it (workers' and recordings')
    assert not [x.name for x in out.iterdir() if ".tmp" in x.name]


def test_kill_9_of_the_main_process_leaves_no_orphan(tmp_path):
    out = tmp_path / "out"
    p = start("run", SCENARIOS / "table1", "--out", out, "--jobs", "2", cwd=tmp_path)
    wait_for_runs(out, 1, p)
    pgid = os.getpgid(p.pid)
    p.kill()
    p.communicate(timeout=HANG_S)
    t0 = time.monotonic()
    while group_left(pgid) and time.monotonic() - t0 < HANG_S:
        time.sleep(0.1)
    print(f"children gone {time.monotonic() - t0:.2f} s after kill -9")
    assert group_left(pgid) == []
    # the next command into the same folder cleans what the killed one left aside
    res = run_cli("run", PD, "--out", out, "--duration", "0.2", "--no-record", cwd=tmp_path)
    assert res.returncode == 0, res.stderr
    assert not [x for x in out.iterdir() if ".tmp" in x.name]


def _limited(limit: int):
    def pre() -> None:
        resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))

    return pre


@pytest.mark.parametrize(("limit", "what"), [(100_000, "samples"), (400_000, "recording")])
def test_a_full_disk_fails_the_run_and_keeps_the_previous_folder(tmp_path, limit, what):
    out = tmp_path / "out"
    first = run_cli("run", PD, "--out", out, "--duration", "2.2", cwd=tmp_path)
    assert first.returncode == 0, first.stderr
    before = snapshot(out / "t1_pd_eso_gait")
    edit = ("--set", "controller.kp_nm_per_rad=150")
    res = run_cli("run", PD, "--out", out, "--duration", "2.2", *edit, cwd=tmp_path,
                  preexec_fn=_limited(limit))  # fmt: skip
    assert res.returncode == 1, res.stderr
    assert "cannot write" in res.stderr and "Traceback" not in res.stderr
    assert ("recording.rrd" in res.stderr) == (what == "recording")
    assert snapshot(out / "t1_pd_eso_gait") == before  # the previous complete run
    assert not [x for x in out.iterdir() if ".tmp" in x.name]  # no temporary left


# The writer process writes a recording into a pipe that nobody reads (a disk that stops
# taking data), then the pipe's reader goes away (the disk fails). With rerun's file sink,
# whatever was queued behind the blocked write (the recording's flush) was never answered:
# the command hung (under load, about 1 run in 25). The pipe makes that moment certain.
STALLING_DISK = r"""
import fcntl, json, os, sys, termios, time
from pathlib import Path

import numpy as np

from aafo_bench.outputs.recording import temporary_path
from aafo_bench.outputs.writer import Recorder
from aafo_bench.results import RunResult
from aafo_bench.scenario.loader import load_scenario

n = 60_000  # noise, so that the recording is some 1 MB however it is compressed
rng = np.random.default_rng(0)
samples = {"t": np.arange(n) / 1e3, "ref": rng.standard_normal(n), "angle": rng.standard_normal(n)}
result = RunResult(load_scenario(Path(sys.argv[1])), samples, {}, 0.0)
recorder = Recorder()
stalled, fine = Path("stalled", "recording.rrd"), Path("fine", "recording.rrd")
stalled.parent.mkdir()
fine.parent.mkdir()  # the bench writes recordings into run folders it made
tmp = temporary_path(stalled, recorder._proc.pid)
os.mkfifo(tmp)
reader = os.open(tmp, os.O_RDONLY | os.O_NONBLOCK)  # a reader that reads nothing
capacity = fcntl.fcntl(reader, fcntl.F_GETPIPE_SZ)
recorder.submit(stalled, result, {}, "name: x\n")
held, since = -1, time.monotonic()
while True:  # until the pipe is full, or has taken nothing more for a while
    now = int.from_bytes(fcntl.ioctl(reader, termios.FIONREAD, bytes(4)), sys.byteorder)
    if now != held:
        held, since = now, time.monotonic()
    if now >= capacity or (now > 0 and time.monotonic() - since > 1.0):
        break
    time.sleep(0.01)
time.sleep(0.5)  # whatever follows the blocked write is queued by now
os.close(reader)  # the disk fails: the blocked write gets EPIPE
first = recorder.completed(wait=True)
recorder.submit(fine, result, {}, "name: x\n")  # and the writer still writes the next one
second = recorder.completed(wait=True)
recorder.close()
print(json.dumps({"held": held, "first": first, "second": second,
                  "left": sorted(p.name for p in stalled.parent.iterdir())}))
"""


def test_a_disk_that_stalls_then_fails_under_a_recording_fails_it_and_does_not_hang(tmp_path):
    p = subprocess.Popen([sys.executable, "-c", STALLING_DISK, str(PD)], cwd=tmp_path,
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                         start_new_session=True)  # fmt: skip
    try:
        out, err = p.communicate(timeout=3 * HANG_S)
    except subprocess.TimeoutExpired:
        os.killpg(p.pid, signal.SIGKILL)
        out, err = p.communicate()
        pytest.fail(f"the recording's writer hung after the disk failed\n{err}")
    assert p.returncode == 0, err
    got = json.loads(out)
    assert got["held"] > 0  # the writer was writing into the pipe when it failed
    assert got["first"] == [[str(Path("stalled", "recording.rrd")), False, "Broken pipe"]]
    assert got["left"] == []  # neither the recording nor its temporary file
    assert got["second"] == [[str(Path("fine", "recording.rrd")), True, ""]]
    assert (tmp_path / "fine" / "recording.rrd").stat().st_size > 500_000


def test_a_second_command_into_the_same_out_is_refused_and_writes_nothing(tmp_path):
    out = tmp_path / "out"
    p = start("run", SCENARIOS / "table1", "--out", out, "--jobs", "1", cwd=tmp_path)
    wait_for_runs(out, 1, p)
    res = run_cli("run", PD, "--out", out, "--set", "name=intruder", cwd=tmp_path)
    p.send_signal(signal.SIGINT)
    p.communicate(timeout=HANG_S)
    assert res.returncode == 2
    assert f"--out {out}: another aafo-bench command is writing there (pid {p.pid}" in res.stderr
    assert not (out / "intruder").exists()


def test_a_rerun_leaves_no_stale_file(tmp_path):
    out = tmp_path / "out"
    assert run_cli("run", PD, "--out", out, "--duration", "0.3", cwd=tmp_path).returncode == 0
    assert (out / "t1_pd_eso_gait" / "recording.rrd").is_file()
    again = run_cli("run", PD, "--out", out, "--duration", "0.3", "--no-record", cwd=tmp_path)
    assert again.returncode == 0
    assert not (out / "t1_pd_eso_gait" / "recording.rrd").exists()  # not the old one


def test_kills_at_random_moments_leave_the_old_run_or_the_new_one(tmp_path):
    """SIGKILL at moments spread over a run's life: the folder is always one whole run."""
    out = tmp_path / "out"
    args = ("run", PD, "--out", out, "--duration", "1.1", "--jobs", "1")
    assert run_cli(*args, cwd=tmp_path).returncode == 0
    old = json.loads((out / "t1_pd_eso_gait" / "metrics.json").read_text())["rmse_rad"]
    rng = np.random.default_rng(7)
    seen = set()
    for delay in rng.uniform(0.15, 1.6, 6):
        p = start(*args, "--set", f"controller.kp_nm_per_rad={rng.uniform(150, 250):.3f}",
                  cwd=tmp_path)  # fmt: skip
        time.sleep(delay)
        p.kill()
        p.communicate(timeout=HANG_S)
        folder = out / "t1_pd_eso_gait"
        assert_complete(folder)
        seen.add(json.loads((folder / "metrics.json").read_text())["rmse_rad"] == old)
    print(f"kept the old run: {sorted(seen)}")


def test_bench_on_a_full_disk_with_a_cold_kernel_cache_is_one_message(tmp_path):
    """numba writes its cache the first time a kernel compiles; on a full disk that is a
    failed bench (exit 1, one line), not numba's traceback."""
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path / "cache")}
    r = run_cli("bench", "--quick", "--json", tmp_path / "b.json", cwd=tmp_path, env=env,
                preexec_fn=_limited(1024))  # fmt: skip
    assert r.returncode == 1, r.stdout + r.stderr
    assert "Traceback" not in r.stderr
    want = "aafo-bench: bench failed: cannot write: File too large"
    assert r.stderr.strip().splitlines() == [want]
    assert not (tmp_path / "b.json").exists()
