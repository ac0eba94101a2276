"""What a run is built from: the gait, the plant from the plant registry, BLAS on one thread."""

from __future__ import annotations

from threadpoolctl import ThreadpoolController

from aafo_bench import registry
from aafo_bench.gait import GaitReference
from aafo_bench.loop.stack import PluginError
from aafo_bench.params import AnkleParams, true_ankle
from aafo_bench.plants.base import PlantInputs
from aafo_bench.scenario.disturbances import make_disturbance
from aafo_bench.scenario.models import Scenario
from aafo_bench.scenario.reference import make_reference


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


def make_plant(sc: Scenario, gait: GaitReference | None = None, ref=None, disturbance=None):
    """The simulated plant a scenario names, built from the plant registry (the gait, the
    reference and the disturbance are the scenario's unless given)."""
    gait = gait if gait is not None else gait_of(sc)
    ref = ref if ref is not None else make_reference(sc.reference, gait)
    entry = registry.PLANTS.get(sc.plant.kind)
    if entry is None:
        raise PluginError(f"plant kind {sc.plant.kind!r} is not registered")
    p = sc.plant
    true = true_ankle(p.variant, nominal_params(sc), p.true_inertia_scale, p.true_damping_scale)
    dist = disturbance if disturbance is not None else make_disturbance(sc.disturbance, gait)
    return entry.cls(sc.plant, PlantInputs(true, ref, dist, sc.disturbance.kind != "none"))


# The loop is one thread. BLAS's worker threads, woken by the vectorised set-up, spin
# after each call; on a 2-vCPU machine they take the main thread's core sibling, or a
# parallel run's core, and slow runs by ~15 % at random. Every run limits BLAS to one thread.
# The libraries are looked up at each run (0.6 ms): one loaded since the last run (scipy's,
# imported lazily) is limited too.


def one_blas_thread():
    """Context manager: BLAS limited to one thread inside, restored on exit."""
    return ThreadpoolController().limit(limits=1, user_api="blas")
