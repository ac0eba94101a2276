#!/usr/bin/env python3
"""The paper's PD (Kp 200, Kd 4) as an external controller of aafo-bench, over a socket.

Only the standard library: this is what a client written from docs/external.md alone
looks like. It connects to the bench (retrying until the bench listens, so the two can
start in either order), answers every OBSERVATION with a COMMAND

    u = Kp (reference - angle) + Kd (reference velocity - velocity)

(the bench's own ``controllers/pd.py``, term for term, so lock-step runs are bit-identical)
and publishes one diagnostic, ``error_rad`` = reference - angle.

    python examples/external/pd_client.py --address tcp://127.0.0.1:7357
    aafo-bench run examples/external/pd_external.yaml        # in another shell, any order
"""

from __future__ import annotations

import argparse
import errno
import socket
import struct
import sys
import time

VERSION = 1
MAGIC = 0x4F464141  # b"AAFO" as a little-endian uint32
HELLO, HELLO_ACK, OBSERVATION, COMMAND, END, ERROR = 1, 2, 3, 4, 5, 6
HEADER = struct.Struct("<II")  # type, length (of the whole frame, header included)
HELLO_HEAD = struct.Struct("<IIIIII17d")  # 160 bytes; the preview offsets follow
OBSERVATION_HEAD = struct.Struct("<IIQ8d")  # 80 bytes; the preview follows
DIAGNOSTICS = ("error_rad",)


def parse_address(text: str):
    if text.startswith("unix://"):
        return socket.AF_UNIX, text[len("unix://") :]
    if not text.startswith("tcp://"):
        raise SystemExit(f"pd_client: bad address {text!r}: tcp://HOST:PORT or unix:///path")
    host, _, port = text[len("tcp://") :].rpartition(":")
    host = host.strip("[]")
    return (socket.AF_INET6 if ":" in host else socket.AF_INET), (host, int(port))


def connect(address: str, wait_s: float) -> socket.socket:
    """Connect, retrying while nothing listens at ``address`` (for up to ``wait_s``)."""
    family, where = parse_address(address)
    deadline = time.monotonic() + wait_s
    while True:
        sock = socket.socket(family, socket.SOCK_STREAM)
        try:
            sock.connect(where)
            if family != socket.AF_UNIX and sock.getsockname() == sock.getpeername():
                # a local port nobody listens at can connect to itself: not the bench
                raise ConnectionRefusedError(errno.ECONNREFUSED, "connected to itself")
        except OSError as exc:
            sock.close()
            retry = exc.errno in (errno.ECONNREFUSED, errno.ENOENT, errno.ECONNRESET)
            if not retry or time.monotonic() > deadline:
                raise SystemExit(f"pd_client: cannot connect to {address}: {exc}") from None
            time.sleep(0.02)
            continue
        if family != socket.AF_UNIX:
            sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        return sock


POLL = False  # --poll: spin on the socket instead of sleeping in recv


def recv_exact(sock: socket.socket, n: int) -> bytes:
    buf = bytearray()
    while len(buf) < n:
        if POLL:  # a sleeping process wakes only after the OS's (a VM's) wake-up latency
            try:
                chunk = sock.recv(n - len(buf), socket.MSG_DONTWAIT)
            except BlockingIOError:
                continue
        else:
            chunk = sock.recv(n - len(buf))
        if not chunk:
            raise ConnectionError("the bench closed the connection")
        buf += chunk
    return bytes(buf)


def read_frame(sock: socket.socket) -> tuple[int, bytes]:
    head = recv_exact(sock, HEADER.size)
    kind, length = HEADER.unpack(head)
    return kind, head + recv_exact(sock, length - HEADER.size)


def bench_error(frame: bytes) -> str:
    code, n = struct.unpack_from("<II", frame, 8)
    return f"the bench ended the session (error {code}): {frame[16 : 16 + n].decode()}"


class NoHello(Exception):
    """The connection closed before the bench's HELLO (a run that was ending): retry."""


def session(sock: socket.socket, kp: float, kd: float, estimate: bool) -> int:
    """One session, HELLO to END; returns the observations answered."""
    try:
        kind, frame = read_frame(sock)
    except (ConnectionError, OSError):
        raise NoHello from None
    if kind == ERROR:
        raise SystemExit("pd_client: " + bench_error(frame))
    _, _, magic, version, _flags, n_preview = HELLO_HEAD.unpack_from(frame)[:6]
    if kind != HELLO or magic != MAGIC:
        raise SystemExit(f"pd_client: expected a HELLO, got frame type {kind}")
    if version != VERSION:
        print(f"pd_client: the bench speaks protocol {version}, this client {VERSION}",
              file=sys.stderr)  # fmt: skip
    names = b"".join(n.encode().ljust(32, b"\0") for n in DIAGNOSTICS)
    ack = struct.pack("<IIIIII", HELLO_ACK, 24 + len(names), MAGIC, VERSION, len(DIAGNOSTICS), 0)
    sock.sendall(ack + names)
    obs_size = OBSERVATION_HEAD.size + 8 * n_preview
    command = struct.Struct(f"<IIQ{1 + len(DIAGNOSTICS)}d")
    unpack = OBSERVATION_HEAD.unpack_from
    answered = 0
    while True:
        kind, frame = read_frame(sock)
        if kind == OBSERVATION and len(frame) == obs_size:
            _, _, seq, _t, angle, velocity, ref, ref_vel, _u_d, _z1, z2 = unpack(frame)
            v = z2 if estimate else velocity
            u = kp * (ref - angle) + kd * (ref_vel - v)
            sock.sendall(command.pack(COMMAND, command.size, seq, u, ref - angle))
            answered += 1
        elif kind == END:
            return answered
        elif kind == ERROR:
            raise SystemExit("pd_client: " + bench_error(frame))
        else:
            raise SystemExit(f"pd_client: unexpected frame type {kind} of {len(frame)} bytes")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--address", default="tcp://127.0.0.1:7357",
                    help="the bench's address, tcp://HOST:PORT or unix:///path")  # fmt: skip
    ap.add_argument("--kp", type=float, default=200.0, help="[N m/rad] (the paper's 200)")
    ap.add_argument("--kd", type=float, default=4.0, help="[N m s/rad] (the paper's 4)")
    ap.add_argument("--velocity", choices=("measured", "estimate"), default="measured",
                    help="the measured velocity, or the observer's estimate")  # fmt: skip
    ap.add_argument("--sessions", type=int, default=1,
                    help="sessions to serve, one per run, then exit (0: forever)")  # fmt: skip
    ap.add_argument("--wait", type=float, default=60.0,
                    help="how long to keep retrying to connect [s]")  # fmt: skip
    ap.add_argument("--poll", action="store_true",
                    help="wait for each observation by polling the socket (one busy core) "
                         "rather than sleeping: a lower round trip")  # fmt: skip
    args = ap.parse_args(argv)
    global POLL
    POLL = args.poll
    served = 0
    while args.sessions == 0 or served < args.sessions:
        with connect(args.address, args.wait) as sock:
            try:
                n = session(sock, args.kp, args.kd, args.velocity == "estimate")
            except NoHello:
                continue
            except ConnectionError as exc:
                raise SystemExit(f"pd_client: {exc}") from None
        served += 1
        print(f"pd_client: session {served} ended after {n} observations", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
