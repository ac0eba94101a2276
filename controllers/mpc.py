"""The MPC controller: initial horizon, solver and receding-horizon bookkeeping."""

from __future__ import annotations

import time

import numpy as np

from controllers.initial_horizon import initial_horizon
from controllers.mpc_problem import MPCProblem, Stage
from controllers.mpc_solver import PaperSolver, SolveResult


class MPCController:
    """Receding-horizon MPC of Section 2: solve, apply u_1, repeat every ``problem.plant.dt``.

    Args:
        problem: the cost (eqs. 5-7) and prediction model.
        solver: anything with ``solve(problem, stage, u0) -> SolveResult``.
        alpha: saturation gain of the initial horizon (eq. 10) [-].
        hold_last: initial-horizon option, see ``initial_horizon``.
    """

    def __init__(
        self,
        problem: MPCProblem,
        solver: PaperSolver | None = None,
        alpha: float = 0.65,
        hold_last: bool = True,
    ) -> None:
        self.problem = problem
        self.solver = solver or PaperSolver()
        self.alpha = float(alpha)
        self.hold_last = bool(hold_last)
        self.last: SolveResult | None = None

    @property
    def dt(self) -> float:
        """Control and prediction period [s]."""
        return self.problem.plant.dt

    def reset(self) -> None:
        """Forget the previous solve."""
        self.last = None

    def step(self, angle: float, velocity: float, ref: np.ndarray, u_d: float = 0.0) -> float:
        """One MPC update.

        Args:
            angle: estimated angle [rad].
            velocity: estimated velocity [rad/s].
            ref: desired angles at ``t + i dt``, i = 1..N [rad].
            u_d: disturbance estimate from the ESO [N m]; 0 without one.

        Returns:
            The ankle torque u_1 [N m]; the actuator applies ``u_1 - u_d``.
        """
        stage = Stage(angle=float(angle), velocity=float(velocity), ref=ref, u_d=float(u_d))
        u0 = initial_horizon(
            self.problem.plant,
            stage.angle,
            stage.velocity,
            ref,
            self.problem.m,
            self.alpha,
            self.hold_last,
        )
        self.last = self.solver.solve(self.problem, stage, u0)
        return float(self.last.u[0])


class CompiledMPCController(MPCController):
    """The same MPC with the initial horizon and the paper's solver in compiled kernels.

    ``controllers.mpc_kernel`` repeats the reference arithmetic operation for operation; the
    result object is the same. Needs numba (the kernels are compiled once and cached).

    Args:
        problem: the cost and prediction model.
        solver: a ``PaperSolver`` whose settings the kernel uses.
        torque_map: the ``FourBarTorqueMap`` behind ``problem.ratio``.
        alpha: saturation gain of eq. 10 [-].
        hold_last: initial-horizon option.
    """

    def __init__(self, problem, solver, torque_map, alpha=0.65, hold_last=True) -> None:
        super().__init__(problem, solver, alpha, hold_last)
        from controllers import mpc_kernel

        self._k = mpc_kernel
        self._p = mpc_kernel.pack_params(problem, torque_map)
        self._q, self._r, self._s = problem.q, problem.r, problem.s
        sv = self.solver
        self._settings = (sv.iterations, sv.newton_iterations, sv.eta, sv.lam, sv.gamma0)
        # Load (or compile) the kernels now, as a device would before entering its control
        # loop, so that the first timed solve is not numba's start-up. Pure functions: no
        # state is left behind.
        self.step(0.0, 0.0, np.zeros(problem.n))
        self.last = None

    def step(self, angle: float, velocity: float, ref: np.ndarray, u_d: float = 0.0) -> float:
        """One MPC update (see ``MPCController.step``)."""
        t0 = time.perf_counter()
        k, p = self._k, self._p
        if ref.dtype != np.float64 or not ref.flags.c_contiguous:
            ref = np.ascontiguousarray(ref, dtype=np.float64)
        u0 = k.initial_horizon(angle, velocity, ref, self.problem.m, self.alpha,
                               self.hold_last, p)  # fmt: skip
        u, c, c0, it, ev, stalled = k.solve_paper(
            u0, angle, velocity, ref, u_d, self._q, self._r, self._s, p, *self._settings
        )
        self.last = SolveResult(
            u=u,
            cost=c,
            initial_cost=c0,
            iterations=it,
            evaluations=ev,
            status="stalled" if stalled else "max_iterations",
            solve_time_s=time.perf_counter() - t0,
        )
        return float(u[0])
