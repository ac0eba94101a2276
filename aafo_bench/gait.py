"""Reference gait: smooth periodic ankle angle and ankle moment over one stride.

The data is Winter's normative stride (D. A. Winter, *Biomechanics and Motor Control of
Human Movement*, 4th ed., Wiley 2009, Tables A.4 and A.5(a)); see ``data/PROVENANCE.md``.
The controllers differentiate the reference twice, so the raw frames are replaced by a
Fourier series fitted by linear least squares, with analytic derivatives.
"""

from __future__ import annotations

import csv
import io
import math
from dataclasses import dataclass, field
from functools import cache
from importlib.resources import files

import numpy as np

PAPER_ANGLE_RANGE_RAD = 0.57
PAPER_PEAK_MOMENT_NM_PER_KG = 1.35
PAPER_GAIT_PERIOD_S = 1.1

RESAMPLED_FILE = "winter_ankle_gait_1pct.csv"
RAW_FRAMES_FILE = "winter_ankle_gait_raw_frames.csv"
_DENSE_SAMPLES = 4096


@dataclass(frozen=True, eq=False)
class FourierSeries:
    """Periodic series f(phase) = a0 + sum_k a_k cos(2 pi k phase) + b_k sin(2 pi k phase).

    The phase is in cycles, so the series has period 1. Equality is identity (the
    coefficients are arrays).

    Attributes:
        a0: Constant term.
        a: Cosine coefficients for k = 1..H, shape (H,).
        b: Sine coefficients for k = 1..H, shape (H,).
    """

    a0: float
    a: np.ndarray
    b: np.ndarray

    def __post_init__(self) -> None:
        a = np.array(self.a, dtype=float)
        b = np.array(self.b, dtype=float)
        if a.ndim != 1 or a.shape != b.shape:
            raise ValueError(f"a and b must be 1-D of equal length, got {a.shape}, {b.shape}")
        a.flags.writeable = b.flags.writeable = False
        w = 2.0 * np.pi * np.arange(1, a.size + 1)  # [rad per cycle]
        c = a - 1j * b  # Re(c exp(i w phase)) = a cos(w phase) + b sin(w phase)
        set_ = object.__setattr__
        for name, val in (("a0", float(self.a0)), ("a", a), ("b", b), ("_w", w)):
            set_(self, name, val)
        set_(self, "_c", (c, 1j * w * c, -(w**2) * c))  # value, d1, d2 coefficients

    def _eval(self, phase, order: int):
        arg = np.asarray(phase, dtype=float)[..., None] * self._w
        # An explicit product and sum, not ``@``: BLAS picks its kernel by CPU
        # (OPENBLAS_CORETYPE), and its last-bit differences would reach the chaotic MPC
        # runs (docs/decisions.md D19).
        return (np.exp(1j * arg) * self._c[order]).sum(axis=-1).real

    def value(self, phase) -> np.ndarray:
        """Series value at ``phase`` [cycles] (scalar or array; shape is kept)."""
        return self.a0 + self._eval(phase, 0)

    def d1(self, phase) -> np.ndarray:
        """First derivative with respect to phase [per cycle]."""
        return self._eval(phase, 1)

    def d2(self, phase) -> np.ndarray:
        """Second derivative with respect to phase [per cycle^2]."""
        return self._eval(phase, 2)

    def scaled(self, factor: float) -> FourierSeries:
        """Return the series multiplied by ``factor`` (all coefficients, about zero)."""
        return FourierSeries(self.a0 * factor, self.a * factor, self.b * factor)

    def extrema(self) -> tuple[float, float]:
        """Minimum and maximum over one cycle: dense grid, then Newton steps on d1."""
        grid = np.arange(_DENSE_SAMPLES) / _DENSE_SAMPLES
        v = self.value(grid)
        phases = grid[[np.argmin(v), np.argmax(v)]]
        for _ in range(6):
            curvature = self.d2(phases)
            step = np.where(curvature != 0.0, self.d1(phases) / curvature, 0.0)
            phases = phases - np.clip(step, -1.0 / _DENSE_SAMPLES, 1.0 / _DENSE_SAMPLES)
        lo, hi = self.value(phases)
        return float(min(lo, v.min())), float(max(hi, v.max()))

    @classmethod
    def fit(cls, phase, values, harmonics: int) -> FourierSeries:
        """Least-squares fit to samples over one cycle (``least_squares_plain``).

        Args:
            phase: Sample phases [cycles], shape (N,); samples should cover one cycle once.
            values: Sample values, shape (N,).
            harmonics: Number of harmonics H; needs N >= 2 H + 1 samples.
        """
        phase = np.asarray(phase, dtype=float).ravel()
        values = np.asarray(values, dtype=float).ravel()
        if phase.shape != values.shape:
            raise ValueError("phase and values must have the same length")
        if harmonics < 0 or phase.size < 2 * harmonics + 1:
            raise ValueError(f"{phase.size} samples cannot determine {harmonics} harmonics")
        w = [2.0 * math.pi * k for k in range(1, harmonics + 1)]
        design = [
            [1.0] + [math.cos(x * wk) for wk in w] + [math.sin(x * wk) for wk in w]
            for x in phase.tolist()
        ]
        coef = least_squares_plain(design, values.tolist())
        return cls(coef[0], coef[1 : harmonics + 1], coef[harmonics + 1 :])


def least_squares_plain(rows: list[list[float]], y: list[float]) -> list[float]:
    """``argmin |A x - y|`` by modified Gram-Schmidt, in plain float arithmetic.

    Not ``numpy.linalg.lstsq``: LAPACK calls BLAS, whose kernel (and so the last bit of the
    fitted coefficients) depends on the CPU (OPENBLAS_CORETYPE); this gives the same bits on
    every machine (docs/decisions.md D19). ``rows`` is A row by row, of full column rank.
    """
    n = len(rows[0])
    q = [[r[j] for r in rows] for j in range(n)]  # the columns of A
    r = [[0.0] * n for _ in range(n)]
    for j in range(n):
        for i in range(j):
            r[i][j] = sum(a * b for a, b in zip(q[i], q[j], strict=True))
            q[j] = [b - r[i][j] * a for a, b in zip(q[i], q[j], strict=True)]
        r[j][j] = math.sqrt(sum(b * b for b in q[j]))
        q[j] = [b / r[j][j] for b in q[j]]
    qty = [sum(a * b for a, b in zip(col, y, strict=True)) for col in q]
    x = [0.0] * n
    for i in reversed(range(n)):
        x[i] = (qty[i] - sum(r[i][k] * x[k] for k in range(i + 1, n))) / r[i][i]
    return x


@cache
def _load_csv(name: str) -> dict[str, np.ndarray]:
    """Columns of a CSV file shipped in ``aafo_bench/data``, by header name."""
    text = (files("aafo_bench") / "data" / name).read_text(encoding="utf-8")
    rows = list(csv.reader(io.StringIO(text)))
    columns = np.array(rows[1:], dtype=float).T
    out = {key: col for key, col in zip(rows[0], columns, strict=True)}
    for col in out.values():
        col.flags.writeable = False
    return out


def _errors(series: FourierSeries, phase, values) -> tuple[float, float]:
    err = series.value(phase) - values
    return float(np.sqrt(np.mean(err**2))), float(np.max(np.abs(err)))


@cache
def _winter_fit(harmonics: int) -> tuple[dict[str, FourierSeries], dict]:
    """The unscaled fits of Winter's angle and moment with ``harmonics`` harmonics, and the
    fit report; computed once per process (the fit is deterministic, and a sweep's points
    in one worker share it). The series are immutable; callers copy the report."""
    res, raw = _load_csv(RESAMPLED_FILE), _load_csv(RAW_FRAMES_FILE)
    pct = res["percent_cycle"]
    if not np.array_equal(pct, np.arange(101.0)):
        raise ValueError(f"{RESAMPLED_FILE} must hold rows for 0..100 % in 1 % steps")
    report: dict = {"harmonics": int(harmonics)}
    series = {}
    for name, column, unit in (
        ("angle", "angle_rad", "rad"),
        ("moment", "moment_nm_per_kg", "nm_per_kg"),
    ):
        y = res[column]
        samples = np.concatenate([[0.5 * (y[0] + y[-1])], y[1:-1]])
        fitted = FourierSeries.fit(pct[:-1] / 100.0, samples, harmonics)
        series[name] = fitted
        rms, peak = _errors(fitted, raw["percent_cycle"] / 100.0, raw[column])
        report[f"{name}_rms_{unit}"], report[f"{name}_max_{unit}"] = rms, peak
        rms, peak = _errors(fitted, pct / 100.0, y)
        report[f"resampled_{name}_rms_{unit}"] = rms
        report[f"resampled_{name}_max_{unit}"] = peak
        report[f"{name}_closure_{unit}"] = float(y[-1] - y[0])
    return series, report


@dataclass(frozen=True)
class GaitReference:
    """Periodic ankle reference over time.

    Attributes:
        period_s: [s] Gait period (stride time).
        angle_series: Ankle angle [rad] over phase, dorsiflexion positive.
        moment_series: Ankle moment [N m/kg] over phase, positive = plantarflexor
            (internal) moment as in Winter.
        report: Fit-error summary, see ``fit_report``.
    """

    period_s: float
    angle_series: FourierSeries
    moment_series: FourierSeries
    report: dict = field(default_factory=dict, compare=False, repr=False)

    def __post_init__(self) -> None:
        if not self.period_s > 0.0:
            raise ValueError(f"period_s must be positive, got {self.period_s}")
        object.__setattr__(self, "_inv_period", 1.0 / float(self.period_s))

    def _phase(self, t):
        return np.mod(np.asarray(t, dtype=float) * self._inv_period, 1.0)

    def angle(self, t) -> np.ndarray:
        """Ankle angle [rad] at time ``t`` [s] (scalar or array)."""
        return self.angle_series.value(self._phase(t))

    def velocity(self, t) -> np.ndarray:
        """Ankle angular velocity [rad/s] at time ``t`` [s]."""
        return self.angle_series.d1(self._phase(t)) * self._inv_period

    def acceleration(self, t) -> np.ndarray:
        """Ankle angular acceleration [rad/s^2] at time ``t`` [s]."""
        return self.angle_series.d2(self._phase(t)) * self._inv_period**2

    def moment_per_kg(self, t) -> np.ndarray:
        """Ankle moment per body mass [N m/kg] at time ``t`` [s], plantarflexor positive."""
        return self.moment_series.value(self._phase(t))

    @classmethod
    def winter(
        cls,
        period_s: float = PAPER_GAIT_PERIOD_S,
        harmonics: int = 10,
        angle_range_rad: float | None = None,
        peak_moment_nm_per_kg: float | None = None,
    ) -> GaitReference:
        """Fit Winter's stride (the 1 % resampled file) with ``harmonics`` harmonics.

        The 100 % row is the next heel contact, not a copy of the 0 % row (Winter: -0.4 deg
        at 0 %, -1.8 deg at 100 %), so the two are averaged into one phase-0 sample.

        Args:
            period_s: [s] Gait period; the data is time-normalised, so any period works.
            harmonics: Number of harmonics in both series.
            angle_range_rad: [rad] If given, scale the angle series about zero (the
                anatomical neutral) so its max - min over a cycle equals this (paper: 0.57).
            peak_moment_nm_per_kg: [N m/kg] If given, scale the moment series so its
                maximum over a cycle equals this (paper: 1.35).

        Returns:
            The reference; ``fit_report()`` gives the fit error and the scales applied.
        """
        series, report = _winter_fit(int(harmonics))
        report = dict(report)
        scale_angle = scale_moment = 1.0
        if angle_range_rad is not None:
            lo, hi = series["angle"].extrema()
            scale_angle = float(angle_range_rad) / (hi - lo)
        if peak_moment_nm_per_kg is not None:
            peak = series["moment"].extrema()[1]
            if not peak > 0.0:
                raise ValueError("the fitted moment has no positive peak to scale")
            scale_moment = float(peak_moment_nm_per_kg) / peak
        report["scale_angle"], report["scale_moment"] = scale_angle, scale_moment
        return cls(
            period_s=float(period_s),
            angle_series=series["angle"].scaled(scale_angle),
            moment_series=series["moment"].scaled(scale_moment),
            report=report,
        )

    def fit_report(self) -> dict:
        """Fit error of the unscaled fit against Winter's data, and the scales applied.

        Returns:
            A copy of the report: ``angle_rms_rad``, ``angle_max_rad``,
            ``moment_rms_nm_per_kg``, ``moment_max_nm_per_kg`` against the 70 raw frames
            (phase = percent_cycle / 100); the same keys prefixed ``resampled_`` against
            the 101 rows of the 1 % file; ``harmonics``; ``scale_angle``, ``scale_moment``;
            ``angle_closure_rad``, ``moment_closure_nm_per_kg`` (100 % row minus 0 % row).
            Empty for a reference not built by ``winter``.
        """
        return dict(self.report)
