"""An exact solver for the paper's MPC cost: Gauss-Newton with analytic derivatives.

Eq. 5 is a sum of squares: tracking residuals ``sqrt(Q_i) (th_d,i - th_i)`` and control
residuals ``sqrt(R_j) u_j``, both linear in u through the ZOH model, and penalty residuals
``sqrt(S_j) max(|u_m,j| - u_m_max, 0)`` with ``u_m,j = (u_j - u_d) ratio(th_{j-1})``. Their
Jacobian is analytic (the four-bar's ``d ratio / d theta`` by a central difference of the
closed-form map). Gauss-Newton steps with a backtracking line search run until the
gradient vanishes, which is the optimum the paper's fixed 50 secant iterations approach.
Used to measure the paper solver's optimality gap.
"""

from __future__ import annotations

import time

import numpy as np

from controllers.mpc_problem import MPCProblem, Stage
from controllers.mpc_solver import SolveResult


def _influence(problem: MPCProblem) -> np.ndarray:
    """``G[i, j] = d th_i / d u_j``: angle at the end of step i per unit of u_j [rad / N m]."""
    ad, bd = problem.plant.ad, problem.plant.bd
    n, m = problem.n, problem.m
    g = np.zeros((n, m))
    for j in range(m):
        x = np.zeros(2)
        for i in range(n):
            held = j == m - 1 and i >= m - 1  # u_M is held to the end of the horizon
            x = ad @ x + bd * (1.0 if (i == j or held) else 0.0)
            g[i, j] = x[0]
    return g


class ExactSolver:
    """Gauss-Newton with analytic Jacobians and backtracking, to a vanishing gradient.

    Args:
        max_iterations: Gauss-Newton iterations at most [-].
        tol: stop when the gradient's infinity norm is below this [1/N m].
    """

    def __init__(self, max_iterations: int = 100, tol: float = 1e-12) -> None:
        self.max_iterations = int(max_iterations)
        self.tol = float(tol)

    def _residuals(self, problem: MPCProblem, stage: Stage, u: np.ndarray, g: np.ndarray, w):
        ends, starts = problem.predict(u, stage)
        m = problem.m
        sq, sr, ss, diag_sr = w
        res = [sq * (stage.ref - ends), sr * u]
        jac = [-sq[:, None] * g, diag_sr]
        ratio = problem.ratio(starts)
        h = 1e-6
        dratio = (problem.ratio(starts + h) - problem.ratio(starts - h)) / (2 * h)
        um = (u - stage.u_d) * ratio
        excess = np.abs(um) - problem.u_m_max
        pen = np.zeros(m)
        jpen = np.zeros((m, m))
        for j in range(m):
            if excess[j] > 0.0:
                pen[j] = ss[j] * excess[j]
                dum = np.zeros(m)
                dum[j] = ratio[j]
                if j > 0:  # th_{j-1} is the end of step j-1
                    dum += (u[j] - stage.u_d) * dratio[j] * g[j - 1]
                jpen[j] = ss[j] * np.sign(um[j]) * dum
        res.append(pen)
        jac.append(jpen)
        return np.concatenate(res), np.vstack(jac)

    def solve(self, problem: MPCProblem, stage: Stage, u0: np.ndarray) -> SolveResult:
        """Minimise ``problem.cost_reference`` (eq. 5) from u0 [N m]."""
        if problem.penalty_power != 1:
            raise ValueError("the exact solver handles the penalty weighted once (D3)")
        t0 = time.perf_counter()
        g = _influence(problem)  # d(angle ends)/du, fixed for the solve
        sr = np.sqrt(problem.r)
        w = (np.sqrt(problem.q), sr, np.sqrt(problem.s), np.diag(sr))  # the weights' roots
        u = np.array(u0, dtype=float)
        c = problem.cost_reference(u, stage)
        c_init = c
        status = "max_iterations"
        k = 0
        evals = 1
        for k in range(1, self.max_iterations + 1):  # noqa: B007 - k is reported
            r, jac = self._residuals(problem, stage, u, g, w)
            grad = jac.T @ r
            if np.max(np.abs(grad)) < self.tol:
                status = "converged"
                break
            step = np.linalg.lstsq(jac, -r, rcond=None)[0]
            t = 1.0
            while True:
                trial = u + t * step
                c_trial = problem.cost_reference(trial, stage)
                evals += 1
                if c_trial <= c or t < 1e-12:
                    break
                t *= 0.5
            if c_trial > c:
                status = "converged"  # no descent left along the Gauss-Newton direction
                break
            converged = c - c_trial <= 1e-15 * max(c, 1e-300)
            u, c = trial, c_trial
            if converged:
                status = "converged"
                break
        return SolveResult(
            u=u,
            cost=c,
            initial_cost=c_init,
            iterations=k,
            evaluations=evals,
            status=status,
            solve_time_s=time.perf_counter() - t0,
        )
