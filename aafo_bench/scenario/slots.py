"""The fields the bench owns in the three sections a registered kind fills.

A registered controller's, observer's or plant's section is its own settings model plus
one of these (``aafo_bench.registry``): the bench schedules the controller at ``rate_hz``,
runs the observer when ``enabled``, and builds every plant from the shared plant fields.
"""

from __future__ import annotations

from typing import Annotated, ClassVar, Literal

from pydantic import Field

from aafo_bench.params import DNSEA, NOMINAL_ANKLE, DnSeaGeometry
from aafo_bench.scenario.types import Model, NonNegFloat, Number, PosFloat


class ControllerSlot(Model):
    """What every controller section has besides its own settings."""

    kind: str
    """The registered controller (``aafo-bench schema controller`` lists them)."""
    rate_hz: PosFloat
    """Controller rate; a whole number of physics steps per period [Hz]."""
    realtime: bool = False
    """Pace simulated time to the wall clock at every controller tick (``--realtime``):
    for a controller on a real device; off, the bench runs as fast as it can."""
    delay_compensation_s: NonNegFloat = 0.0
    """The actuator dead time the bench compensates: the controller gets the state
    predicted that far ahead (from the commands in flight) and the reference that far
    ahead, the plant's torque command its pose there, and the observer the torque that
    acts now; 0 is the paper's controller. A whole number of physics steps [s]."""
    predictor: Literal["filtered", "model", "none"] = "filtered"
    """With compensation: the filtered Smith predictor (robust to model error, the
    default), the nominal model rolled forward from the estimate (exact for an exact
    model), or none: only the reference (and the stand's pose) shifted ahead, the observer
    as without compensation."""
    predictor_filter_s: PosFloat | None = None
    """The filtered Smith predictor's low-pass time constant; unset: the compensated
    delay [s]."""


class AssistConfig(Model):
    """How much of the observer's estimate the actuator applies: all of it (the paper's full
    compensation), or a capped share that adapts to the wearer (assist-as-needed).

    The applied estimate is ``share * clip(u_d, -cap_nm, cap_nm)``. With ``adapt``, the
    share is updated once per gait stride from that stride's RMS tracking error e:
    ``share <- clip(forgetting * share + gain_per_rad * max(e - dead_band_rad, 0), 0, 1)``
    (Emken et al., JNER 2007; Pehlivan, Losey and O'Malley, T-RO 2016): it fades while the
    wearer tracks well, and grows back when the error leaves the band.
    """

    cap_nm: PosFloat | None = None
    """Largest estimate applied, in either direction; unset: no cap [N m]."""
    share: Annotated[Number, Field(ge=0.0, le=1.0)] = 1.0
    """The share of the estimate applied (the first stride's, with adapt) [-]."""
    adapt: bool = False
    """Update the share once per stride from the tracking error."""
    dead_band_rad: NonNegFloat = 0.02
    """RMS tracking error per stride below which the share only fades: the error the
    assistance tolerates; also the band of ``error_over_band_fraction`` [rad]."""
    gain_per_rad: NonNegFloat = 10.0
    """The share's increase per radian of RMS error above the band [1/rad]."""
    forgetting: Annotated[Number, Field(ge=0.0, le=1.0)] = 0.9
    """The share's retention per stride (1: it never fades) [-]."""

    @property
    def active(self) -> bool:
        """Whether it changes anything (the default applies all of the estimate)."""
        return self.cap_nm is not None or self.share != 1.0 or self.adapt


class ObserverSlot(Model):
    """What every observer section (``eso:``) has besides its own settings."""

    kind: str = "eso"
    """The registered observer; the paper's ESO by default."""
    enabled: bool = False
    """Run the observer; the actuator then applies ``u - u_d``."""
    rate_hz: PosFloat = 200.0
    """Observer rate (the device's 200 Hz); a whole number of physics steps [Hz]."""
    output_hz: PosFloat | None = None
    """Rate at which the estimate u_d reaches the actuator and the controller, held in
    between; a whole number of observer periods. Unset: at every update [Hz]."""
    assist: AssistConfig = AssistConfig()
    """The share of the estimate applied: full (the paper), capped, or assist-as-needed."""


class PlantSlot(Model):
    """What every plant shares. The controllers always get the nominal J, B, K.

    ``loop_backend: numba`` runs the loop's ticks between two ticks where Python must act
    in the plant's compiled kernel, with the same results; ``python`` is the plain loop,
    the reference.
    """

    accepts_disturbance: ClassVar[bool] = True  # whether ``disturbance:`` may be set

    kind: str
    """The registered plant: ``ankle`` (Table 1) or ``stand`` (Table 2)."""
    loop_backend: Literal["numba", "python"] = "numba"
    """Run the ticks between Python's in a compiled kernel (same results) or in Python."""
    variant: Literal["nominal", "pme1", "pme2"] = "nominal"
    """The true plant: nominal, or the paper's modelling errors (PME1 J +33 %; PME2 J -33 %,
    B -50 %); the controllers keep the nominal model."""
    true_inertia_scale: Annotated[Number, Field(ge=0.01, le=100.0)] = 1.0
    """Multiplies the true plant's J (after ``variant``'s factor), for robustness sweeps
    (``--sample plant.true_inertia_scale=uniform(0.67,1.33)``); the controllers keep the
    nominal J. 1.33 is PME1's inertia [-]."""
    true_damping_scale: Annotated[Number, Field(ge=0.0, le=100.0)] = 1.0
    """Multiplies the true plant's B (after ``variant``'s factor), for robustness sweeps;
    the controllers keep the nominal B. 0.5 is PME2's damping [-]."""
    timestep_s: Annotated[Number, Field(ge=1e-7, le=0.01)] = 1e-4
    """Physics step [s]."""
    inertia_kg_m2: Annotated[Number, Field(ge=1e-6, le=100.0)] = NOMINAL_ANKLE.inertia
    """Nominal J of eq. 1 [kg m^2]."""
    damping_nms_per_rad: NonNegFloat = NOMINAL_ANKLE.damping
    """Nominal B of eq. 1 [N m s/rad]."""
    stiffness_nm_per_rad: NonNegFloat = NOMINAL_ANKLE.stiffness
    """Nominal K of eq. 1 [N m/rad]."""
    dnsea: DnSeaGeometry = DNSEA
    """The DN-SEA four-bar: the controllers' eq. 7 map, and on the stand its MJCF four-bar
    and the DN-SEA position command."""

    def disturbance_label(self, disturbance_kind: str) -> str:
        """The disturbance column of the paper's tables for this plant."""
        return disturbance_kind

    def four_bar(self):
        """The DN-SEA four-bar the controllers' eq. 7 assumes (``api.FourBar``)."""
        return self.dnsea.four_bar()
