"""The loop's checks and small conversions, kept out of its hot function."""

from __future__ import annotations

import numpy as np

from aafo_bench import signals
from aafo_bench.loop.failure import WarningWatch
from aafo_bench.loop.stack import PluginError
from aafo_bench.results import RunResult
from aafo_bench.scenario.models import Scenario
from aafo_bench.text import short


def failed_tick(watch: WarningWatch, data, tick: int, k: int, dt: float) -> int:
    """The physics step at which MuJoCo found the state bad, within the last ``k`` steps.

    MuJoCo resets a bad state (time included) and goes on stepping, so the steps since the
    reset are ``data.time / dt``. A bad control it only zeroes: that came from the torque
    the loop applied at ``tick``.
    """
    if not watch.reset_happened():
        return tick
    since = min(max(round(data.time / dt), 1), k)
    return tick + k - since


def failed_to_start(sc: Scenario, failure: PluginError, model) -> RunResult:
    """A run whose controller or observer could not be built or reset: no samples."""
    empty = {k: np.zeros(0) for k in signals.COMMON}
    return RunResult(
        scenario=sc,
        samples=empty,
        timing_ns={},
        wall_time_s=0.0,
        status=failure.status,
        failed_at_s=failure.t_s,
        message=failure.message,
        model=model,
    )


def bad_value(what: str, value, sc: Scenario, t: float) -> PluginError:
    return PluginError(
        f"{what} returned {short(value)} at t = {t:.6g} s in scenario {sc.name}: "
        "expected a finite number [N m]",
        t,
    )


def read_diagnostics(diagnostics, names, what: str, sc: Scenario, t: float) -> list[float]:
    """The diagnostics' values in the order of their names, as floats."""
    try:
        return [float(diagnostics[n]) for n in names]
    except (KeyError, TypeError, ValueError) as exc:
        raise PluginError(
            f"{what}: diagnostics {short(dict(diagnostics))} at t = {t:.6g} s in scenario "
            f"{sc.name} do not hold a number for each of {', '.join(names)} ({exc!r})",
            t,
        ) from None


def sync_in(stretch, observer, obs_names) -> None:
    """Before a compiled stretch: the observer's state (or its held diagnostics) into it."""
    if observer is None:
        return
    if stretch.runs_observer:
        z = observer.state
        stretch.z[0], stretch.z[1], stretch.z[2] = z[0], z[1], z[2]
    elif obs_names:
        diag = observer.diagnostics
        stretch.z[: len(obs_names)] = [diag[n] for n in obs_names]
