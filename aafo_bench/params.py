"""Physical parameters of the bench, in SI units, each with its source or its reasoning.

This module is the single source of truth for numbers that the paper leaves out (NOTES.md,
"What the paper leaves out"). The MJCF builders and the controllers' torque map read them
from here; the controllers receive them as constructor arguments, so ``controllers/``
stays free of any import from the bench. ``tests/test_params.py`` holds each calibration
target as a test.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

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


def true_ankle(variant: str, nominal: AnkleParams = NOMINAL_ANKLE) -> AnkleParams:
    """The simulated plant's parameters for a PME variant ("nominal", "pme1", "pme2")."""
    j, b = PME_FACTORS[variant]
    return nominal.scaled(inertia=j, damping=b)


@dataclass(frozen=True)
class DnSeaGeometry:
    """The DN-SEA crank-rocker four-bar (paper Fig. 2b; dimensions in its ref. [15]).

    Plane: x anterior, z up, ankle axis at the origin. The link lengths of ref. [15] are not
    available; these are estimates that give an AAFO-sized mechanism mounted on the lateral
    shank, satisfy Grashof's condition with the crank shortest (a crank-rocker, as the
    paper says), and put the crank at right angles to the coupler at the neutral ankle
    (best transmission where the gait spends most of its time). The resulting ankle/crank
    torque ratio is 2.1-3.7 over the gait's range, varying with the ankle angle as the
    paper's Fig. 4 shows.

    Attributes:
        crank: link a, on the gearbox output [m]; 30 mm.
        rocker: link c, on the foot bed [m]; 70 mm, pointing backwards at neutral.
        crank_pivot: gearbox output axis (x, z) [m]; 20 mm behind, 200 mm above the ankle.
        rocker_angle0: absolute rocker angle at zero ankle angle [rad]; pi (backwards).
        branch: assembly mode of the loop [-].
        working_range: ankle angles [rad] where eq. 7 is evaluated; the loop closes for
            -0.464..0.441 rad and the transmission degrades towards both toggle positions,
            so the map is clamped a little inside them. The paper's scaled gait spans
            -0.40..0.17 rad.
    """

    crank: float = 0.030
    rocker: float = 0.070
    crank_pivot: tuple[float, float] = (-0.020, 0.200)
    rocker_angle0: float = math.pi
    branch: int = 1
    working_range: tuple[float, float] = (-0.42, 0.40)

    @property
    def coupler(self) -> float:
        """Link b's unloaded length [m], chosen so the crank is normal to it at neutral."""
        qx = self.rocker * math.cos(self.rocker_angle0) - self.crank_pivot[0]
        qz = self.rocker * math.sin(self.rocker_angle0) - self.crank_pivot[1]
        return math.sqrt(qx * qx + qz * qz - self.crank**2)

    def torque_map(self) -> FourBarTorqueMap:
        """The eq. 7 map for this geometry (the controllers' view of it)."""
        return FourBarTorqueMap(
            crank=self.crank,
            coupler=self.coupler,
            rocker=self.rocker,
            crank_pivot=self.crank_pivot,
            rocker_angle0=self.rocker_angle0,
            branch=self.branch,
            theta_limits=self.working_range,
        )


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
