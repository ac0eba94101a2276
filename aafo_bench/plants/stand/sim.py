"""The test stand behind the loop's plant interface (``plants.base.Plant``).

The controllers' ankle torque goes the device's way: the DN-SEA command turns it into a
motor position setpoint (``controllers.dnsea``), MuJoCo's dcmotor delays that setpoint by
the activation delay and tracks it with its on-board position PD every physics step, and
the crank drives the foot bed through link b's staged spring and the four-bar closed by
an equality constraint. The controllers see quantised encoder angles. Every number comes
from the scenario's stand section (``StandPlantConfig``); the springs' signals are the
stand's own, ``spring_<name>_nm`` for each spring it has.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np

from aafo_bench.plants.base import PlantInputs, register_plant
from aafo_bench.plants.stand.config import StandPlantConfig
from aafo_bench.plants.stand.model import (
    ANKLE,
    FOOT_TORQUE_ACT,
    LINK_B_SPRING,
    MOTOR_ACT,
    GearFriction,
    assemble,
    spring_sites,
    spring_tendon,
    stand_spec,
)
from aafo_bench.signals import Signal
from aafo_bench.signals import register as register_signals
from controllers.dnsea import DnSeaPositionCommand, StagedSpring


@register_plant("stand", StandPlantConfig)
class StandSim:
    """The stand, its encoders and its DN-SEA torque path.

    Args:
        config: the stand's settings.
        inputs: the foot bed's true J, B, K (``inputs.true``) and the reference, for the
            DN-SEA command's kinematics when ``sea_kinematics_angle`` is "reference".
    """

    # The stand's signals are these, with ``spring_<name>_nm`` for each spring it has in
    # between (``self.signals``; ``StandPlantConfig.spring_signals`` registers them).
    motor_signals = register_signals(
        Signal("true_angle_rad", "rad", "angle/true", "true, unquantized [rad]"),
        Signal("motor_command_rad", "rad", "motor/command", "motor position command [rad]"),
        Signal("motor_angle_rad", "rad", "motor/angle", "motor angle [rad]"),
        Signal("motor_current_a", "A", "motor/current", "motor current [A]"),
        Signal("motor_torque_nm", "N m", "motor/torque", "motor torque [N m]"),
    )
    sea_signals = register_signals(
        Signal("link_b_deflection_m", "m", "sea/link_b_deflection", "link b deflection [m]"),
        Signal("closure_error_m", "m", "model/closure_error", "four-bar closure error [m]"),
    )

    uses_disturbance_ticks = False  # MuJoCo applies the springs itself (a wearer: True)
    compiled_events = ("sample",)  # what ``compiled_stretch`` runs between Python's ticks

    def __init__(self, config: StandPlantConfig, inputs: PlantInputs) -> None:
        p, true = config, inputs.true
        self.config = p
        self._ref = inputs.reference if p.sea_kinematics_angle == "reference" else None
        self._dist = inputs.disturbance if inputs.disturbed else None
        self.uses_disturbance_ticks = self._dist is not None
        if self._dist is not None:  # the compiled samples do not add the foot-bed torque
            self.compiled_events = ()
        self.model = stand_spec(p, true, foot_torque=self._dist is not None).compile()
        self.data = mujoco.MjData(self.model)
        link_b, motor = p.link_b, p.motor
        self.command = DnSeaPositionCommand(
            p.dnsea.torque_map(),
            StagedSpring(link_b.k0_n_per_m, link_b.stages),
            motor.gear_ratio,
            link_b.travel_m,
        )
        self.quantize = p.encoders.quantize
        self.ankle_res = 2 * math.pi / p.encoders.ankle_cpr
        self.motor_res = 2 * math.pi / p.encoders.motor_cpr
        m, d = self.model, self.data
        self._act = m.actuator(MOTOR_ACT).id
        self._qpos = d.joint(ANKLE).qpos
        self._qvel = d.joint(ANKLE).qvel
        self._ctrl = d.actuator(MOTOR_ACT).ctrl
        self._foot = d.actuator(FOOT_TORQUE_ACT).ctrl if self._dist is not None else None
        self._kt = motor.torque_constant_nm_per_a  # force / Kt is the armature current
        self.gear = GearFriction(m, d, motor.gear_friction)  # the gearbox's efficiency
        # Views and constants for the 1 kHz sampling, looked up once.
        self._defl = d.joint(LINK_B_SPRING).qpos
        self._tip_b = d.site("link_b_tip").xpos
        self._tip_r = d.site("rocker_tip").xpos
        self._pivot = d.joint(ANKLE).xanchor
        self.spring_names = tuple(p.stand_springs)
        self.spring_keys = p.spring_signals()
        self.signals = (*self.motor_signals, *self.spring_keys, *self.sea_signals)
        tendons = [m.tendon(spring_tendon(n)).id for n in self.spring_names]
        # Per spring: stiffness (0 when not attached), rest length, its anchors' views.
        self._springs = [
            (float(m.tendon_stiffness[t]), float(m.tendon_lengthspring[t][1]),
             *(d.site(s).xpos for s in spring_sites(n)))
            for n, t in zip(self.spring_names, tendons, strict=True)
        ]  # fmt: skip
        self._vel_window = 1e-3  # [s] backward difference of the ankle encoder
        self._prev = (0.0, -1.0)
        self._vel = 0.0
        self._spring = [0.0] * len(self._springs)

    def _encoder(self, angle: float, res: float) -> float:
        return round(angle / res) * res if self.quantize else angle

    def reset(self, angle: float, velocity: float) -> None:
        """Assemble the loop at the given ankle angle with link b unloaded and at rest."""
        m, d = self.model, self.data
        assemble(m, d, angle, self.config.dnsea)
        self.gear.reset()
        setpoint = self.command.step(0.0, self._encoder(angle, self.ankle_res))
        self._ctrl[0] = setpoint
        nsample = int(m.actuator_history[self._act][0])
        if nsample > 0:  # the delay line starts full of the initial setpoint, not of zeros
            mujoco.mj_initCtrlHistory(m, d, self._act, None, np.full((nsample, 1), setpoint))
        self._prev = (self._encoder(angle, self.ankle_res), 0.0)
        self._vel = 0.0

    def observe(self) -> float:
        """The ankle encoder's angle now [rad], without side effects (for recording)."""
        return self._encoder(float(self._qpos[0]), self.ankle_res)

    def measure(self, t: float) -> tuple[float, float]:
        """Ankle encoder angle [rad] and its backward difference over >= 1 ms [rad/s].

        Called on the controllers' measurement grid only, so the difference's window does
        not depend on the recording rates.
        """
        angle = self._encoder(float(self._qpos[0]), self.ankle_res)
        a0, t0 = self._prev
        if t - t0 >= self._vel_window - 1e-12:
            self._vel = (angle - a0) / (t - t0)
            self._prev = (angle, t)
        return angle, self._vel

    def prepare(self, times: np.ndarray, apply_times: np.ndarray, apply_period: int) -> None:
        """The reference at the ticks where ``apply`` runs, for the DN-SEA command's pose."""
        self._apply_period = apply_period
        if self._ref is not None:
            self._ref_grid = np.asarray(self._ref.angle(apply_times), dtype=float).tolist()
        if self._dist is not None:  # a scenario's own disturbance on the foot bed
            self._dist_times = times
            self._dist_values = np.asarray(self._dist(times), dtype=float).tolist()

    def refresh_disturbance(self, k: int) -> None:
        """The disturbance changed from disturbance tick k on (a wearer who adapts)."""
        self._dist_values[k:] = np.asarray(self._dist(self._dist_times[k:]), dtype=float).tolist()

    def apply(self, tau_a: float, angle: float, tick: int) -> None:
        """Turn the ankle torque into the motor's position setpoint (delayed by MuJoCo).

        The four-bar's pose for the command is taken at the reference angle (feedforward)
        or at the measured one (see docs/decisions.md, D13).
        """
        theta = self._ref_grid[tick // self._apply_period] if self._ref is not None else angle
        self._ctrl[0] = self.command.step(tau_a, theta)

    def disturb(self, k: int) -> None:
        """The springs MuJoCo applies itself; a scenario's disturbance is held here."""
        if self._foot is not None:
            self._foot[0] = self._dist_values[k]

    def disturbance_torque(self) -> float:
        """Total spring torque on the foot bed [N m] (the true disturbance).

        Same formula as ``model.spring_torques`` (which the tests check against MuJoCo's
        passive forces), in the plane of motion, on cached views. Every spring the stand
        has is computed (one not attached has no stiffness) and the sum starts from the
        first spring's torque, so a -0.0 stays -0.0; without springs it is 0.0.
        """
        pivot = self._pivot
        out = []
        for k, l0, foot, top in self._springs:
            fx, fz = foot[0], foot[2]
            dx, dz = top[0] - fx, top[2] - fz
            length = math.sqrt(dx * dx + dz * dz)  # not hypot: CPython's and libm's differ
            rx, rz = fx - pivot[0], fz - pivot[2]
            arm = (rx * dz - rz * dx) / length  # moment about -y of a unit pull (dx, dz)
            out.append(k * max(length - l0, 0.0) * arm)
        self._spring = out
        if not out:
            return 0.0 if self._foot is None else float(self._foot[0])
        total = out[0]
        for torque in out[1:]:
            total += torque
        if self._foot is not None:
            total += self._foot[0]
        return total

    def sample(self, rec: dict, i: int) -> None:
        d = self.data
        rec["true_angle_rad"][i] = self._qpos[0]
        rec["motor_command_rad"][i] = self._ctrl[0]
        rec["motor_angle_rad"][i] = self._encoder(
            float(d.actuator_length[self._act]), self.motor_res
        )
        # The driver limits the current: the delivered current is the (saturated) motor
        # torque over Kt; the unsaturated state d.act would exceed the limit.
        rec["motor_current_a"][i] = d.actuator_force[self._act] / self._kt
        rec["motor_torque_nm"][i] = d.actuator_force[self._act]
        for key, torque in zip(self.spring_keys, self._spring, strict=True):
            rec[key][i] = torque
        rec["link_b_deflection_m"][i] = self._defl[0]
        gap = self._tip_b - self._tip_r
        rec["closure_error_m"][i] = math.sqrt(gap[0] * gap[0] + gap[1] * gap[1] + gap[2] * gap[2])

    def step(self, k: int) -> None:
        self.gear.step(k)

    def metrics(self, samples: dict, window: np.ndarray) -> dict:
        """Motor current, spring torque, the foot bed's range and the four-bar's closure."""
        s = samples
        cur = s["motor_current_a"][window]
        spring = np.zeros_like(cur)  # the sum of the springs the stand has, from the first
        for j, key in enumerate(self.spring_keys):
            spring = s[key][window] if j == 0 else spring + s[key][window]
        return {
            "mean_abs_current_a": float(np.mean(np.abs(cur))),
            "peak_current_a": float(np.max(np.abs(cur))),
            "peak_spring_torque_nm": float(np.max(np.abs(spring))),
            "max_angle_rad": float(np.max(s["true_angle_rad"][window])),
            "min_angle_rad": float(np.min(s["true_angle_rad"][window])),
            "max_closure_error_m": float(np.max(s["closure_error_m"])),
        }

    def device_torque(self, samples: dict) -> np.ndarray:
        """The DN-SEA's torque on the foot bed at each sample [N m]: link b's tension from
        its deflection (the staged spring), through the four-bar's statics."""
        pairs = zip(samples["link_b_deflection_m"], samples["true_angle_rad"], strict=True)
        torque = self.command.ankle_torque
        return np.array([torque(float(x), float(theta)) for x, theta in pairs], dtype=float)

    def kernel_indices(self) -> tuple[int, ...]:
        """Addresses the compiled stretch reads (layout in ``kernel``)."""
        m = self.model
        return (
            int(m.jnt_qposadr[m.joint(ANKLE).id]),
            int(m.jnt_qposadr[m.joint(LINK_B_SPRING).id]),
            self._act,
            *(m.site(n).id for n in ("link_b_tip", "rocker_tip")),
            m.joint(ANKLE).id,
            self.gear.dof,
        )

    def kernel_constants(self) -> tuple[float, ...]:
        """Constants the compiled stretch uses (layout in ``kernel``)."""
        return (self.ankle_res, self.motor_res, 1.0 if self.quantize else 0.0, self._kt,
                self.gear.friction)  # fmt: skip

    def kernel_springs(self) -> tuple[np.ndarray, np.ndarray]:
        """Per spring: its anchor sites (foot, top) and its stiffness and rest length."""
        m = self.model
        sites = [[m.site(s).id for s in spring_sites(n)] for n in self.spring_names]
        consts = [[k, l0] for k, l0, _, _ in self._springs]
        return (np.array(sites, dtype=np.int64).reshape(-1, 2),
                np.array(consts, dtype=np.float64).reshape(-1, 2))  # fmt: skip

    def compiled_stretch(self, spec):
        """Recording and physics between Python's ticks, compiled (``kernel.StandStretch``)."""
        from aafo_bench.plants.stand.kernel import StandStretch

        return StandStretch(spec, self)
