"""The MuJoCo ankle against scipy's solution of eq. 1, and the model contract."""

from __future__ import annotations

import xml.etree.ElementTree as ET

import mujoco
import numpy as np
import pytest
from scipy.integrate import solve_ivp

from aafo_bench.params import NOMINAL_ANKLE, PME_FACTORS, true_ankle
from aafo_bench.plant import ACT_DISTURBANCE, ACT_TORQUE, ankle_model
from tests.conftest import MODELS, unnamed_elements


def _simulate_mujoco(params, dt, t_end, torque, dist, x0=(0.05, -0.3)):
    m = ankle_model(params, dt)
    d = mujoco.MjData(m)
    d.joint("ankle").qpos[0], d.joint("ankle").qvel[0] = x0
    n = round(t_end / dt)
    out = np.empty((n + 1, 2))
    out[0] = x0
    for i in range(n):
        t = i * dt
        d.actuator(ACT_TORQUE).ctrl[0] = torque(t)
        d.actuator(ACT_DISTURBANCE).ctrl[0] = dist(t)
        mujoco.mj_step(m, d)
        out[i + 1] = d.qpos[0], d.qvel[0]
    return np.arange(n + 1) * dt, out


@pytest.mark.parametrize("variant", ["nominal", "pme1", "pme2"])
def test_mujoco_matches_scipy_solution_of_eq1(variant):
    """J th'' + B th' + K th = tau_a + tau_dist, integrated by scipy at tight tolerance."""
    p = true_ankle(variant)
    dt = 1e-4
    # Piecewise-constant inputs on the physics grid (as the bench holds them) for a fair
    # comparison: torque steps every 1 ms, disturbance a 3 Hz sine held per step.
    torque = lambda t: 2.0 * np.sign(np.sin(2 * np.pi * 4 * (np.floor(t / 1e-3) * 1e-3)))  # noqa: E731
    dist = lambda t: -1.5 * np.sin(2 * np.pi * 3 * (np.floor(t / dt + 1e-9) * dt))  # noqa: E731
    t, x = _simulate_mujoco(p, dt, 0.5, torque, dist)

    def rhs(tt, y):
        return [y[1], (torque(tt) + dist(tt) - p.damping * y[1] - p.stiffness * y[0]) / p.inertia]

    sol = solve_ivp(rhs, (0, 0.5), [0.05, -0.3], t_eval=t, rtol=1e-10, atol=1e-12, max_step=dt)
    err = np.abs(sol.y[0] - x[:, 0])
    assert err.max() < 1e-5, err.max()  # [rad]; the inputs jump, so scipy sees kinks too
    assert np.abs(sol.y[1] - x[:, 1]).max() < 2e-3  # [rad/s]


def test_free_response_matches_analytic_damped_oscillator():
    p = NOMINAL_ANKLE
    t, x = _simulate_mujoco(p, 1e-4, 0.4, lambda t: 0.0, lambda t: 0.0, x0=(0.1, 0.0))
    wn = np.sqrt(p.stiffness / p.inertia)
    zeta = p.damping / (2 * np.sqrt(p.stiffness * p.inertia))
    wd = wn * np.sqrt(1 - zeta**2)
    analytic = 0.1 * np.exp(-zeta * wn * t) * (np.cos(wd * t) + zeta * wn / wd * np.sin(wd * t))
    assert np.abs(analytic - x[:, 0]).max() < 1e-9


@pytest.mark.parametrize("variant", sorted(PME_FACTORS))
def test_compiled_model_carries_the_parameters(variant):
    p = true_ankle(variant)
    m = ankle_model(p, 2e-4)
    body = m.body("foot")
    assert m.opt.timestep == 2e-4
    assert m.nv == 1 and m.nu == 2
    np.testing.assert_allclose(body.inertia, p.inertia)
    assert body.ipos.tolist() == [0.0, 0.0, 0.0]  # J is about the hinge axis
    assert m.dof_damping[m.joint("ankle").dofadr[0]] == pytest.approx(p.damping)
    assert m.jnt_stiffness[m.joint("ankle").id] == pytest.approx(p.stiffness)
    np.testing.assert_allclose(m.opt.gravity, 0.0)


def test_pme_variants_scale_the_true_plant():
    assert true_ankle("pme1").inertia == pytest.approx(1.33 * NOMINAL_ANKLE.inertia)
    assert true_ankle("pme1").damping == NOMINAL_ANKLE.damping
    assert true_ankle("pme2").inertia == pytest.approx(0.67 * NOMINAL_ANKLE.inertia)
    assert true_ankle("pme2").damping == pytest.approx(0.5 * NOMINAL_ANKLE.damping)
    assert true_ankle("pme2").stiffness == NOMINAL_ANKLE.stiffness


@pytest.mark.parametrize("xml", sorted(MODELS.glob("*.xml")), ids=lambda p: p.name)
def test_every_mjcf_element_has_a_name(xml):
    assert unnamed_elements(ET.parse(xml).getroot()) == []
