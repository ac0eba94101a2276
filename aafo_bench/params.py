"""Physical parameters of the bench, in SI units, each with its source or its reasoning.

This module is the single source of truth for numbers that the paper leaves out (NOTES.md,
"What the paper leaves out"). The test stand's hardware (the DN-SEA four-bar, link b, the
motor, the stand springs, the encoders) is scenario data: the models below are the
sections of ``plant:`` (``plants/stand/config.py``, ``scenario/slots.py``) and their
defaults are the values reasoned out here. The MJCF builders, the DN-SEA command and the
controllers' eq. 7 map read them from the scenario, never from the module-level defaults;
the controllers receive them as constructor arguments, so ``controllers/`` stays free of
any import from the bench. ``tests/test_params.py`` holds each calibration target as a test.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, replace
from typing import Annotated, Literal

from pydantic import Field, field_validator, model_validator

from aafo_bench.contract import FourBar
from aafo_bench.paper import MOTOR_DELAY_S
from aafo_bench.scenario.types import Finite, Model, NonNegFloat, Number, PosFloat
from controllers.torque_map import FourBarTorqueMap


@dataclass(frozen=True)
class AnkleParams:
    """Eq. 1, ``J th'' + B th' + K th = u - u_d``: the ankle, foot and orthosis as one DOF.

    Attributes:
        inertia: J [kg m^2].
        damping: B [N m s / rad].
        stiffness: K [N m / rad].
    """

    inertia: float
    damping: float
    stiffness: float

    def scaled(self, inertia: float = 1.0, damping: float = 1.0) -> AnkleParams:
        """A copy with J and B multiplied by the given factors [-]."""
        return replace(self, inertia=self.inertia * inertia, damping=self.damping * damping)


# J, B, K are in the paper's ref. [9], which is not available. They are calibrated to the
# two settling times the paper reports for a 0.1 rad step (Section 3): the PD (Kp 200,
# Kd 4, 1 kHz) settles in 54 ms and the MPC in 127 ms (2 % band about the final value,
# measured from the step). For the PD, 4 / (zeta w_n) = 8 J / (Kd + B) ties J to B; the
# sweep in docs/parameters.md puts PD = 54 ms on a contour from (J 0.03, B 0.38) to
# (J 0.05, B 1.0). Along that contour the paper's MPC settles in 75-95 ms, never 127 ms
# (which needs J >= 0.05 with B ~ 0, where the PD takes >= 90 ms): the two targets cannot
# both be met, and the MPC's miss is reported, not tuned away (test_params.py, xfail).
# J = 0.03 kg m^2 is NOTES.md's first estimate and lies where the PD's settling time is
# smooth in B (53.4-54.9 ms for B = 0.36-0.42); B = 0.38 N m s/rad gives 53.9 ms. K barely
# moves either time; 5 N m/rad is NOTES.md's estimate, a relaxed, unloaded ankle in a shell.
NOMINAL_ANKLE = AnkleParams(inertia=0.03, damping=0.38, stiffness=5.0)

# Plant modelling errors (Section 3): the simulated plant differs, the controllers do not.
PME_FACTORS: dict[str, tuple[float, float]] = {
    "nominal": (1.0, 1.0),
    "pme1": (1.33, 1.0),  # true inertia +33 %
    "pme2": (0.67, 0.5),  # true inertia -33 %, true damping -50 %
}


def true_ankle(
    variant: str,
    nominal: AnkleParams = NOMINAL_ANKLE,
    inertia_scale: float = 1.0,
    damping_scale: float = 1.0,
) -> AnkleParams:
    """The simulated plant's parameters for a PME variant ("nominal", "pme1", "pme2"),
    its J and B further multiplied by ``inertia_scale`` and ``damping_scale`` [-] (the
    scenario's ``plant.true_inertia_scale``, ``true_damping_scale``; at 1 the product is
    the variant's factor itself, bit for bit)."""
    j, b = PME_FACTORS[variant]
    return nominal.scaled(inertia=j * inertia_scale, damping=b * damping_scale)


class DnSeaGeometry(Model):
    """The DN-SEA crank-rocker four-bar (paper Fig. 2b; dimensions in its ref. [15]).

    Plane: x anterior, z up, ankle axis at the origin. The link lengths of ref. [15] are not
    available; these are estimates that give an AAFO-sized mechanism mounted on the lateral
    shank, satisfy Grashof's condition with the crank shortest (a crank-rocker, as the
    paper says), and put the crank at right angles to the coupler at the neutral ankle
    (best transmission where the gait spends most of its time). The resulting ankle/crank
    torque ratio is 2.1-3.7 over the gait's range, varying with the ankle angle as the
    paper's Fig. 4 shows. The loop must close over the whole ``working_range_rad``.
    """

    crank_m: PosFloat = 0.030
    """Link a, on the gearbox output; 30 mm [m]."""
    rocker_m: PosFloat = 0.070
    """Link c, on the foot bed; 70 mm, pointing backwards at neutral [m]."""
    crank_pivot_m: tuple[Finite, Finite] = (-0.020, 0.200)
    """Gearbox output axis (x, z); 20 mm behind, 200 mm above the ankle [m]."""
    rocker_angle0_rad: Finite = math.pi
    """Absolute rocker angle at zero ankle angle; pi (backwards) [rad]."""
    branch: Literal[1, -1] = 1
    """Assembly mode of the loop, +1 or -1 [-]."""
    working_range_rad: tuple[Finite, Finite] = (-0.42, 0.40)
    """Ankle angles where eq. 7 is evaluated; the loop closes for -0.464..0.441 rad and the
    transmission degrades towards both toggle positions, so the map is clamped a little
    inside them. The paper's scaled gait spans -0.427..0.143 rad: its deepest 7 mrad of
    plantarflexion see the map held at its -0.42 rad value (a 0.5 % change of the
    penalty's ratio there) [rad]."""

    @field_validator("branch", mode="before")
    @classmethod
    def _branch_is_an_integer(cls, value):
        if isinstance(value, bool) or not isinstance(value, int):
            raise ValueError("expected the integer 1 or -1")
        return value

    @model_validator(mode="after")
    def _loop_closes(self) -> DnSeaGeometry:
        a, c, psi0 = self.crank_m, self.rocker_m, self.rocker_angle0_rad
        px, pz = self.crank_pivot_m
        qx, qz = c * math.cos(psi0) - px, c * math.sin(psi0) - pz
        if qx * qx + qz * qz <= a * a:
            raise ValueError(
                f"crank_m: a {a!r} m crank reaches the rocker tip at the neutral ankle, "
                "so link b would have no length"
            )
        b = self.coupler_m
        lo, hi = self.working_range_rad
        if not lo < hi:
            raise ValueError(f"working_range_rad: {self.working_range_rad!r} is not increasing")
        # The rocker tip's distance from the crank pivot is extreme at the range's ends and
        # where the rocker points at the pivot or away from it.
        angles = [lo, hi]
        for toward in (math.atan2(pz, px), math.atan2(pz, px) + math.pi):
            theta = toward - psi0
            theta += 2 * math.pi * math.ceil((lo - theta) / (2 * math.pi))
            if theta <= hi:
                angles.append(theta)
        for theta in angles:
            dist = math.hypot(c * math.cos(psi0 + theta) - px, c * math.sin(psi0 + theta) - pz)
            if not abs(b - a) <= dist <= a + b:
                raise ValueError(
                    f"working_range_rad: the four-bar does not close at {theta:.4g} rad, "
                    f"inside {self.working_range_rad!r} (rocker tip {dist:.4g} m from the "
                    f"crank pivot, links a {a:.4g} m and b {b:.4g} m)"
                )
        return self

    @property
    def coupler_m(self) -> float:
        """Link b's unloaded length [m], chosen so the crank is normal to it at neutral."""
        qx = self.rocker_m * math.cos(self.rocker_angle0_rad) - self.crank_pivot_m[0]
        qz = self.rocker_m * math.sin(self.rocker_angle0_rad) - self.crank_pivot_m[1]
        return math.sqrt(qx * qx + qz * qz - self.crank_m**2)

    def four_bar(self) -> FourBar:
        """This geometry as the controllers receive it (``NominalPlant.four_bar``)."""
        return FourBar(
            self.crank_m,
            self.coupler_m,
            self.rocker_m,
            self.crank_pivot_m,
            self.rocker_angle0_rad,
            self.branch,
            self.working_range_rad,
        )

    def torque_map(self) -> FourBarTorqueMap:
        """The eq. 7 map for this geometry (the controllers' view of it)."""
        return FourBarTorqueMap(*self.four_bar())


DNSEA = DnSeaGeometry()

# Recommended gearbox-output torque u_m_max of eq. 6 [N m]. Ref. [15]'s motor and gearbox
# are not available, so the limit is bounded from the paper's own results: its MPC+ESO
# tracks the 40 kg gait disturbance (peak 1.35 N m/kg x 40 kg = 54 N m) as well as its
# PD+ESO, so the penalty cannot bind at the gait's peak moment. Through this four-bar
# (ratio up to 0.469 over the gait's range) that needs u_m_max >= 54 x 0.469 = 25 N m. A
# 30 N m gearhead rating (a ~0.2 N m motor behind ~150:1 at ~90 % per stage) leaves a 20 %
# margin; tests/test_params.py checks the bound. With 15 N m the penalty binds through
# push-off and MPC+ESO's gait RMSE rises ~16x (docs/parameters.md).
U_M_MAX_NM = 30.0


class LinkBSpring(Model):
    """Link b of the DN-SEA: a spring whose stiffness rises in discrete stages with deflection.

    Force ``f(x) = k0 x + sum_i k_i sign(x) max(|x| - d_i, 0)``: stage i engages once the
    deflection passes ``d_i``. Ref. [15]'s profile is not available. Estimate: soft near
    zero so small torques are resolved by a measurable deflection (and the link is
    back-drivable), stiffening so that the largest stand torque (~32 N m at the ankle,
    ~450 N along link b) deflects it ~3 mm, well inside its travel. Ankle-level stiffness
    ``k c^2``: 196 N m/rad in stage 0, 1670 N m/rad in the last. Any number of stages.
    """

    k0_n_per_m: PosFloat = 40e3
    """Stiffness about zero [N/m]."""
    stages: tuple[tuple[PosFloat, PosFloat], ...] = ((100e3, 1.0e-3), (200e3, 2.5e-3))
    """``(k_i, d_i)`` pairs: stiffness added [N/m] once the deflection passes d_i [m];
    d_i strictly increasing."""
    travel_m: PosFloat = 6.0e-3
    """The deflection the DN-SEA command may ask for; 6 mm (1.6 kN) [m]."""

    @model_validator(mode="after")
    def _stages_increase(self) -> LinkBSpring:
        d = [di for _, di in self.stages]
        if any(d1 <= d0 for d0, d1 in itertools.pairwise(d)):
            raise ValueError(
                f"stages: the engage deflections must increase strictly, got {tuple(d)!r}"
            )
        return self


_ROTOR_INERTIA = 3.85e-6  # [kg m^2], the RE 30-class rotor (MotorConfig below)
# Motor position loop: calibrated (docs/parameters.md, "Test stand"). Its one target is the
# undisturbed PD+ESO RMSE on the stand (70.6e-3 rad, Table 2): without springs the stand's
# tracking error is the actuator's lag, the measured 90 ms delay plus this loop's. 9.3 Hz at
# zeta 0.8 gives 70.6e-3 rad (15 Hz, the earlier guess, 61e-3).
_POSITION_HZ, _POSITION_ZETA = 9.3, 0.8
_W = 2 * math.pi * _POSITION_HZ


class MotorConfig(Model):
    """The geared DC motor (ref. [15]'s drive is not available; a common AAFO choice).

    A 60 W, 24 V graphite-brush motor (Maxon RE 30 class: Kt 25.9 mN m/A, R 0.611 Ohm,
    L 0.119 mH, rotor 33.5 g cm^2) behind a 113:1 three-stage planetary gearhead (~5 g cm^2
    at its input). The driver limits the current to ``current_limit_a``. The rotor's
    inertia, reflected through 113:1 (0.049 kg m^2 at the crank), is what the motor spends
    most of its current on in an undisturbed stride. The position PD runs once per physics
    step (the stand's ``timestep_s``: 50 us is the device's 20 kHz).

    Gearbox efficiency eta is a load-dependent Coulomb friction at the gearbox output (the
    crank): its magnitude is ``(1 - eta) N |tau_m|``, with ``tau_m`` the motor's torque,
    updated every physics step (``plants/stand/model.GearFriction``). Driving forwards, the
    crank gets ``eta N tau_m`` (the datasheet's efficiency); at standstill the stalled drive
    holds a back-driving load up to ``(2 - eta) N tau_m`` before it slips (back-driving
    efficiency 1/(2 - eta); the datasheet does not give it). The friction also acts on the
    rotor's inertial torque, which a loss on the motor constant alone passes on losslessly:
    that lossless path let the stalled rotor ring on the springs (docs/decisions.md, D21).
    MuJoCo's dcmotor keeps the true ``Kt``, back-EMF and armature current. eta = 1 is the
    lossless drive (no friction row at all).
    """

    torque_constant_nm_per_a: PosFloat = 0.0259
    """Torque constant Kt = Ke [N m/A]."""
    resistance_ohm: PosFloat = 0.611
    """Terminal resistance [Ohm]."""
    inductance_h: PosFloat = 0.119e-3
    """Winding inductance [H]."""
    rotor_inertia_kg_m2: PosFloat = _ROTOR_INERTIA
    """Rotor plus gearhead input inertia [kg m^2]."""
    gear_ratio: PosFloat = 113.0
    """Motor turns per crank turn [-]."""
    # Datasheet, not calibrated: maxon's three-stage planetary gearheads list a maximum
    # efficiency of 70-72 % (GP 32 C: 70 %, GP 42 C, which offers 113:1: 72 %).
    gearbox_efficiency: Annotated[Number, Field(gt=0.0, le=1.0)] = 0.72
    """Gearbox efficiency eta, as a friction at its output proportional to the motor's
    torque (see the section's description) [-]."""
    supply_voltage_v: PosFloat = 24.0
    """Driver's voltage limit [V]."""
    # Calibrated against static holding (plants/stand/statics.py): the smallest limit at
    # which the stalled drive holds the heavy pair's 31.54 N m (the largest torque the paper's
    # stand reached) at the pose where they make it (-0.359 rad) without being back-driven:
    # (31.54 + K 0.359) N m x u_m/u_a 0.203 (link b stretched 3 mm; 0.264 unloaded) = 6.76 N m
    # at the crank = (2 - eta) Kt N i, so i = 1.805 A. (The RE 30 is rated 3.4 A
    # continuous.) The four-bar's leverage grows towards the end of the working range: 1 A
    # holds 1.8x the ankle torque at -0.36 rad that it holds at neutral.
    current_limit_a: PosFloat = 1.805
    """Driver's current limit [A]."""
    delay_s: NonNegFloat = MOTOR_DELAY_S  # the paper's 90 ms
    """Activation delay from command to gearbox output motion (Fig. 11b) [s]."""
    # kp = J w^2, kd = 2 zeta w J on the rotor inertia, w = 2 pi 9.3 Hz (calibrated above).
    position_kp_nm_per_rad: PosFloat = _ROTOR_INERTIA * _W**2
    """Motor position PD proportional gain, as motor-shaft torque [N m/rad]."""
    position_kd_nms_per_rad: NonNegFloat = 2 * _POSITION_ZETA * _W * _ROTOR_INERTIA
    """Motor position PD derivative gain, as motor-shaft torque [N m s/rad]."""

    @property
    def reflected_inertia(self) -> float:
        """Rotor inertia seen at the crank, ``J_r N^2`` [kg m^2]."""
        return self.rotor_inertia_kg_m2 * self.gear_ratio**2

    @property
    def gear_friction(self) -> float:
        """Gearbox friction at the crank per N m of motor torque, ``(1 - eta) N`` [-]."""
        return (1.0 - self.gearbox_efficiency) * self.gear_ratio

    def push_torque(self, current_a: float) -> float:
        """Crank torque the drive delivers driving forwards, ``eta Kt N i`` [N m]."""
        eta, kt, n = self.gearbox_efficiency, self.torque_constant_nm_per_a, self.gear_ratio
        return eta * kt * n * current_a

    def hold_torque(self, current_a: float) -> float:
        """Crank torque the stalled drive holds before a back-driving load makes it slip,
        ``(2 - eta) Kt N i`` [N m]."""
        eta, kt, n = self.gearbox_efficiency, self.torque_constant_nm_per_a, self.gear_ratio
        return (2.0 - eta) * kt * n * current_a


class StandSpring(Model):
    """One of the stand's unidirectional springs (Fig. 9), between structure and foot bed.

    Its foot-bed anchor is ``lever_m`` in front of the ankle axis, its structure anchor
    ``height_m`` straight above that at the neutral ankle. It is slack while shorter than
    its length at ``engage_angle_rad``, so it only resists plantarflexion past that angle.
    The defaults are those of a spring a scenario adds; the stand's own two are below.
    """

    stiffness_n_per_m: PosFloat
    """Spring rate; the paper measured 3.0 and 13.9 N/mm for its two springs [N/m]."""
    lever_m: PosFloat = 0.12
    """Distance from the ankle axis to the spring's foot-bed anchor [m]."""
    height_m: PosFloat = 0.25
    """Height of the structure anchor above the foot-bed anchor at the neutral ankle [m]."""
    engage_angle_rad: Finite = 0.0
    """Ankle angle below which the spring pulls; 0 engages it at the neutral angle [rad]."""


# The stand's springs (Section 4), as measured in the paper; a scenario may add others.
# Calibrated (docs/parameters.md, "Test stand"; each against one target, PD+ESO runs):
# * engage angle, both springs: -0.22 rad, against the paper's heavy/none ratio of PD+ESO's
#   mean current (648 / 467 mA = 1.39); slack cables until then. Engaged at the neutral
#   angle the springs stall the motor for half a stride (ratio 3-5).
# * light lever 0.174 m (at the toe), against the light peak, 16.7 N m: the light spring
#   does not stall the drive, the foot reaches the reference's -0.427 rad.
# * medium lever 0.107 m (mid-foot), against the medium peak, 27.94 N m; the medium spring
#   alone does not stall the drive either. Together they do: the heavy peak is validation.
STAND_SPRINGS: dict[str, StandSpring] = {
    "light": StandSpring(stiffness_n_per_m=3.0e3, lever_m=0.174, engage_angle_rad=-0.22),
    "medium": StandSpring(stiffness_n_per_m=13.9e3, lever_m=0.107, engage_angle_rad=-0.22),
}
# The stand's disturbance levels (Section 4): which springs are attached.
SPRING_SETS: dict[str, tuple[str, ...]] = {
    "none": (),
    "light": ("light",),
    "medium": ("medium",),
    "heavy": ("light", "medium"),
}


class EncoderConfig(Model):
    """The stand's quadrature encoders (typical ones; ref. [15]'s are not given)."""

    ankle_cpr: Annotated[int, Field(ge=1)] = 10000
    """Ankle counts per revolution, 2500 lines x 4 [-]."""
    motor_cpr: Annotated[int, Field(ge=1)] = 2048
    """Motor-shaft counts per revolution, 512 lines x 4 [-]."""
    quantize: bool = True
    """Quantise the ankle and motor encoders to their counts."""


DORSIFLEXION_STOP_RAD = 0.174  # the actuator's dorsiflexion limit (Fig. 11: 0.174 rad)
PLANTARFLEXION_STOP_RAD = -0.60  # the foot bed's plantarflexion stop

LINK_B = LinkBSpring()
MOTOR = MotorConfig()
ENCODERS = EncoderConfig()
