"""Compiled (numba, cached) kernels of the paper's MPC: eq. 7's map, eq. 5's cost, the
initial horizon (eqs. 8-10) and the paper's solver (eqs. 11-14).

The pure-Python classes (``torque_map``, ``mpc_problem``, ``initial_horizon``,
``mpc_solver``) stay the reference; these kernels repeat their arithmetic operation for
operation, so the two agree to rounding (``tests/test_mpc_kernel.py`` checks 1e-9).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

# Layout of the parameter vector ``p`` (float64) shared by the kernels:
#   0-3 Ad (row-major), 4-5 Bd, 6 u_m_max, 7 penalty_power,
#   8 a, 9 b, 10 c, 11 pivot x, 12 pivot z, 13 psi0, 14 branch, 15 theta lo, 16 theta hi,
#   17 J, 18 B, 19 K, 20 dt, 21 an upper bound of |ratio| over the clamped range
N_PARAMS = 22


def pack_params(problem, torque_map) -> np.ndarray:
    """The parameter vector of a ``MPCProblem`` and its ``FourBarTorqueMap``."""
    plant = problem.plant
    p = np.empty(N_PARAMS)
    p[0:4] = plant._a
    p[4:6] = plant._b
    p[6] = problem.u_m_max
    p[7] = problem.penalty_power
    p[8:11] = torque_map.a, torque_map.b, torque_map.c
    p[11:13] = torque_map.pivot
    p[13] = torque_map.psi0
    p[14] = torque_map.branch
    p[15:17] = torque_map.theta_limits
    p[17:21] = plant.inertia, plant.damping, plant.stiffness, plant.dt
    p[21] = problem.ratio_bound
    return p


@njit(cache=True)
def ratio(theta, p):
    """``FourBarTorqueMap.ratio_scalar`` [-]."""
    lo, hi = p[15], p[16]
    theta = lo if theta < lo else hi if theta > hi else theta
    a, b, c, pvx, pvz, psi0, branch = p[8], p[9], p[10], p[11], p[12], p[13], p[14]
    psi = psi0 + theta
    qx, qz = c * math.cos(psi), c * math.sin(psi)
    dx, dz = qx - pvx, qz - pvz
    dist = math.hypot(dx, dz)
    ex, ez = dx / dist, dz / dist
    along = (a * a - b * b + dist * dist) / (2.0 * dist)
    h = branch * math.sqrt(max(a * a - along * along, 0.0))
    px = pvx + along * ex - h * ez
    pz = pvz + along * ez + h * ex
    phi = math.atan2(pz - pvz, px - pvx)
    theta_b = math.atan2(qz - pz, qx - px)
    return a * math.sin(theta_b - phi) / (c * math.sin(theta_b - psi))


@njit(cache=True)
def cost(u, angle, velocity, ref, u_d, q, r, s, p):
    """``MPCProblem.cost`` [-]."""
    a00, a01, a10, a11, b0, b1 = p[0], p[1], p[2], p[3], p[4], p[5]
    umax = p[6]
    squared_again = p[7] == 2.0
    rmax = p[21]
    m = u.shape[0]
    th, om = angle, velocity
    total = 0.0
    ui = 0.0
    for i in range(ref.shape[0]):
        if i < m:
            ui = u[i]
            total += r[i] * ui * ui
            # Exact shortcut (MPCProblem.cost too): |ratio| <= rmax, so the penalty is 0.
            if abs(ui - u_d) * rmax <= umax:
                excess = 0.0
            else:
                excess = abs((ui - u_d) * ratio(th, p)) - umax
            if excess > 0.0:
                pen = excess * excess
                total += s[i] * (pen * pen if squared_again else pen)
        th, om = a00 * th + a01 * om + b0 * ui, a10 * th + a11 * om + b1 * ui
        e = ref[i] - th
        total += q[i] * e * e
    return total


@njit(cache=True)
def initial_horizon(angle, velocity, ref, m, alpha, hold_last, p):
    """``controllers.initial_horizon.initial_horizon`` [N m]."""
    n = ref.shape[0]
    j, b, k, dt = p[17], p[18], p[19], p[20]
    a00, a01, a10, a11, b0, b1 = p[0], p[1], p[2], p[3], p[4], p[5]
    th, om = angle, velocity
    u = np.empty(m)
    for i in range(m):
        last = i == m - 1
        target = ref[n - 1] if last else ref[i]
        h = dt * (n - m + 1) if (last and hold_last) else dt
        acc = 2.0 * (target - th - om * h) / (h * h)
        vel_d = om + acc * h
        ue = j * acc + b * 0.5 * (vel_d + om) + k * 0.5 * (target + th)
        u[i] = math.copysign(abs(ue) ** alpha, ue)
        th, om = a00 * th + a01 * om + b0 * u[i], a10 * th + a11 * om + b1 * u[i]
    return u


@njit(cache=True)
def solve_paper(u0, angle, velocity, ref, u_d, q, r, s, p, iterations, newton, eta, lam, gamma0):
    """``PaperSolver.solve``: returns (u, cost, initial cost, iterations, evaluations, stalled)."""
    m = u0.shape[0]
    u = u0.copy()
    c = cost(u, angle, velocity, ref, u_d, q, r, s, p)
    c_init = c
    u_prev = np.empty(m)
    for j in range(m):
        v = u[j]
        u_prev[j] = v + (v * eta if v != 0.0 else eta)
    c_prev = cost(u_prev, angle, velocity, ref, u_d, q, r, s, p)
    evals = 2
    gamma = gamma0
    stalled = False
    k = 0
    slope = np.empty(m)
    step = np.empty(m)
    u_trial = np.empty(m)  # three buffers rotate between u, u_prev and the trial point
    for k in range(1, iterations + 1):
        dc = c - c_prev
        for j in range(m):
            slope[j] = dc / (u[j] - u_prev[j]) if u[j] != u_prev[j] else 0.0
        if k <= newton:
            for j in range(m):
                step[j] = c / slope[j] if slope[j] != 0.0 else 0.0
        else:
            ss = 0.0
            for j in range(m):
                ss += slope[j] * slope[j]
            scale = c / (ss + lam)
            for j in range(m):
                step[j] = slope[j] * scale
        moved = False
        for j in range(m):
            if step[j] != 0.0:
                moved = True
        if not moved:
            stalled = True
            break
        for j in range(m):
            u_trial[j] = u[j] - gamma * step[j]
        c_trial = cost(u_trial, angle, velocity, ref, u_d, q, r, s, p)
        evals += 1
        if c_trial < c:
            u_prev, u, u_trial = u, u_trial, u_prev
            c_prev, c = c, c_trial
            gamma = min(2.0 * gamma, 1.0)
        else:
            u_prev, u_trial = u_trial, u_prev
            c_prev = c_trial
            gamma *= 0.5
    return u, c, c_init, k, evals, stalled
