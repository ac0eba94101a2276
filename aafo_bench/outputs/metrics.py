"""Scores of a run: tracking error, torque, per-call controller timing, step response."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from aafo_bench import __version__
from aafo_bench.results import RunResult, scoring_window


def summary(values: np.ndarray) -> dict[str, float]:
    """``mean``, ``std``, ``max`` and ``calls`` of per-call values (zeros when there are none)."""
    v = np.asarray(values, dtype=float)
    if v.size == 0:
        return {"mean": 0.0, "std": 0.0, "max": 0.0, "calls": 0}
    return {"mean": float(v.mean()), "std": float(v.std()), "max": float(v.max()), "calls": v.size}


def timing_stats(ns: np.ndarray, budget_us: float) -> dict[str, float]:
    """Per-call times in microseconds, against the part's real-time budget.

    Args:
        ns: per-call wall times [ns].
        budget_us: the part's period, the time it has on a device before its next call [us].

    Returns:
        ``mean``, ``std``, ``max`` [us], ``calls``, ``budget_us`` and ``over_budget`` (the
        calls that took longer than their period).
    """
    us = np.asarray(ns, dtype=float) / 1e3
    over = int(np.sum(us > budget_us))
    return {**summary(us), "budget_us": float(budget_us), "over_budget": over}


def settling_time(t: np.ndarray, y: np.ndarray, t_step: float, band: float) -> float:
    """Time after ``t_step`` from which ``y`` stays within ``band`` of its final value [s].

    Args:
        t: sample times [s].
        y: response [rad].
        t_step: time of the step [s].
        band: half-width of the settling band [rad] (2 % of the step in the tests).

    Returns:
        The settling time [s], or ``inf`` if the response never settles.
    """
    final = y[-1]
    outside = np.flatnonzero(np.abs(y - final) > band)
    if outside.size == 0:
        return 0.0
    last = outside[-1]
    if last + 1 >= t.size:
        return float("inf")
    return float(t[last + 1] - t_step)


def _crossing(t: np.ndarray, x: np.ndarray, level: float) -> float | None:
    """The first time ``x`` reaches ``level`` (linear between samples), or None."""
    above = np.flatnonzero(x >= level)
    if above.size == 0:
        return None
    i = int(above[0])
    if i == 0:
        return float(t[0])
    x0, x1 = x[i - 1], x[i]
    return float(t[i - 1] + (level - x0) / (x1 - x0) * (t[i] - t[i - 1]))


def step_response(t: np.ndarray, y: np.ndarray, t_step: float, amplitude: float) -> dict:
    """Rise time, 2 % settling time and overshoot of a step response (as MATLAB's stepinfo).

    Args:
        t, y: sample times [s] and the response [rad].
        t_step: time of the step [s].
        amplitude: the step's height [rad]; the settling band is 2 % of it.

    Returns:
        ``rise_time_s`` (10 % to 90 % of the change from the value at the step to the final
        value, linear between samples), ``settling_time_s`` (from the step until the
        response stays within the band about its final value, and None unless it then
        stays there for at least the last tenth of the run after the step: a run cut
        short has not shown that it settles) and ``overshoot_rad`` (the
        largest excursion past the final value, in the step's direction; 0 when none). A
        time that does not exist (no rise, never settled) is None.
    """
    after = t >= t_step - 1e-12
    before = np.flatnonzero(~after)
    y0 = float(y[before[-1]]) if before.size else float(y[0])
    final = float(y[-1])
    change = final - y0
    out: dict[str, float | None] = {"rise_time_s": None, "settling_time_s": None}
    if change != 0.0:
        progress = (y[after] - y0) / change
        t10 = _crossing(t[after], progress, 0.1)
        t90 = _crossing(t[after], progress, 0.9)
        if t10 is not None and t90 is not None:
            out["rise_time_s"] = t90 - t10
    settle = settling_time(t, y, t_step, 0.02 * abs(amplitude))
    # Settled only if the run then stays in the band for its last tenth after the step: a
    # run cut short has not shown that it settled.
    span = float(t[-1]) - t_step
    if np.isfinite(settle) and span - settle >= 0.1 * span:
        out["settling_time_s"] = settle
    direction = 1.0 if amplitude >= 0 else -1.0
    excess = direction * (y[after] - final)
    out["overshoot_rad"] = float(max(0.0, float(np.max(excess)))) if excess.size else 0.0
    return out


def _finite(value: Any) -> Any:
    """``value`` with every non-finite float replaced by None: strict JSON, always."""
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, dict):
        return {k: _finite(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_finite(v) for v in value]
    return value


def _stat(fn, values: np.ndarray) -> float | None:
    """``fn`` of the values, or None when there are none (a run that failed early)."""
    return float(fn(values)) if values.size else None


def compute_metrics(result: RunResult) -> dict[str, Any]:
    """The metrics.json content of a run (strict JSON: null for what has no finite value).

    The tracking scores (``rmse_rad``, ``max_abs_error_rad``, the torques) cover the scoring
    window ``rmse_window_s`` = [``metrics.settle_s``, ``duration_s``];
    ``max_abs_error_whole_run_rad`` is the largest error over every sample, the start
    included. A failed run (``status`` "diverged" or "error") is scored on what it recorded
    before the failure, which ``failed_at_s`` and ``message`` describe.
    """
    with np.errstate(over="ignore", invalid="ignore"):  # an overflow is reported, below
        return _compute(result)


def _compute(result: RunResult) -> dict[str, Any]:
    sc = result.scenario
    s = result.samples
    window = scoring_window(s["t"], sc.metrics.settle_s)
    whole = s["ref"] - s["angle"]
    err = whole[window]
    tau = s["tau_a"][window]
    out: dict[str, Any] = {
        "scenario": sc.name,
        "status": result.status,
        "failed_at_s": result.failed_at_s,
        "message": result.message,
        "controller": sc.controller_label,
        "disturbance": sc.disturbance_label,
        "plant": sc.plant.kind,
        "plant_variant": sc.plant.variant,
        "seed": sc.seed,
        "rmse_rad": _stat(lambda e: np.sqrt(np.mean(e * e)), err),
        "max_abs_error_rad": _stat(lambda e: np.max(np.abs(e)), err),  # the window's
        "max_abs_error_whole_run_rad": _stat(lambda e: np.max(np.abs(e)), whole),
        "rmse_window_s": [float(sc.metrics.settle_s), float(sc.duration_s)],
        "mean_abs_torque_nm": _stat(lambda x: np.mean(np.abs(x)), tau),
        "peak_torque_nm": _stat(lambda x: np.max(np.abs(x)), tau),
        "sim_time_s": float(sc.duration_s),
        "wall_time_s": float(result.wall_time_s),
        "realtime_factor": float(sc.duration_s / max(result.wall_time_s, 1e-12)),
        "timing_us": {
            part: timing_stats(ns, 1e6 / result.rates_hz[part])
            for part, ns in result.timing_ns.items()
        },
        "aafo_bench_version": __version__,
        **result.plant_metrics,
        **result.extra_metrics,
    }
    ref = sc.reference
    if ref.kind == "step" and s["t"].size:
        out.update(step_response(s["t"], s["angle"], ref.time_s, ref.amplitude_rad))
    for kind, summary in result.summaries.items():
        if summary:
            out[kind] = summary
    out["components"] = result.components
    return _finite(_overflowed(out, [*SCORES, *result.plant_metrics], sc.duration_s))


# The tracking scores every run has; with the plant's own (current, spring torque), a run
# is only a success when each of them has a value.
SCORES = (
    "rmse_rad",
    "max_abs_error_rad",
    "max_abs_error_whole_run_rad",
    "mean_abs_torque_nm",
    "peak_torque_nm",
)


def _overflowed(out: dict[str, Any], keys: list[str], end_s: float) -> dict[str, Any]:
    """A run whose scores overflow (finite samples too large to square) failed: exit 1."""
    bad = [k for k in keys if isinstance(out.get(k), float) and not math.isfinite(out[k])]
    if bad and out["status"] == "ok":
        out["status"], out["failed_at_s"] = "error", float(end_s)
        out["message"] = (
            f"{', '.join(bad)} {'has' if len(bad) == 1 else 'have'} no finite value: the "
            "samples are finite but too large to score (an overflow); metrics.json holds null"
        )
    return out
