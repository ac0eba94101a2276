"""The MPC's prediction model: eq. 1 discretised exactly with a zero-order hold."""

from __future__ import annotations

import numpy as np
from scipy.linalg import expm


class LinearAnklePlant:
    """``J th'' + B th' + K th = u`` sampled with a zero-order hold on u.

    The state matrix is ``[[0, 1], [-K/J, -B/J]]`` (NOTES.md correction 1: the paper's
    eq. 2 swaps the two entries of the second row).

    Args:
        inertia: J [kg m^2].
        damping: B [N m s / rad].
        stiffness: K [N m / rad].
        dt: sample period [s].
    """

    def __init__(self, inertia: float, damping: float, stiffness: float, dt: float) -> None:
        self.inertia = float(inertia)
        self.damping = float(damping)
        self.stiffness = float(stiffness)
        self.dt = float(dt)
        a = np.array([[0.0, 1.0], [-stiffness / inertia, -damping / inertia]])
        b = np.array([0.0, 1.0 / inertia])
        # Van Loan: expm([[A, B], [0, 0]] dt) = [[Ad, Bd], [0, 1]].
        aug = np.zeros((3, 3))
        aug[:2, :2] = a
        aug[:2, 2] = b
        phi = expm(aug * dt)
        self.ad = phi[:2, :2].copy()
        self.bd = phi[:2, 2].copy()
        # Scalars for the hot loop of the MPC cost.
        self._a = tuple(float(v) for v in self.ad.ravel())
        self._b = (float(self.bd[0]), float(self.bd[1]))

    def step(self, angle: float, velocity: float, u: float) -> tuple[float, float]:
        """Advance one sample period with constant torque u.

        Args:
            angle: [rad].
            velocity: [rad/s].
            u: torque held over the period [N m].

        Returns:
            ``(angle, velocity)`` one period later [rad, rad/s].
        """
        a00, a01, a10, a11 = self._a
        b0, b1 = self._b
        return a00 * angle + a01 * velocity + b0 * u, a10 * angle + a11 * velocity + b1 * u
