"""The paper's initial control horizon (eqs. 8-10): invariant acceleration plus fal damping."""

from __future__ import annotations

import math

import numpy as np

from controllers.linear_plant import LinearAnklePlant


def fal_power(u: float, alpha: float) -> float:
    """Eq. 10: ``|u|^alpha sign(u)``, fal with delta = 0 [N m^alpha].

    Note that the result depends on the unit of u: the torque is taken in N m.
    """
    return math.copysign(abs(u) ** alpha, u)


def initial_horizon(
    plant: LinearAnklePlant,
    angle: float,
    velocity: float,
    ref: np.ndarray,
    horizon_m: int,
    alpha: float = 0.65,
    hold_last: bool = True,
) -> np.ndarray:
    """Populate the control horizon by assuming constant acceleration over each step.

    For i < M the target is ``ref[i]`` one step ahead (eq. 8); the last element aims at
    ``ref[N-1]``, the end of the prediction horizon. Each torque (eq. 9) is damped by
    eq. 10 before the model is stepped with it.

    Decision (docs/decisions.md): with ``hold_last`` the last element, which is held from
    step M to step N, reaches its target over that whole span, ``(N - M + 1) dt``; without it
    eq. 8 is applied literally with one ``dt``.

    Args:
        plant: the nominal model; its ``dt`` is the step [s].
        angle: estimated angle theta_s at the start [rad].
        velocity: estimated velocity [rad/s].
        ref: desired angles at the N prediction instants [rad].
        horizon_m: M [-].
        alpha: saturation gain of eq. 10 [-]; the paper's 0.65.
        hold_last: see above.

    Returns:
        The initial guess u_e, shape (M,) [N m].
    """
    n = len(ref)
    j, b, k, dt = plant.inertia, plant.damping, plant.stiffness, plant.dt
    th, om = float(angle), float(velocity)
    u = np.empty(horizon_m)
    for i in range(horizon_m):
        last = i == horizon_m - 1
        target = float(ref[n - 1]) if last else float(ref[i])
        h = dt * (n - horizon_m + 1) if (last and hold_last) else dt
        acc = 2.0 * (target - th - om * h) / (h * h)  # eq. 8
        vel_d = om + acc * h
        ue = j * acc + b * 0.5 * (vel_d + om) + k * 0.5 * (target + th)  # eq. 9
        u[i] = fal_power(ue, alpha)  # eq. 10
        th, om = plant.step(th, om, u[i])
    return u
