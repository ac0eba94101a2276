"""The scheduled, multi-rate co-simulation loop for the 1-DOF plant (Table 1).

Every rate is a whole number of physics steps (checked when the scenario is validated).
Between two events the loop calls ``mj_step(m, d, nstep=k)``, so Python runs only at
controller, observer, disturbance and sample ticks, never per physics step.

Order at a tick where several events fall: read the sensors; advance the ESO with the
mean actuator torque it saw over its last period; run the controller; write the actuator
torque ``u - u_d``; refresh the disturbance (zero-order hold at ``metrics.disturbance_hz``);
record a sample.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import mujoco
import numpy as np

from aafo_bench.controllers_factory import Controllers, build_controllers
from aafo_bench.disturbances import make_disturbance
from aafo_bench.gait import GaitReference
from aafo_bench.params import AnkleParams, true_ankle
from aafo_bench.plant import (
    ACT_DISTURBANCE,
    ACT_TORQUE,
    ankle_model,
)
from aafo_bench.reference import make_reference
from aafo_bench.scenario import Scenario

SIGNALS = (
    "t",
    "ref",
    "angle",
    "velocity",
    "u",
    "u_d",
    "tau_a",
    "tau_dist",
    "mpc_cost",
    "mpc_iterations",
)


@dataclass
class RunResult:
    """What a run produced.

    Attributes:
        scenario: the scenario that ran.
        samples: signal name -> array at ``metrics.sample_hz`` (see ``SIGNALS``).
        timing_ns: controller part ("mpc", "eso", "pd") -> per-call wall times [ns].
        wall_time_s: wall time of the loop [s].
        mpc_initial_costs / mpc_costs: per solve, for the solver's own checks.
        model: the compiled MuJoCo model that ran.
        frames: body poses for 3D playback at ``metrics.frame_hz``: ``t`` (k,),
            ``xpos`` (k, nbody, 3) [m] and ``xquat`` (k, nbody, 4) (w, x, y, z).
    """

    scenario: Scenario
    samples: dict[str, np.ndarray]
    timing_ns: dict[str, np.ndarray]
    wall_time_s: float
    mpc_initial_costs: np.ndarray = field(default_factory=lambda: np.empty(0))
    mpc_costs: np.ndarray = field(default_factory=lambda: np.empty(0))
    model: mujoco.MjModel | None = None
    frames: dict[str, np.ndarray] = field(default_factory=dict)


def nominal_params(sc: Scenario) -> AnkleParams:
    """The controllers' (nominal) J, B, K from the scenario."""
    p = sc.plant
    return AnkleParams(p.inertia_kg_m2, p.damping_nms_per_rad, p.stiffness_nm_per_rad)


def gait_of(sc: Scenario) -> GaitReference:
    """The stride shared by the reference and the gait disturbance."""
    g = sc.gait
    return GaitReference.winter(
        period_s=g.period_s,
        harmonics=g.harmonics,
        angle_range_rad=g.angle_range_rad,
        peak_moment_nm_per_kg=g.peak_moment_nm_per_kg,
    )


def run(sc: Scenario, progress=None) -> RunResult:
    """Run one scenario on the 1-DOF MuJoCo plant.

    Args:
        sc: a validated scenario.
        progress: optional ``callable(fraction)`` called about 20 times over the run.

    Returns:
        The sampled signals and per-call controller timings.
    """
    nominal = nominal_params(sc)
    model = ankle_model(true_ankle(sc.plant.variant, nominal), sc.plant.timestep_s)
    data = mujoco.MjData(model)
    gait = gait_of(sc)
    ref = make_reference(sc.reference, gait)
    dist = make_disturbance(sc.disturbance, gait)
    ctl: Controllers = build_controllers(sc, nominal)
    rng = np.random.default_rng(sc.seed)
    noise = sc.sensors.angle_noise_rad

    dt = sc.plant.timestep_s
    n_total = round(sc.duration_s / dt)
    p_ctl = sc.ticks(sc.controller.rate_hz)
    p_eso = sc.ticks(sc.eso.rate_hz) if ctl.eso is not None else 0
    p_dist = sc.ticks(sc.metrics.disturbance_hz)
    p_smp = sc.ticks(sc.metrics.sample_hz)
    p_frm = sc.ticks(sc.metrics.frame_hz)
    periods = [p for p in (p_ctl, p_eso, p_dist, p_smp, p_frm) if p > 0]

    # Named views, cached out of the loop.
    ctrl_torque = data.actuator(ACT_TORQUE).ctrl
    ctrl_dist = data.actuator(ACT_DISTURBANCE).ctrl
    qpos = data.joint("ankle").qpos
    qvel = data.joint("ankle").qvel

    th0 = float(ref.angle(0.0))
    om0 = float(ref.velocity(0.0))
    qpos[0], qvel[0] = th0, om0
    mujoco.mj_forward(model, data)
    ctl.reset(th0, om0)

    n_smp = n_total // p_smp + 1
    rec = {k: np.zeros(n_smp) for k in SIGNALS}
    timing: dict[str, list[int]] = {k: [] for k in ctl.parts}
    mpc_c0: list[float] = []
    mpc_c: list[float] = []
    n_frm = n_total // p_frm + 1
    frm_t = np.zeros(n_frm)
    frm_pos = np.zeros((n_frm, model.nbody, 3))
    frm_quat = np.zeros((n_frm, model.nbody, 4))
    i_frm = 0

    u = u_d = tau_a = 0.0
    tau_sum = 0.0  # integral of tau_a over the current ESO period [N m * ticks]
    i_smp = 0
    next_progress = 0.0
    perf = time.perf_counter_ns
    wall0 = time.perf_counter()
    tick = 0
    while True:
        t = tick * dt
        angle = float(qpos[0])
        if noise > 0.0:
            angle += noise * float(rng.standard_normal())
        velocity = float(qvel[0])
        if p_eso and tick % p_eso == 0 and tick > 0:
            t0 = perf()
            u_d = ctl.eso.update(angle, tau_sum / p_eso)
            timing["eso"].append(perf() - t0)
            tau_sum = 0.0
        if tick % p_ctl == 0:
            u = ctl.step(t, angle, velocity, ref, timing)
            if ctl.mpc is not None:
                mpc_c0.append(ctl.mpc.last.initial_cost)
                mpc_c.append(ctl.mpc.last.cost)
            tau_a = u - u_d
            ctrl_torque[0] = tau_a
        elif p_eso and tick % p_eso == 0:
            tau_a = u - u_d
            ctrl_torque[0] = tau_a
        if tick % p_dist == 0:
            ctrl_dist[0] = dist(t)
        if tick % p_smp == 0:
            r = rec
            r["t"][i_smp] = t
            r["ref"][i_smp] = ref.angle(t)
            r["angle"][i_smp] = angle
            r["velocity"][i_smp] = velocity
            r["u"][i_smp] = u
            r["u_d"][i_smp] = u_d
            r["tau_a"][i_smp] = tau_a
            r["tau_dist"][i_smp] = ctrl_dist[0]
            if ctl.mpc is not None and ctl.mpc.last is not None:
                r["mpc_cost"][i_smp] = ctl.mpc.last.cost
                r["mpc_iterations"][i_smp] = ctl.mpc.last.iterations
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
        k = min(p - tick % p for p in periods)
        k = min(k, n_total - tick)
        mujoco.mj_step(model, data, nstep=k)
        tau_sum += tau_a * k
        tick += k
    wall = time.perf_counter() - wall0
    samples = {k: v[:i_smp] for k, v in rec.items()}
    return RunResult(
        scenario=sc,
        samples=samples,
        timing_ns={k: np.asarray(v, dtype=np.int64) for k, v in timing.items()},
        wall_time_s=wall,
        mpc_initial_costs=np.asarray(mpc_c0),
        mpc_costs=np.asarray(mpc_c),
        model=model,
        frames={"t": frm_t[:i_frm], "xpos": frm_pos[:i_frm], "xquat": frm_quat[:i_frm]},
    )
