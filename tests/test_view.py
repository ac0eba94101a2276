"""``aafo-bench view``: without a display it says so and points at ``--web``; ``--web``
serves rerun's own web viewer, for real: the command in a subprocess, the printed URL's
page fetched over HTTP, the recording read back from the stream the page points at with
rerun's own client, and the viewer gone once the command is stopped."""

from __future__ import annotations

import os
import select
import signal
import socket
import subprocess
import sys
import time
import urllib.request
from pathlib import Path
from urllib.parse import parse_qs, urlparse

import pytest
from rerun.chunk import RrdReader

from aafo_bench.cli.view import viewer_executable
from tests.test_cli import write_scenario

RERUN = viewer_executable()


def cli(*args, cwd: Path, env=None, **kw) -> subprocess.CompletedProcess:
    cmd = [sys.executable, "-m", "aafo_bench", *map(str, args)]
    return subprocess.run(cmd, capture_output=True, text=True, cwd=cwd, env=env, timeout=120,
                          **kw)  # fmt: skip


@pytest.fixture(scope="module")
def recorded(tmp_path_factory) -> Path:
    tmp = tmp_path_factory.mktemp("view")
    path = write_scenario(tmp / "s.yaml", "pd_eso__gait", {"duration_s": 0.3,
                                                          "metrics.settle_s": 0.0})  # fmt: skip
    r = cli("run", path, "--out", tmp / "runs", "--quiet", cwd=tmp)
    assert r.returncode == 0, r.stderr
    return tmp / "runs" / "t1_pd_eso_gait"


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def entities(path: Path) -> set[str]:
    return {c.entity_path for c in RrdReader(path).stream()}


def test_no_display_is_one_line_that_suggests_web(recorded, tmp_path):
    if not sys.platform.startswith("linux"):
        pytest.skip("the display check is for Linux (DISPLAY, WAYLAND_DISPLAY)")
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    r = cli("view", recorded, cwd=tmp_path, env=env)
    assert r.returncode == 1 and r.stdout == ""
    assert len(r.stderr.splitlines()) == 1, r.stderr
    assert "no display" in r.stderr and f"aafo-bench view --web {recorded}" in r.stderr


def test_a_viewer_that_fails_is_exit_1_with_its_status(recorded, tmp_path):
    """A display named but not there: rerun's own viewer fails, the command says so, exit 1
    (never the viewer's own status: the exit codes are the bench's contract)."""
    if not sys.platform.startswith("linux"):
        pytest.skip("an X display that is not there is a Linux case")
    env = {k: v for k, v in os.environ.items() if k != "WAYLAND_DISPLAY"}
    r = cli("view", recorded, cwd=tmp_path, env={**env, "DISPLAY": ":97"})
    assert r.returncode == 1, r.stderr
    assert "aafo-bench: the rerun viewer ended with status" in r.stderr


def test_web_dry_run_names_its_ports(recorded, tmp_path):
    r = cli("view", recorded, "--web", "--port", "9123", "--grpc-port", "9124", "--dry-run",
            cwd=tmp_path)  # fmt: skip
    assert r.returncode == 0, r.stderr
    words = r.stdout.split()
    assert "--serve-web" in words and words[-1] == str(recorded / "recording.rrd")
    assert words[words.index("--web-viewer-port") + 1] == "9123"
    assert words[words.index("--port") + 1] == "9124"


@pytest.mark.parametrize(
    ("args", "needle"),
    [(["--port", "70000"], "--port 70000: not a port"),
     (["--port", "9200", "--grpc-port", "9200"], "must differ"),
     (["--bind", "somewhere"], "--bind 'somewhere': not an IP address")],
)  # fmt: skip
def test_web_bad_options_are_exit_2(recorded, tmp_path, args, needle):
    r = cli("view", recorded, "--web", *args, cwd=tmp_path)
    assert r.returncode == 2 and needle in r.stderr, r.stderr


def test_web_port_in_use_is_exit_2(recorded, tmp_path):
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        s.listen()
        port = s.getsockname()[1]
        r = cli("view", recorded, "--web", "--port", port, "--grpc-port", free_port(),
                cwd=tmp_path)  # fmt: skip
    assert r.returncode == 2 and f"--port {port}: cannot listen" in r.stderr, r.stderr


def _first_line(proc: subprocess.Popen, timeout_s: float) -> str:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        ready, _, _ = select.select([proc.stdout], [], [], 0.5)
        if ready:
            return proc.stdout.readline().strip()
        if proc.poll() is not None:
            break
    return ""


@pytest.mark.skipif(RERUN is None, reason="no rerun executable (rerun-sdk's rerun_cli) here")
@pytest.mark.filterwarnings("ignore:RRD file has no footer")  # a streamed file has none
def test_web_serves_the_viewer_and_the_recording(recorded, tmp_path):
    port, grpc = free_port(), free_port()
    cmd = [sys.executable, "-m", "aafo_bench", "view", str(recorded), "--web",
           "--port", str(port), "--grpc-port", str(grpc)]  # fmt: skip
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            cwd=tmp_path)  # fmt: skip
    try:
        url = _first_line(proc, 90.0)
        assert url, f"no URL printed; exit {proc.poll()}"
        page = urllib.request.urlopen(url, timeout=10).read().decode("utf-8", "replace")
        assert "<html" in page.lower() and "rerun" in page.lower()
        stream = parse_qs(urlparse(url).query)["url"][0]
        assert stream == f"rerun+http://127.0.0.1:{grpc}/proxy"
        # rerun's own client reads the stream the page points at, into a file
        got = tmp_path / "got.rrd"
        saver = subprocess.Popen([RERUN, "--save", str(got), "--port", str(free_port()), stream],
                                 stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)  # fmt: skip
        want = entities(recorded / "recording.rrd")
        try:
            deadline, seen = time.monotonic() + 60.0, set()
            while time.monotonic() < deadline and seen != want:
                time.sleep(0.5)
                try:
                    seen = entities(got) if got.is_file() else set()
                except Exception:  # a chunk half written: read again
                    seen = set()
        finally:
            saver.terminate()
            saver.wait(10)
        assert want and seen == want
    finally:
        proc.send_signal(signal.SIGTERM)
        code = proc.wait(30)
        err = proc.stderr.read()
    assert code == 143, err
    assert "serving 1 recording" in err
    for p in (port, grpc):  # the viewer stopped with the command
        with socket.socket() as s:
            assert s.connect_ex(("127.0.0.1", p)) != 0
