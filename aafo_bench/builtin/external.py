"""A controller in another process: ``controller: {kind: external, address: ...}``.

The bench listens at ``address`` (``tcp://HOST:PORT`` or ``unix:///path``); the user's
controller (firmware, a ROS node, ``examples/external/pd_client.c``) connects to it. At
every controller tick the bench sends the observation and waits for the torque (the wire
format: docs/external.md). The observer and the stand's DN-SEA command stay in the bench,
as for every controller.

Lock-step (the default): simulated time waits for each reply, so a run is bit-identical to
the same controller run in-process. ``realtime: true`` (``--realtime``): a reply must come
within one period of its observation; a late one leaves the previous command held, counts
as a deadline miss (``metrics.json``: ``external.deadline_misses``) and, when it arrives,
is known by its sequence number and discarded.

A client that never connects, disconnects, stops answering or breaks the protocol ends
the run (status "error", exit 1) with a message naming the simulated time.
"""

from __future__ import annotations

import struct
import time
import weakref

import numpy as np
from pydantic import Field, field_validator

from aafo_bench import registry
from aafo_bench.api import NominalPlant, Observation
from aafo_bench.external import protocol as p
from aafo_bench.external.protocol import ExternalError, ProtocolError
from aafo_bench.external.server import SPIN_S, Address, ReplyTimeout, Session
from aafo_bench.scenario.types import Model, NonNegFloat, PosFloat

KIND = "external"
MISSED = "deadline_missed"  # the bench's own diagnostic in realtime mode


class ExternalSettings(Model):
    """A controller in another process, reached over a socket (docs/external.md)."""

    rate_hz: PosFloat = 1000.0
    """Controller rate: one observation and one command per period [Hz]."""
    address: str = "tcp://127.0.0.1:7357"
    """Where the bench listens for the controller: tcp://HOST:PORT or unix:///path."""
    connect_timeout_s: PosFloat = 30.0
    """How long the bench waits for the controller to connect [s]."""
    reply_timeout_s: PosFloat = 5.0
    """How long the controller may go without answering before the run fails [s]."""
    preview_s: tuple[NonNegFloat, ...] = Field(default=(), max_length=p.MAX_PREVIEW)
    """Offsets after each tick at which the controller is sent the reference [s]."""

    @field_validator("address")
    @classmethod
    def _address(cls, value: str) -> str:
        Address.parse(value)
        return value


class ExternalController:
    """The bench's end of the session; ``step`` is one round trip (see the module doc)."""

    def __init__(self, config: ExternalSettings, plant: NominalPlant, period_s: float) -> None:
        self.config, self.plant, self.period_s = config, plant, period_s
        self.realtime = bool(config.realtime)
        self.preview_s = tuple(config.preview_s)
        self.diagnostics: dict[str, float] = {}
        try:
            self._session = Session(Address.parse(config.address))
        except ExternalError as exc:  # its message, not the socket calls behind it
            raise ExternalError(str(exc)) from None
        weakref.finalize(self, self._session.close)  # interrupted runs close it too
        n = len(self.preview_s)
        self._obs = bytearray(p.observation_size(n))
        self._seq = 0
        self._u = 0.0
        self._names: tuple[str, ...] = ()
        self._sent: list[float] = []  # perf_counter at each observation [s]
        self._rtt: list[float] = []  # [s]
        self._misses = self._discarded = 0
        self._last_reply = 0.0
        self._failed = False

    # -- the contract -------------------------------------------------------------------
    def reset(self, angle_rad: float, velocity_rad_s: float) -> None:
        try:
            self._open(angle_rad, velocity_rad_s)
        except ExternalError as exc:
            self._fail(exc)
            raise ExternalError(self._where(exc, "opening the session, t = 0 s")) from None
        except BaseException:
            self._session.close()
            raise

    def step(self, obs: Observation) -> float:
        tick = self._seq
        try:
            if self.realtime:
                return self._step_realtime(obs)
            return self._step_lockstep(obs)
        except ExternalError as exc:
            self._fail(exc)
            at = f"at t = {obs.t_s:.6g} s, tick {tick}"
            raise ExternalError(self._where(exc, at)) from None
        except BaseException:
            self._session.close()
            raise

    def summary(self) -> dict[str, float]:
        """Called once after the run: ends the session and returns its statistics."""
        if not self._failed:
            self._session.close(p.pack_end(self._seq))
        self._session.close()
        rtt = np.asarray(self._rtt) * 1e6
        nan = float("nan")
        out = {
            "ticks": self._seq,
            "deadline_misses": self._misses,
            "late_replies_discarded": self._discarded,
            "refused_clients": self._session.refused,
            "dropped_connections": self._session.dropped,
            "round_trip_us_mean": float(rtt.mean()) if rtt.size else nan,
            "round_trip_us_std": float(rtt.std()) if rtt.size else nan,
            "round_trip_us_median": float(np.median(rtt)) if rtt.size else nan,
            "round_trip_us_p99": float(np.percentile(rtt, 99)) if rtt.size else nan,
            "round_trip_us_max": float(rtt.max()) if rtt.size else nan,
            "jitter_us_std": nan,
            "jitter_us_max": nan,
        }
        if self.realtime and len(self._sent) > 2:
            # the interval between two observations, against the period
            dev = (np.diff(np.asarray(self._sent)) - self.period_s) * 1e6
            out["jitter_us_std"] = float(dev.std())
            out["jitter_us_max"] = float(np.abs(dev).max())
        return out

    # -- the session --------------------------------------------------------------------
    def _open(self, angle: float, velocity: float) -> None:
        c, plant = self.config, self.plant
        fb = plant.four_bar
        geometry = (
            fb.crank_m, fb.coupler_m, fb.rocker_m, *fb.crank_pivot_m, fb.rocker_angle0_rad,
            float(fb.branch), *fb.working_range_rad,
        )  # fmt: skip
        hello = p.Hello(
            rate_hz=float(c.rate_hz),
            period_s=self.period_s,
            reply_timeout_s=float(c.reply_timeout_s),
            realtime=self.realtime,
            plant=(*plant[:3], *geometry),  # J, B, K, the four-bar
            initial=(float(angle), float(velocity)),
            preview_s=self.preview_s,
        )
        kind, frame = self._session.greet(
            p.pack_hello(hello),
            c.connect_timeout_s,
            c.reply_timeout_s,
            p.ack_size(p.MAX_DIAGNOSTICS) + p.MAX_TEXT,
        )
        if kind == p.ERROR:
            self._client_error(frame)
        if len(frame) < p.HELLO_ACK_HEAD.size:
            raise ProtocolError(f"a {len(frame)}-byte frame cannot be a HELLO_ACK")
        n = p.check_ack_head(frame[: p.HELLO_ACK_HEAD.size])
        reserved = (MISSED,) if self.realtime else ()
        self._names = p.ack_names(frame[p.HELLO_ACK_HEAD.size :], reserved)
        self.diagnostics = dict.fromkeys(self._names, 0.0)
        if self.realtime:
            self.diagnostics[MISSED] = 0.0
        self._reply = p.COMMAND_HEAD.size + 8 * n
        self._unpack = struct.Struct(f"<IIQ{1 + n}d").unpack
        self._max = max(self._reply, p.ERROR_HEAD.size + p.MAX_TEXT)
        self._last_reply = time.perf_counter()

    def _send(self, obs: Observation, deadline: float) -> float:
        p.pack_observation_into(self._obs, self._seq, obs[:8], obs.preview_rad)
        now = time.perf_counter()
        self._sent.append(now)
        self._session.send(self._obs, deadline)
        return now

    def _command(self, got: tuple[int, bytes]) -> tuple[int, tuple[float, ...]]:
        """``(seq, (u, diagnostics...))`` of a COMMAND frame."""
        kind, frame = got
        if kind == p.COMMAND and len(frame) == self._reply:
            values = self._unpack(frame)
            return values[2], values[3:]
        if kind == p.ERROR:
            self._client_error(frame)
        raise ProtocolError(
            f"malformed frame from the client: expected a COMMAND (type {p.COMMAND}) of "
            f"{self._reply} bytes, got {p.describe(kind)} of {len(frame)} bytes"
        )

    def _use(self, values: tuple[float, ...]) -> float:
        self._u = values[0]
        diag = self.diagnostics
        for name, value in zip(self._names, values[1:], strict=True):
            diag[name] = value
        return self._u

    def _step_lockstep(self, obs: Observation) -> float:
        timeout = self.config.reply_timeout_s
        t0 = time.perf_counter()
        deadline = t0 + timeout
        self._send(obs, deadline)
        got = self._session.read(deadline, self._max, SPIN_S)
        if got is None:
            raise ReplyTimeout(
                f"no reply from the client within {timeout:g} s (controller.reply_timeout_s)"
            )
        seq, values = self._command(got)
        if seq != self._seq:
            raise ProtocolError(self._out_of_sequence(seq), p.E_SEQUENCE)
        self._rtt.append(time.perf_counter() - t0)
        self._seq += 1
        return self._use(values)

    def _step_realtime(self, obs: Observation) -> float:
        s, seq = self._session, self._seq
        now = time.perf_counter()
        while (got := s.read(now, self._max)) is not None:  # replies that came too late
            self._late(*self._command(got))
        sent = self._send(obs, now + self.config.reply_timeout_s)
        deadline = sent + self.period_s
        self._seq += 1
        while (got := s.read(deadline, self._max)) is not None:
            r_seq, values = self._command(got)
            if r_seq == seq:
                self._rtt.append(time.perf_counter() - sent)
                self._last_reply = time.perf_counter()
                self.diagnostics[MISSED] = 0.0
                return self._use(values)
            self._late(r_seq, values)
        self._misses += 1  # the previous command (and diagnostics) held
        self.diagnostics[MISSED] = 1.0
        silent = time.perf_counter() - self._last_reply
        if silent > self.config.reply_timeout_s:
            raise ReplyTimeout(
                f"no reply from the client for {silent:.3g} s (controller.reply_timeout_s "
                f"{self.config.reply_timeout_s:g} s)"
            )
        return self._u

    def _late(self, seq: int, values) -> None:
        """A reply to an earlier observation, past its deadline: recognised and discarded."""
        if seq >= self._seq:
            raise ProtocolError(self._out_of_sequence(seq), p.E_SEQUENCE)
        self._rtt.append(time.perf_counter() - self._sent[seq])
        self._last_reply = time.perf_counter()
        self._discarded += 1

    def _out_of_sequence(self, seq: int) -> str:
        want = self._seq if not self.realtime else self._seq - 1
        return f"out-of-sequence reply from the client: sequence number {seq}, expected {want}"

    def _client_error(self, frame: bytes) -> None:
        code, text = p.unpack_error(frame)
        raise ExternalError(f"the client reported an error (code {code}): {text}")

    def _where(self, exc: ExternalError, at: str) -> str:
        text, address = str(exc), str(self._session.address)
        return f"{text} ({at}{'' if address in text else f'; the client at {address}'})"

    def _fail(self, exc: ExternalError) -> None:
        """Tell the client why the session ends (if it can still hear it), then close."""
        self._failed = True
        code = exc.code if isinstance(exc, ProtocolError) else p.E_TIMEOUT
        if isinstance(exc, ReplyTimeout | ProtocolError):
            self._session.tell(code, str(exc))
        self._session.close()


# The kind is reserved by the bench (``registry.RESERVED_KINDS``), so that no plug-in can
# take it; the bench's own class takes it through the registry's door directly.
registry.CONTROLLERS.add(KIND, ExternalController, ExternalSettings)
