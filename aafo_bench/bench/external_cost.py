"""What a controller in another process costs: the lock-step round trip and realtime jitter.

The reference clients of ``examples/external/`` (in a source checkout) serve Table 1's
PD+ESO gait scenario with the PD made external (``controller: {kind: external}``), on
localhost, each run in this process (the garbage collector paused, as for the bench's
other per-call timings) and the client a separate process, neither pinned:

* the lock-step round trip per controller tick: the loop's own time of each ``step`` call
  (observation packed and sent, the command received and unpacked), every call of every
  repeat, over TCP and a Unix socket, for the C client (when ``cc`` is here) and the
  Python one; and the wall time per tick the external PD adds over the same PD in-process;
* how fast a 100 Hz external controller runs the ankle: simulated over wall time;
* the realtime mode (``controller.realtime``) at 1 kHz: the jitter of the interval between
  two observations against the period, the deadline misses, and the round trip.
"""

from __future__ import annotations

import contextlib
import gc
import random
import shutil
import socket
import subprocess
import sys
import tempfile
from collections.abc import Iterator
from pathlib import Path

import numpy as np

from aafo_bench.loop.runner import run
from aafo_bench.resources import scenarios_dir
from aafo_bench.scenario.loader import load_scenario
from aafo_bench.scenario.models import Scenario

CLIENTS = Path(__file__).resolve().parents[2] / "examples" / "external"
BASE = "table1/pd_eso__gait.yaml"
TARGET_ROUND_TRIP_US = 50.0  # issue 14: so that a 100 Hz external PD runs at >= 10x
TARGET_REALTIME_FACTOR = 10.0


def _port() -> int:
    """A free TCP port below the ephemeral range (no self-connect while the client retries)."""
    rng = random.Random()
    for _ in range(1000):
        port = rng.randrange(20000, 32000)
        with socket.socket() as s, contextlib.suppress(OSError):
            s.bind(("127.0.0.1", port))
            return port
    raise RuntimeError("no free port in 20000-32000")


def _scenario(address: str, rate_hz: float, duration_s: float, realtime: bool = False):
    controller = (
        f"controller={{kind: external, rate_hz: {rate_hz}, address: '{address}', "
        f"connect_timeout_s: 30, reply_timeout_s: 10, realtime: {str(realtime).lower()}}}"
    )
    edits = [f"duration_s={duration_s}", "metrics.settle_s=0", controller]
    return load_scenario(scenarios_dir() / BASE, edits)


@contextlib.contextmanager
def _client(command: list[str]) -> Iterator[None]:
    """A client that serves every run until the block ends, then is killed."""
    proc = subprocess.Popen(
        [*command, "--sessions", "0"],
        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True,
    )  # fmt: skip
    try:
        yield
    finally:
        proc.kill()
        proc.wait(10)


def _compiled(folder: Path) -> Path | None:
    cc = shutil.which("cc")
    if cc is None or not (CLIENTS / "pd_client.c").is_file():
        return None
    exe = folder / "pd_client"
    flags = ["-std=c99", "-O2", "-ffp-contract=off", "-o", str(exe)]
    res = subprocess.run([cc, *flags, str(CLIENTS / "pd_client.c")], capture_output=True)
    return exe if res.returncode == 0 else None


def _percentiles(us: np.ndarray) -> dict:
    return {
        "mean": float(us.mean()),
        "std": float(us.std()),
        "median": float(np.median(us)),
        "p99": float(np.percentile(us, 99)),
        "max": float(us.max()),
        "calls": int(us.size),
    }


def _stats(summary: dict) -> dict:
    keys = ("mean", "std", "median", "p99", "max")
    out = {k: summary[f"round_trip_us_{k}"] for k in keys}
    out["calls"] = summary["ticks"]
    return out


def _run(sc: Scenario):
    gc.disable()  # as for the bench's other per-call timings: a real-time thread would not
    try:  # collect; here a full collection of this process's heap takes ~0.1 s
        res = run(sc)
    finally:
        gc.enable()
    if res.status != "ok":
        raise RuntimeError(f"external bench run failed: {res.message}")
    return res


def external_cost(quick: bool = False) -> dict:
    """Every figure of the module docstring (``skipped`` says why one is missing)."""
    if not (CLIENTS / "pd_client.py").is_file():
        return {"skipped": f"no reference clients at {CLIENTS} (a source checkout has them)"}
    duration = 1.0 if quick else 3.0
    repeat = 1 if quick else 3
    out: dict = {
        "target_round_trip_us": TARGET_ROUND_TRIP_US,
        "target_realtime_factor": TARGET_REALTIME_FACTOR,
        "duration_s": duration,
        "round_trip_us": {},
        "per_tick_us": {},
    }
    with tempfile.TemporaryDirectory(prefix="aafo-bench-ext-") as tmp:
        folder = Path(tmp)
        py = [sys.executable, str(CLIENTS / "pd_client.py")]
        clients = {"python": py, "python-poll": [*py, "--poll"]}
        exe = _compiled(folder)
        if exe is not None:
            clients = {"c": [str(exe)], **clients}
        base = load_scenario(
            scenarios_dir() / BASE, [f"duration_s={duration}", "metrics.settle_s=0"]
        )
        _run(base)  # warm-up: imports, compiled kernels
        for name, command in clients.items():
            for kind in ("tcp", "unix"):
                address = (
                    f"tcp://127.0.0.1:{_port()}" if kind == "tcp" else f"unix://{folder}/b.sock"
                )
                sc = _scenario(address, 1000.0, duration)
                walls, inside, calls = [], [], []
                with _client([*command, "--address", address]):
                    for _ in range(repeat):  # interleaved with the in-process PD
                        ext = _run(sc)
                        walls.append(ext.wall_time_s)
                        calls.append(ext.timing_ns["external"])
                        inside.append(_run(base).wall_time_s)
                us = np.concatenate(calls) / 1e3  # every step call: one round trip
                out["round_trip_us"][f"{name}_{kind}"] = _percentiles(us)
                out["per_tick_us"][f"{name}_{kind}"] = float(
                    (np.median(walls) - np.median(inside)) / calls[0].size * 1e6
                )
        name, command = next(iter(clients.items()))  # the fastest client there is
        address = f"unix://{folder}/r.sock"
        with _client([*command, "--address", address]):
            slow = _run(_scenario(address, 100.0, 4.4))
            rt = _run(_scenario(address, 1000.0, 1.0 if quick else 2.0, realtime=True))
        out["realtime_factor_100hz"] = {
            "client": name,
            "sim_s": 4.4,
            "wall_s": slow.wall_time_s,
            "factor": 4.4 / slow.wall_time_s,
        }
        s = rt.summaries["external"]
        out["realtime"] = {
            "client": name,
            "rate_hz": 1000.0,
            "ticks": s["ticks"],
            "jitter_us_std": s["jitter_us_std"],
            "jitter_us_max": s["jitter_us_max"],
            "deadline_misses": s["deadline_misses"],
            "late_replies_discarded": s["late_replies_discarded"],
            "round_trip_us": _stats(s),
        }
    return out
