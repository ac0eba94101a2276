"""The bench's side of a session: it listens, takes one client, and exchanges frames.

``Session(address)`` listens at once (so a client that retries can connect while the run
is being set up); ``greet`` waits for the client and opens the handshake; ``send`` and
``read`` move frames with deadlines (``time.perf_counter`` seconds), refusing politely
any second client that connects meanwhile; ``close`` ends the session (an END frame when
it ended well) and always closes the listening socket and removes a Unix socket's file.
"""

from __future__ import annotations

import contextlib
import ipaddress
import os
import select
import socket
import stat
import time
from dataclasses import dataclass

from aafo_bench.external import protocol as p
from aafo_bench.external.protocol import ExternalError, ProtocolError

UNIX_PATH_MAX = 107  # sun_path holds 108 bytes with the NUL on Linux (104 on BSDs)
GOODBYE_S = 0.5  # how long close() waits for the client to close its end after END [s]
# In lock-step the bench polls for a reply this long before it sleeps in select [s]. A reply
# that comes within it is seen at once; a sleeping process is woken only after the
# scheduler's (on a virtual machine: the hypervisor's) wake-up latency, measured at 50-80 us
# on this project's VM against 4 us polling. Lock-step's simulated time waits for the reply
# anyway; this bounds the CPU it burns per tick. Realtime mode does not poll: on this VM a
# busy core made the pacing miss deadlines (13 of 2001 at 1 kHz, against 0 sleeping).
SPIN_S = 1e-3


class ClientLost(ExternalError):
    """The client closed the connection, or it broke."""


class ReplyTimeout(ExternalError):
    """No frame within the time allowed."""


@dataclass(frozen=True)
class Address:
    """Where the bench listens: ``tcp://HOST:PORT`` or ``unix:///absolute/path``."""

    scheme: str
    host: str = ""
    port: int = 0
    path: str = ""

    @classmethod
    def parse(cls, text: str) -> Address:
        """Raises ValueError with a one-line reason for anything else."""
        if text.startswith("unix://"):
            path = text[len("unix://") :]
            if not path.startswith("/"):
                raise ValueError(f"{text!r}: a Unix socket needs an absolute path, unix:///path")
            if len(os.fsencode(path)) > UNIX_PATH_MAX:
                raise ValueError(f"{text!r}: a Unix socket path has at most {UNIX_PATH_MAX} bytes")
            return cls("unix", path=path)
        if not text.startswith("tcp://"):
            raise ValueError(f"{text!r}: expected tcp://HOST:PORT or unix:///path")
        rest = text[len("tcp://") :]
        if rest.startswith("["):
            host, sep, port = rest[1:].partition("]:")
            if not sep or not isinstance(_ip(host), ipaddress.IPv6Address):
                raise ValueError(f"{text!r}: expected tcp://[IPv6 address]:PORT")
        else:
            host, sep, port = rest.rpartition(":")
            if not sep or not host or ":" in host:
                raise ValueError(f"{text!r}: expected tcp://HOST:PORT (an IPv6 host in brackets)")
        if not port.isdigit() or not 1 <= int(port) <= 65535:
            raise ValueError(f"{text!r}: the port must be a number from 1 to 65535")
        return cls("tcp", host=host, port=int(port))

    def __str__(self) -> str:
        if self.scheme == "unix":
            return f"unix://{self.path}"
        host = f"[{self.host}]" if ":" in self.host else self.host
        return f"tcp://{host}:{self.port}"


def _ip(text: str):
    try:
        return ipaddress.ip_address(text)
    except ValueError:
        return None


def _why(exc: OSError) -> str:
    return exc.strerror or type(exc).__name__


class Session:
    """One run's link to its external controller (see the module docstring).

    Raises:
        ExternalError: the address cannot be listened at (in use, no such folder, ...).
    """

    def __init__(self, address: Address) -> None:
        self.address = address
        self.refused = 0  # second clients sent away
        self.dropped = 0  # connections that closed before saying anything
        self._conn: socket.socket | None = None
        self._buf = bytearray()
        self._inode: int | None = None
        self._listener = self._listen()
        self._closed = False

    # -- listening --------------------------------------------------------------------
    def _listen(self) -> socket.socket:
        a = self.address
        try:
            if a.scheme == "unix":
                self._clear_stale(a.path)
                sock = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
                try:
                    sock.bind(a.path)
                    self._inode = os.stat(a.path).st_ino
                except BaseException:
                    sock.close()
                    raise
            else:
                family, kind, proto, _, where = socket.getaddrinfo(
                    a.host, a.port, type=socket.SOCK_STREAM, flags=socket.AI_PASSIVE
                )[0]
                sock = socket.socket(family, kind, proto)
                try:  # a rerun may bind while the last run's connection sits in TIME_WAIT
                    sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
                    sock.bind(where)
                except BaseException:
                    sock.close()
                    raise
            sock.listen(4)
            sock.setblocking(False)
        except socket.gaierror as exc:
            raise ExternalError(f"cannot listen at {a}: {exc.strerror or exc}") from None
        except OSError as exc:
            raise ExternalError(f"cannot listen at {a}: {_why(exc)}") from None
        return sock

    def _clear_stale(self, path: str) -> None:
        """Remove a socket file that no process listens at (left by a killed run)."""
        try:
            st = os.lstat(path)
        except FileNotFoundError:
            return
        if not stat.S_ISSOCK(st.st_mode):
            raise ExternalError(
                f"cannot listen at {self.address}: {path} exists and is not a socket"
            )
        probe = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
        try:
            probe.settimeout(1.0)
            probe.connect(path)
        except (ConnectionRefusedError, FileNotFoundError):
            with contextlib.suppress(FileNotFoundError):
                os.unlink(path)
            return
        except OSError:
            pass
        finally:
            probe.close()
        raise ExternalError(f"cannot listen at {self.address}: another process listens there")

    def greet(
        self, hello: bytes, connect_timeout_s: float, reply_timeout_s: float, max_length: int
    ) -> tuple[int, bytes]:
        """Wait for a client, send it ``hello`` and return its first frame.

        A connection that closes without sending a byte (a port probe, or a client that
        gave up) is dropped, and the bench waits on for another within the connect timeout.

        Raises:
            ReplyTimeout: nobody connected within ``connect_timeout_s``, or the client sent
                nothing within ``reply_timeout_s``.
            ClientLost, ProtocolError: as ``read``.
        """
        connect_by = time.perf_counter() + connect_timeout_s
        while True:
            self._accept(connect_by, connect_timeout_s)
            deadline = time.perf_counter() + reply_timeout_s
            try:
                self.send(hello, deadline)
                got = self.read(deadline, max_length)
            except ClientLost:
                if self._buf:
                    raise
                self._conn.close()
                self._conn = None
                self.dropped += 1
                continue
            if got is None:
                raise ReplyTimeout(
                    f"the client at {self.address} sent no HELLO_ACK within "
                    f"{reply_timeout_s:g} s (controller.reply_timeout_s)"
                )
            return got

    def _accept(self, deadline: float, timeout_s: float) -> None:
        while True:
            left = deadline - time.perf_counter()
            if left <= 0.0:
                raise ReplyTimeout(
                    f"no client connected to {self.address} within {timeout_s:g} s "
                    "(controller.connect_timeout_s)"
                )
            ready, _, _ = select.select([self._listener], [], [], left)
            if not ready:
                continue
            try:
                conn, _ = self._listener.accept()
            except (BlockingIOError, ConnectionAbortedError):
                continue
            if conn.family != socket.AF_UNIX:
                conn.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
            conn.setblocking(False)
            self._conn = conn
            return

    def _refuse(self) -> None:
        """A second client: tell it the bench is busy, close it, keep the first."""
        try:
            extra, _ = self._listener.accept()
        except (BlockingIOError, ConnectionAbortedError):
            return
        self.refused += 1
        with contextlib.suppress(OSError):
            extra.settimeout(0.1)
            extra.sendall(
                p.pack_error(p.E_BUSY, f"busy: the bench at {self.address} serves another client")
            )
        extra.close()

    # -- frames -------------------------------------------------------------------------
    def send(self, data, deadline: float) -> None:
        """Send one frame whole.

        Raises:
            ClientLost: the connection broke.
            ReplyTimeout: the client's receive buffer stayed full until ``deadline``.
        """
        conn = self._conn
        view = memoryview(data)
        while view:
            try:
                n = conn.send(view)
            except BlockingIOError:
                left = deadline - time.perf_counter()
                if left <= 0.0:
                    raise ReplyTimeout(
                        "the client stopped reading (its receive buffer is full)"
                    ) from None
                select.select([], [conn], [], left)
                continue
            except OSError as exc:
                raise ClientLost(f"the connection to the client broke ({_why(exc)})") from None
            view = view[n:]

    def read(
        self, deadline: float, max_length: int, spin_s: float = 0.0
    ) -> tuple[int, bytes] | None:
        """The next whole frame ``(type, bytes)``, or None if none is complete at ``deadline``.

        ``spin_s`` [s]: poll for it this long before sleeping (lock-step: ``SPIN_S``).

        Bytes already here are always looked at, even past the deadline. A second client
        that connects meanwhile is refused.

        Raises:
            ClientLost: the client closed the connection, or it broke.
            ProtocolError: a header with a length below 8 or above ``max_length``.
        """
        buf, conn = self._buf, self._conn
        watch = [conn, self._listener]
        spin_until = time.perf_counter() + spin_s
        while True:
            if len(buf) >= 8:
                kind, length = p.HEADER.unpack_from(buf)
                if length < 8 or length > max_length:
                    raise ProtocolError(
                        f"malformed frame from the client: {p.describe(kind)} with a length "
                        f"of {length} bytes"
                    )
                if len(buf) >= length:
                    frame = bytes(buf[:length])
                    del buf[:length]
                    return kind, frame
            now = time.perf_counter()
            left = deadline - now
            ready, _, _ = select.select(watch, [], [], 0.0 if now < spin_until else max(left, 0.0))
            if self._listener in ready:
                self._refuse()
            if conn not in ready:
                if left <= 0.0:
                    return None
                continue
            try:
                chunk = conn.recv(65536)
            except BlockingIOError:
                continue
            except OSError as exc:
                raise ClientLost(f"the connection to the client broke ({_why(exc)})") from None
            if not chunk:
                raise ClientLost("the client closed the connection")
            buf += chunk

    def tell(self, code: int, text: str) -> None:
        """Send the client an ERROR frame, if it can still take one (best effort)."""
        if self._conn is not None:
            with contextlib.suppress(OSError):
                self._conn.send(p.pack_error(code, text))

    # -- the end ------------------------------------------------------------------------
    def close(self, end_frame: bytes | None = None) -> None:
        """End the session: close the listening socket and remove the Unix socket's file
        (first, so that a client reconnecting after END finds nobody listening, not this
        run's backlog), send ``end_frame`` (END) if given, wait briefly for the client to
        close its end, and close the connection. Idempotent; never raises."""
        if self._closed:
            return
        self._closed = True
        conn, self._conn = self._conn, None
        try:
            self._listener.close()
            self._unlink()
        finally:
            if conn is not None:
                if end_frame is not None:
                    self._goodbye(conn, end_frame)
                conn.close()

    def _goodbye(self, conn: socket.socket, end_frame: bytes) -> None:
        """END, then read to the client's EOF (so TIME_WAIT stays on its side), briefly."""
        deadline = time.perf_counter() + GOODBYE_S
        with contextlib.suppress(OSError):
            view = memoryview(end_frame)
            while view and select.select([], [conn], [], max(deadline - time.perf_counter(), 0))[1]:
                view = view[conn.send(view) :]
            conn.shutdown(socket.SHUT_WR)
            while (left := deadline - time.perf_counter()) > 0.0:
                ready, _, _ = select.select([conn], [], [], left)
                if ready and not conn.recv(65536):
                    break

    def _unlink(self) -> None:
        if self._inode is None:
            return
        path, inode, self._inode = self.address.path, self._inode, None
        with contextlib.suppress(OSError):
            if os.stat(path).st_ino == inode:  # ours, not a socket another bench made since
                os.unlink(path)
