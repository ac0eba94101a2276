"""The MPC's optimisation problem: eqs. 5-7 over a prediction horizon N and control horizon M."""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from controllers.linear_plant import LinearAnklePlant


def ramp_weights(end_weight: float, length: int, step: float, rising: bool) -> np.ndarray:
    """Linearly ramped diagonal weights (Section 3).

    The weight changes by ``step * end_weight`` per index: Q falls from 10 to 2.5 over N = 5
    and R, S rise to their end weight over M = 3, with ``step = 0.1875``.

    Args:
        end_weight: weight at the heavy end of the ramp [cost unit / signal unit^2].
        length: number of weights [-].
        step: change per index as a fraction of ``end_weight`` [-].
        rising: True for R and S (heaviest last), False for Q (heaviest first).

    Returns:
        The weights, shape (length,).
    """
    w = end_weight * (1.0 - step * np.arange(length))
    return w[::-1].copy() if rising else w


@dataclass(frozen=True)
class Stage:
    """What the MPC knows at one solve.

    Attributes:
        angle: estimated ankle angle [rad].
        velocity: estimated ankle velocity [rad/s].
        ref: desired angles at the N prediction instants ``t + i dt``, i = 1..N [rad].
        u_d: disturbance estimate, held over the horizon [N m]; 0 without an ESO.
    """

    angle: float
    velocity: float
    ref: np.ndarray
    u_d: float = 0.0

    @property
    def ref_list(self) -> list[float]:
        """``ref`` as Python floats, computed once per stage (the cost's hot loop reads it)."""
        cached = self.__dict__.get("_ref_list")
        if cached is None:
            cached = [float(v) for v in self.ref]
            object.__setattr__(self, "_ref_list", cached)
        return cached


class MPCProblem:
    """Cost of eq. 5 for a control sequence ``u`` of length M.

    ``C(u) = sum_i Q_i (th_d,i - th_i)^2 + sum_j R_j u_j^2 + sum_j S_j C_a(u_m,j)`` with
    ``C_a = (|u_m| - u_m_max)^2`` outside the recommended range (eq. 6) and
    ``u_m,j = (u_j - u_d) * ratio(th_{j-1})`` (eq. 7) at the angle where u_j starts to act.

    Decisions (docs/decisions.md): the penalty is weighted once (``penalty_power=1``), not
    squared again; the prediction is the compensated nominal model driven by u alone,
    because ``-u_d`` cancels the disturbance the ESO has estimated; u_M is held from step M
    to N.

    Args:
        plant: prediction model, whose ``dt`` is the prediction step [s].
        horizon_n: prediction horizon N [-].
        horizon_m: control horizon M <= N [-].
        q: tracking weights, shape (N,) [1/rad^2].
        r: control weights, shape (M,) [1/(N m)^2].
        s: penalty weights, shape (M,) [1/(N m)^2].
        u_m_max: recommended gearbox-output torque [N m].
        ratio: ankle angle [rad] -> u_m / u_a [-], vectorised (eq. 7).
        ratio_scalar: the same map for one float, used by the fast ``cost``; defaults to
            ``ratio`` called on a float.
        penalty_power: 1 weighs C_a once; 2 squares it again (the literal ``||C_a||_S^2``).
        ratio_bound: an upper bound of ``|ratio|`` [-] (``FourBarTorqueMap.ratio_bound``);
            where ``|u_j - u_d|`` times it is within ``u_m_max`` the penalty is zero, and the
            fast ``cost`` skips the four-bar. The default, inf, never skips.
    """

    def __init__(
        self,
        plant: LinearAnklePlant,
        horizon_n: int,
        horizon_m: int,
        q: np.ndarray,
        r: np.ndarray,
        s: np.ndarray,
        u_m_max: float,
        ratio: Callable[[np.ndarray], np.ndarray],
        penalty_power: int = 1,
        ratio_scalar: Callable[[float], float] | None = None,
        ratio_bound: float = math.inf,
    ) -> None:
        if not 1 <= horizon_m <= horizon_n:
            raise ValueError(f"need 1 <= M <= N, got M={horizon_m}, N={horizon_n}")
        self.plant = plant
        self.n = int(horizon_n)
        self.m = int(horizon_m)
        self.q = np.asarray(q, dtype=float)
        self.r = np.asarray(r, dtype=float)
        self.s = np.asarray(s, dtype=float)
        if self.q.shape != (self.n,) or self.r.shape != (self.m,) or self.s.shape != (self.m,):
            raise ValueError("weight shapes must be Q (N,), R (M,), S (M,)")
        self.u_m_max = float(u_m_max)
        self.ratio = ratio
        self.penalty_power = int(penalty_power)
        self.ratio_scalar = ratio_scalar or (lambda th: float(ratio(th)))
        self.ratio_bound = float(ratio_bound)
        self._q = self.q.tolist()
        self._r = self.r.tolist()
        self._s = self.s.tolist()

    def predict(self, u: np.ndarray, stage: Stage) -> tuple[np.ndarray, np.ndarray]:
        """Predicted angles.

        Returns:
            ``(angles_end, angles_start)``: angle at the end of each of the N steps, and the
            angle at the start of each of the M control steps [rad].
        """
        step = self.plant.step
        th, om = stage.angle, stage.velocity
        ends = np.empty(self.n)
        starts = np.empty(self.m)
        for i in range(self.n):
            ui = float(u[i]) if i < self.m else float(u[-1])
            if i < self.m:
                starts[i] = th
            th, om = step(th, om, ui)
            ends[i] = th
        return ends, starts

    def motor_torque(self, u: np.ndarray, stage: Stage, starts: np.ndarray) -> np.ndarray:
        """Eq. 7 along the control horizon [N m]."""
        return (np.asarray(u) - stage.u_d) * self.ratio(starts)

    def penalty(self, u_m: np.ndarray) -> np.ndarray:
        """Eq. 6 per control step [(N m)^2, or (N m)^4 with penalty_power=2]."""
        excess = np.maximum(np.abs(u_m) - self.u_m_max, 0.0)
        return (excess * excess) ** self.penalty_power

    def cost(self, u: np.ndarray, stage: Stage) -> float:
        """Eq. 5 [-], in plain float arithmetic; ``cost_reference`` is the array form."""
        a00, a01, a10, a11 = self.plant._a
        b0, b1 = self.plant._b
        q, r, s, umax, ratio = self._q, self._r, self._s, self.u_m_max, self.ratio_scalar
        rmax = self.ratio_bound
        ref = stage.ref_list
        u_d = stage.u_d
        uu = u.tolist() if isinstance(u, np.ndarray) else u
        m = self.m
        th, om = stage.angle, stage.velocity
        total = 0.0
        ui = 0.0
        for i in range(self.n):
            if i < m:
                ui = uu[i]
                total += r[i] * ui * ui
                # exact shortcut: with |ratio| <= rmax the penalty is 0, skip the four-bar
                excess = 0.0 if abs(ui - u_d) * rmax <= umax else abs((ui - u_d) * ratio(th)) - umax
                if excess > 0.0:
                    pen = excess * excess
                    total += s[i] * (pen * pen if self.penalty_power == 2 else pen)
            th, om = a00 * th + a01 * om + b0 * ui, a10 * th + a11 * om + b1 * ui
            e = ref[i] - th
            total += q[i] * e * e
        return total

    def cost_reference(self, u: np.ndarray, stage: Stage) -> float:
        """Eq. 5 [-] from the array helpers ``predict``, ``motor_torque`` and ``penalty``."""
        ends, starts = self.predict(u, stage)
        err = stage.ref - ends
        c_track = float(self.q @ (err * err))
        c_ctrl = float(self.r @ (u * u))
        c_pen = float(self.s @ self.penalty(self.motor_torque(u, stage, starts)))
        return c_track + c_ctrl + c_pen
