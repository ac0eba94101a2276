"""The scheduled, multi-rate co-simulation loop, for any registered plant and controller.

The plant (``plants.base.Plant``), the controller and the observer are found in the
registries by their ``kind``; the loop knows none of them by name. Functions of time (the
reference, its preview, the disturbance) are evaluated vectorised before the loop.
Between two of Python's event ticks the loop advances the physics in one call
(``mj_step(m, d, nstep=k)``), or hands the ticks in between to the plant's compiled
stretch (``plant.loop_backend: numba``), which repeats the arithmetic below in the same
order; this Python loop stays the reference. Where the kernels cannot load, the loop
falls back to Python with a warning: the results are the same.

Order at a tick where several events fall: read the sensors; advance the observer with
the mean actuator torque it saw over its last period; run the controller; write the
actuator torque ``u - u_d``; refresh the disturbance (zero-order hold at
``metrics.disturbance_hz``); record a sample.
"""

from __future__ import annotations

import math
import time

import mujoco
import numpy as np

from aafo_bench import registry, signals
from aafo_bench.contract import Observation
from aafo_bench.loop.build import gait_of, make_plant, nominal_params, one_blas_thread
from aafo_bench.loop.extras import Extras
from aafo_bench.loop.failure import UNSTABLE, RunFailure, WarningWatch
from aafo_bench.loop.guards import (
    bad_value,
    failed_tick,
    failed_to_start,
    read_diagnostics,
    sync_in,
)
from aafo_bench.loop.schedule import Schedule
from aafo_bench.loop.stack import PluginError, Stack, build_stack, guard, reference_on, reset
from aafo_bench.native import stretch as compiled
from aafo_bench.results import RunResult, scoring_window
from aafo_bench.scenario.disturbances import make_disturbance
from aafo_bench.scenario.models import Scenario
from aafo_bench.scenario.reference import make_reference

__all__ = ["gait_of", "make_plant", "nominal_params", "one_blas_thread", "run"]


def run(sc: Scenario, progress=None) -> RunResult:
    """Run one scenario (with BLAS limited to one thread, restored afterwards).

    Args:
        sc: a validated scenario.
        progress: optional ``callable(fraction)``, called at most about 20 times over the
            run, at ticks where Python runs (with the compiled loop, controller and frame
            ticks: a short run may see fewer calls).

    Returns:
        The sampled signals and per-call timings. A run that fails (the simulation
        diverged, or a plug-in raised or returned a non-finite value) returns what it
        recorded up to the failure, with ``status``, ``failed_at_s`` and ``message`` set.
    """
    with one_blas_thread():
        return _run(sc, progress)


def _schedule(
    sc: Scenario, plant, stack: Stack, ex: Extras | None, compiled: bool = True
) -> Schedule:
    """The loop's schedule; ``compiled=False``: every event in Python (no kernels here)."""
    compiled_events: tuple[str, ...] = ()
    if compiled and sc.plant.loop_backend == "numba":
        compiled_events = tuple(plant.compiled_events)
        observer = stack.observer
        if observer is None or not hasattr(observer, "kernel_params") or ex is not None:
            compiled_events = tuple(e for e in compiled_events if e != "observer")
    return Schedule.build(
        sc,
        stack.observer is not None,
        plant.uses_disturbance_ticks,
        compiled_events,
        ex.periods if ex is not None else (),
    )


def _run(sc: Scenario, progress) -> RunResult:
    gait = gait_of(sc)
    ref = make_reference(sc.reference, gait)
    disturbance = make_disturbance(sc.disturbance, gait)
    plant = make_plant(sc, gait, ref, disturbance)
    model, data = plant.model, plant.data
    try:
        stack = build_stack(sc)
    except PluginError as failure:  # a plug-in that cannot be built: nothing ran
        return failed_to_start(sc, failure, model)
    controller, observer = stack.controller, stack.observer
    kind, obs_kind = stack.kind, stack.observer_kind
    ex = Extras.build(sc, disturbance, sc.plant.timestep_s)  # None: the paper's loop
    sched = _schedule(sc, plant, stack, ex)
    rng = np.random.default_rng(sc.seed)
    noise = sc.sensors.angle_noise_rad

    dt, n_total = sched.dt, sched.n_total
    p_ctl, p_obs, p_dist, p_smp, p_frm = (
        sched.p_ctl, sched.p_obs, sched.p_dist, sched.p_smp, sched.p_frm
    )  # fmt: skip
    p_apply = sched.p_apply
    p_out = sched.p_out

    wall0 = time.perf_counter()
    # Everything that is a known function of time is evaluated once, vectorised.
    n_smp = sched.count(p_smp)
    ref_smp = np.asarray(ref.angle(np.arange(n_smp) * (p_smp * dt)), dtype=float)
    th0 = float(ref_smp[0])
    om0 = float(np.asarray(ref.velocity(np.zeros(1)))[0])
    plant.reset(th0, om0)
    watch = WarningWatch(data)
    try:
        reset(stack, sc, th0, om0)
    except PluginError as failure:
        return failed_to_start(sc, failure, model)
    lead = ex.delay_s if ex is not None else 0.0  # what is commanded now acts this later
    ref_ctl, refv_ctl, preview = reference_on(ref, sched.times(p_ctl), stack.preview_s)
    ref_ahead, refv_ahead = ref_ctl, refv_ctl
    if lead > 0.0:
        ref_ahead, refv_ahead, preview = reference_on(
            ref, sched.times(p_ctl) + lead, stack.preview_s
        )
    plant.prepare(sched.times(p_dist), sched.times(p_apply) + lead, p_apply)
    if ex is not None:
        ex.reset(th0, om0)

    diag_names, obs_names = stack.diagnostics, stack.observer_diagnostics
    diag_keys = tuple(signals.diagnostic(kind, n) for n in diag_names)
    obs_keys = tuple(signals.diagnostic(obs_kind, n) for n in obs_names)
    keys = signals.COMMON + diag_keys + obs_keys + tuple(plant.signals)
    buf = np.zeros((len(keys), n_smp))  # one row per signal
    rec = {k: buf[i] for i, k in enumerate(keys)}
    rec["t"][:] = np.arange(n_smp) * p_smp * dt  # tick * dt at every sample tick
    rec["ref"][:] = ref_smp
    diag_rows = [rec[k] for k in diag_keys]
    obs_rows = [rec[k] for k in obs_keys]
    held = [0.0] * len(diag_names)
    t_ctl: list[int] = []
    t_ctl_at: list[float] = []
    t_obs: list[int] = []
    t_obs_at: list[float] = []
    n_frm = sched.count(p_frm)
    frm_t = np.zeros(n_frm)
    frm_pos = np.zeros((n_frm, model.nbody, 3))
    frm_quat = np.zeros((n_frm, model.nbody, 4))
    i_frm = 0

    u = u_d = u_d_new = tau_a = 0.0
    tau_sum = 0.0  # integral of tau_a over the current observer period [N m * ticks]
    i_smp = 0
    next_progress = 0.0
    perf = time.perf_counter_ns
    measure, apply, disturb, step = plant.measure, plant.apply, plant.disturb, plant.step
    observe, disturbance_torque, sample = plant.observe, plant.disturbance_torque, plant.sample
    r_angle, r_velocity, r_u, r_u_d, r_tau_a, r_tau_dist = (
        rec[k] for k in ("angle", "velocity", "u", "u_d", "tau_a", "tau_dist")
    )
    new_observation = tuple.__new__  # Observation(...) without its Python-level __new__
    ctl_step = controller.step
    obs_update = observer.update if observer is not None else None
    diagnostics = getattr(controller, "diagnostics", None) if diag_names else None
    empty = np.zeros(0)
    isfinite = math.isfinite
    realtime = sc.controller.realtime
    tick = 0
    # Sensor noise is drawn once per measurement tick (the observer/controller grid), so
    # neither the recording rates nor anything else changes what the controllers see.
    noise_draws = (
        (noise * rng.standard_normal(sched.count(p_apply))).tolist() if noise > 0.0 else None
    )
    angle = velocity = 0.0
    stretch = None
    if sched.inner:
        spec = compiled.StretchSpec(
            periods=(p_obs, p_apply, p_dist, p_smp, p_out),
            observer_params=observer.kernel_params if "observer" in sched.inner else None,
            noise=np.asarray(noise_draws if noise_draws is not None else [], dtype=float),
            buf=buf,
            keys=keys,
            held_keys=diag_keys,
            observer_keys=obs_keys,
            warnings=watch.counts,
            unstable=UNSTABLE,
        )
        stretch = compiled.build(plant, spec)
        if stretch is None:  # no kernels here: the plain loop, with its own schedule
            sched = _schedule(sc, plant, stack, ex, compiled=False)
    failure = None
    pace0 = time.perf_counter()  # the wall clock at tick 0, for realtime pacing
    try:
        while True:
            t = tick * dt
            at_ctl = tick % p_ctl == 0
            at_obs = p_obs > 0 and tick % p_obs == 0
            if at_ctl or at_obs:  # the controllers' grid: read the sensors
                angle, velocity = measure(t)
                if noise_draws is not None:
                    angle += noise_draws[tick // p_apply]
            if at_obs and tick > 0:
                acting = tau_sum / p_obs if ex is None else ex.acting_mean(tick, p_obs, tau_sum)
                t0 = perf()
                try:
                    u_d_new = obs_update(angle, acting)
                except Exception as exc:
                    raise guard(f"observer {obs_kind!r} update", sc, t, exc) from None
                t_obs.append(perf() - t0)
                try:
                    finite = isfinite(u_d_new)
                except TypeError:
                    finite = False
                if not finite:
                    raise bad_value(f"observer {obs_kind!r}: update", u_d_new, sc, t)
                t_obs_at.append(t)
                tau_sum = 0.0
                at_out = tick % p_out == 0
                if at_out:  # the estimate reaches the actuator (at eso.output_hz)
                    u_d = u_d_new if ex is None else ex.assist(u_d_new)
            else:
                at_out = False
            if ex is not None and ex.stride_ticks and tick % ex.stride_ticks == 0 and tick:
                ex.on_stride(tick, rec, i_smp, plant, p_dist)  # adapt once per stride
                if observer is not None:  # the new share applies from now on
                    u_d, at_out = ex.assist(u_d_new), True
            if at_ctl:
                k = tick // p_ctl
                if observer is not None:
                    est_angle, est_velocity = observer.estimate
                else:
                    est_angle, est_velocity = angle, velocity
                if ex is None:
                    obs = new_observation(Observation, (
                        t, angle, velocity, ref_ctl[k], refv_ctl[k], u_d, est_angle, est_velocity,
                        preview[k] if preview is not None else empty,
                        0.0, est_angle, est_velocity, ref_ctl[k], refv_ctl[k], 1.0,
                    ))  # fmt: skip
                else:
                    pred_angle, pred_velocity = ex.predict(t, est_angle, est_velocity)
                    obs = new_observation(Observation, (
                        t, angle, velocity, ref_ctl[k], refv_ctl[k], u_d, est_angle, est_velocity,
                        preview[k] if preview is not None else empty, lead, pred_angle,
                        pred_velocity, ref_ahead[k], refv_ahead[k], ex.share,
                    ))  # fmt: skip
                if realtime:  # simulated time paced to the wall clock
                    ahead = pace0 + t - time.perf_counter()
                    if ahead > 0.0:
                        time.sleep(ahead)
                t0 = perf()
                try:
                    u = ctl_step(obs)
                except Exception as exc:
                    raise guard(f"controller {kind!r} step", sc, t, exc) from None
                t_ctl.append(perf() - t0)
                t_ctl_at.append(t)
                try:
                    finite = isfinite(u)
                except TypeError:
                    finite = False
                if not finite:
                    raise bad_value(f"controller {kind!r}: step", u, sc, t)
                if ex is not None:
                    ex.issued(t, u)
                if diagnostics is not None:
                    held = read_diagnostics(diagnostics, diag_names, f"controller {kind!r}", sc, t)
                    if stretch is not None:
                        stretch.held[:] = held
            if at_ctl or at_out:  # a new actuator torque
                tau_a = u - u_d
                if not isfinite(tau_a):
                    raise RunFailure(
                        "diverged", t, f"scenario {sc.name} diverged at t = {t:.6g} s: the "
                        f"actuator torque u - u_d = {u!r} - {u_d!r} is not finite",
                    )  # fmt: skip
                if ex is None:
                    apply(tau_a, angle, tick)
                else:  # the pose at the predicted angle; the torque kept for the observer
                    apply(tau_a, ex.pose(angle), tick)
                    ex.applied(tick, tau_a)
            if tick % p_dist == 0:
                disturb(tick // p_dist)
            if tick % p_smp == 0:
                r_angle[i_smp] = observe()  # the sensor, without noise or side effects
                r_velocity[i_smp] = velocity
                r_u[i_smp] = u
                r_u_d[i_smp] = u_d
                r_tau_a[i_smp] = tau_a
                r_tau_dist[i_smp] = disturbance_torque()
                if diag_rows:
                    for row, value in zip(diag_rows, held, strict=True):
                        row[i_smp] = value
                if obs_rows:
                    values = read_diagnostics(
                        observer.diagnostics, obs_names, f"observer {obs_kind!r}", sc, t
                    )
                    for row, value in zip(obs_rows, values, strict=True):
                        row[i_smp] = value
                sample(rec, i_smp)
                i_smp += 1
            if progress is not None and t >= next_progress:
                progress(t / sc.duration_s)
                next_progress += sc.duration_s / 20.0
            if tick % p_frm == 0:
                mujoco.mj_kinematics(model, data)
                frm_t[i_frm] = t
                frm_pos[i_frm] = data.xpos
                frm_quat[i_frm] = data.xquat
                i_frm += 1
            if tick >= n_total:
                break
            k = sched.next_stop(tick)
            if stretch is not None:
                sync_in(stretch, observer, obs_names)
                tick, i_smp, u_d, tau_a, tau_sum, angle, velocity = stretch(
                    tick, tick + k, i_smp, u, u_d, tau_a, tau_sum, angle, velocity
                )
                if stretch.runs_observer:
                    observer.state = stretch.z
                if stretch.failed:
                    raise watch.failure(tick * dt, sc.name)
                continue
            step(k)
            if watch.tripped():
                raise watch.failure(failed_tick(watch, data, tick, k, dt) * dt, sc.name)
            if p_obs:
                tau_sum += tau_a * k
            tick += k
    except RunFailure as exc:
        failure = exc
    wall = time.perf_counter() - wall0
    samples = {k: v[:i_smp] for k, v in rec.items()}
    timing_ns = {kind: np.asarray(t_ctl, dtype=np.int64)}
    timing_t = {kind: np.asarray(t_ctl_at, dtype=float)}
    rates = {kind: sc.controller.rate_hz}
    if observer is not None:
        timing_ns[obs_kind] = np.asarray(t_obs, dtype=np.int64)
        timing_t[obs_kind] = np.asarray(t_obs_at, dtype=float)
        rates[obs_kind] = sc.eso.rate_hz
    summary = getattr(controller, "summary", None)
    window = scoring_window(samples["t"], sc.metrics.settle_s)
    extra_metrics = ex.finish(samples, plant, window) if ex is not None else {}
    return RunResult(
        status="ok" if failure is None else failure.status,
        failed_at_s=None if failure is None else failure.t_s,
        message="" if failure is None else failure.message,
        scenario=sc,
        samples=samples,
        timing_ns=timing_ns,
        timing_t=timing_t,
        rates_hz=rates,
        wall_time_s=wall,
        summaries={kind: summary()} if summary is not None else {},
        plant_metrics=plant.metrics(samples, window) if window.any() else {},
        extra_metrics=extra_metrics,
        components={
            **stack.components(),
            "plant": registry.PLANTS.get(sc.plant.kind).describe(),
        },
        model=model,
        frames={"t": frm_t[:i_frm], "xpos": frm_pos[:i_frm], "xquat": frm_quat[:i_frm]},
    )
