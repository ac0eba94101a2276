"""The paper's MPC solver: z Newton-Raphson then x - z Gauss-Newton steps (eqs. 11-14, Fig. 6)."""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from controllers.mpc_problem import MPCProblem, Stage


@dataclass(frozen=True)
class SolveResult:
    """Outcome of one MPC solve.

    Attributes:
        u: the best control sequence found, shape (M,) [N m].
        cost: its cost [-].
        initial_cost: cost of the initial guess [-].
        iterations: iterations run [-].
        evaluations: cost evaluations, the shift of eq. 14 included [-].
        status: "max_iterations", or "stalled" when the secant slope vanished.
        solve_time_s: wall time of the solve [s].
    """

    u: np.ndarray
    cost: float
    initial_cost: float
    iterations: int
    evaluations: int
    status: str
    solve_time_s: float


class PaperSolver:
    """Secant Newton-Raphson / Gauss-Newton with the variable step of eq. 13.

    * eq. 14: ``L_k = (c_k - c_{k-1}) / (u_k - u_{k-1})`` element by element (a secant slope
      per decision variable; 0 where an element did not move). The first slope comes from
      the shifted guess ``u_{-1} = u_0 (1 + eta)``; elements that are exactly 0 are shifted
      by ``eta`` [N m] instead, since the multiplicative shift cannot move them.
    * eq. 11 (Newton-Raphson, the first z iterations): ``u - gamma c / L`` element-wise;
      the minus sign is NOTES.md correction 4 (a step towards the root of c).
    * eq. 12 (Gauss-Newton, the rest): ``u - gamma L c / (|L|^2 + lambda)``, which is
      ``(L L^T + lambda I)^-1 L c`` for a rank-one ``L L^T``.
    * eq. 13: gamma doubles (capped at 1) after a step that lowers the cost and halves
      after one that raises it. A step that raises the cost is not taken, but its point
      feeds the next secant slope, so the search turns round.

    The returned sequence is the best evaluated, so its cost never exceeds the initial
    guess's.

    Args:
        iterations: total iterations x [-]; the paper's 50.
        newton_iterations: Newton-Raphson iterations z [-]; the paper's 2.
        eta: relative shift of the first secant [-].
        lam: Gauss-Newton regulariser lambda [-].
        gamma0: initial step scale [-].
    """

    def __init__(
        self,
        iterations: int = 50,
        newton_iterations: int = 2,
        eta: float = 1e-3,
        lam: float = 1e-12,
        gamma0: float = 1.0,
    ) -> None:
        self.iterations = int(iterations)
        self.newton_iterations = int(newton_iterations)
        self.eta = float(eta)
        self.lam = float(lam)
        self.gamma0 = float(gamma0)

    def solve(self, problem: MPCProblem, stage: Stage, u0: np.ndarray) -> SolveResult:
        """Minimise ``problem.cost`` from the initial guess u0 [N m].

        The loop runs on Python floats: for M = 3, numpy's per-call overhead would cost
        more than the arithmetic.
        """
        t0 = time.perf_counter()
        cost = problem.cost
        u = [float(v) for v in u0]
        m = len(u)
        c = cost(u, stage)
        c_init = c
        u_prev = [v + (v * self.eta if v != 0.0 else self.eta) for v in u]
        c_prev = cost(u_prev, stage)
        evals = 2
        gamma = self.gamma0
        lam = self.lam
        status = "max_iterations"
        k = 0
        for k in range(1, self.iterations + 1):
            dc = c - c_prev
            slope = [dc / (u[j] - u_prev[j]) if u[j] != u_prev[j] else 0.0 for j in range(m)]
            if k <= self.newton_iterations:
                step = [c / sj if sj != 0.0 else 0.0 for sj in slope]
            else:
                scale = c / (sum(sj * sj for sj in slope) + lam)
                step = [sj * scale for sj in slope]
            if not any(step):
                status = "stalled"
                break
            u_trial = [u[j] - gamma * step[j] for j in range(m)]
            c_trial = cost(u_trial, stage)
            evals += 1
            if c_trial < c:
                u_prev, c_prev = u, c
                u, c = u_trial, c_trial
                gamma = min(2.0 * gamma, 1.0)
            else:
                u_prev, c_prev = u_trial, c_trial
                gamma *= 0.5
        return SolveResult(
            u=np.array(u),
            cost=c,
            initial_cost=c_init,
            iterations=k,
            evaluations=evals,
            status=status,
            solve_time_s=time.perf_counter() - t0,
        )
