"""Extended state observer (ESO) of the paper's eqs. 3-4, with the NOTES.md corrections.

Sign convention (decision, see docs/decisions.md, "ESO sign and stiffness"):

* the plant is ``J th'' + B th' + K th = tau_a + tau_dist``, where ``tau_a`` is the torque
  the actuator applies and ``tau_dist`` the unknown external torque (positive in the
  dorsiflexion direction, like the angle);
* the observer's third state ``z3`` estimates the lumped unknown acceleration, so
  ``u_d = J z3`` estimates ``tau_dist`` plus any torque from plant modelling error;
* the controller compensates with ``tau_a = u - u_d`` (the paper's ``u - u_d``), so the
  compensated loop behaves like the nominal model ``J th'' + B th' + K th = u``.

Eq. 3 as printed leaves the stiffness term ``K th`` out of the observer model, which makes
``u_d`` absorb ``-K th`` and the compensated loop lose its stiffness, while the MPC's
prediction keeps K. ``include_stiffness=True`` (the default) puts ``-K z1`` into the
observer model so the observer and the MPC share one model; ``False`` is eq. 3 as printed.
"""

from __future__ import annotations

import math

import numpy as np


def fal(e: float, alpha: float, delta: float) -> float:
    """Han's non-linear gain (eq. 4, with the ``d -> delta`` correction).

    Args:
        e: error [any unit].
        alpha: exponent in [0, 1]; 1 makes the function the identity.
        delta: half-width of the linear zone around zero [unit of e].

    Returns:
        ``e / delta**(1-alpha)`` inside the linear zone, ``|e|**alpha sign(e)`` outside.
    """
    if alpha == 1.0:
        return e
    if abs(e) <= delta:
        return e / delta ** (1.0 - alpha)
    return math.copysign(abs(e) ** alpha, e)


def bandwidth_gains(omega0: float) -> tuple[float, float, float]:
    """Observer gains for a triple pole at ``-omega0`` (NOTES.md correction 2).

    Args:
        omega0: observer bandwidth [rad/s]; the paper places the pole at -100.

    Returns:
        ``(beta1, beta2, beta3) = (3 w0, 3 w0^2, w0^3)`` [1/s, 1/s^2, 1/s^3].
    """
    return 3.0 * omega0, 3.0 * omega0**2, omega0**3


class ExtendedStateObserver:
    """Third-order ESO for the 1-DOF ankle, integrated by forward Euler at its own rate.

    Args:
        inertia: nominal J [kg m^2].
        damping: nominal B [N m s / rad].
        stiffness: nominal K [N m / rad].
        dt: update period [s]; the paper runs the ESO at 200 Hz (0.005 s).
        omega0: observer bandwidth [rad/s] (pole at -omega0).
        alphas: fal exponents (alpha1, alpha2, alpha3) [-]; (1, 1, 1) is the linear ESO.
        delta: fal linear-zone half-width [rad]; the paper's 0.001.
        include_stiffness: put ``-K z1`` into the observer model (see module docstring).
        substeps: Euler sub-steps per update [-]; 1 is the plain discrete observer.
    """

    def __init__(
        self,
        inertia: float,
        damping: float,
        stiffness: float,
        dt: float,
        omega0: float = 100.0,
        alphas: tuple[float, float, float] = (1.0, 1.0, 1.0),
        delta: float = 0.001,
        include_stiffness: bool = True,
        substeps: int = 1,
    ) -> None:
        self.inertia = float(inertia)
        self.damping = float(damping)
        self.stiffness = float(stiffness) if include_stiffness else 0.0
        self.dt = float(dt)
        self.betas = bandwidth_gains(omega0)
        self.alphas = tuple(float(a) for a in alphas)
        self.delta = float(delta)
        self.substeps = int(substeps)
        self.linear = self.alphas == (1.0, 1.0, 1.0)  # fal is then the identity
        self._z = [0.0, 0.0, 0.0]

    def reset(self, angle: float = 0.0, velocity: float = 0.0, u_d: float = 0.0) -> None:
        """Start the observer at a known state.

        Args:
            angle: initial angle estimate [rad].
            velocity: initial velocity estimate [rad/s].
            u_d: initial disturbance estimate [N m].
        """
        self._z = [float(angle), float(velocity), float(u_d) / self.inertia]

    @property
    def state(self) -> tuple[float, float, float]:
        """Observer state ``(z1, z2, z3)`` as floats (cheap, for the loop)."""
        z1, z2, z3 = self._z
        return z1, z2, z3

    @state.setter
    def state(self, z) -> None:
        """Set ``(z1, z2, z3)`` [rad, rad/s, rad/s^2] (as a compiled copy of ``update`` does)."""
        self._z = [float(z[0]), float(z[1]), float(z[2])]

    @property
    def z(self) -> np.ndarray:
        """Observer state ``(z1, z2, z3)`` [rad, rad/s, rad/s^2]."""
        return np.array(self._z)

    @property
    def u_d(self) -> float:
        """Estimated disturbance torque ``J z3`` [N m] (positive in the dorsiflexion sense)."""
        return self.inertia * self._z[2]

    def update(self, angle: float, tau_a: float) -> float:
        """Advance the observer by one period (forward Euler, ``substeps`` times).

        Args:
            angle: measured ankle angle [rad].
            tau_a: actuator torque applied over the past period, ``u - u_d`` [N m].

        Returns:
            The new disturbance estimate ``u_d`` [N m].
        """
        z1, z2, z3 = self._z
        b1, b2, b3 = self.betas
        h = self.dt / self.substeps
        inv_j = 1.0 / self.inertia
        damping, stiffness = self.damping, self.stiffness
        if self.linear:
            for _ in range(self.substeps):
                e = angle - z1
                dz1 = z2 + b1 * e
                dz2 = z3 + (tau_a - damping * z2 - stiffness * z1) * inv_j + b2 * e
                dz3 = b3 * e
                z1 += h * dz1
                z2 += h * dz2
                z3 += h * dz3
        else:
            a1, a2, a3 = self.alphas
            delta = self.delta
            for _ in range(self.substeps):
                e = angle - z1
                dz1 = z2 + b1 * fal(e, a1, delta)
                dz2 = z3 + (tau_a - damping * z2 - stiffness * z1) * inv_j + b2 * fal(e, a2, delta)
                dz3 = b3 * fal(e, a3, delta)
                z1 += h * dz1
                z2 += h * dz2
                z3 += h * dz3
        self._z = [z1, z2, z3]
        return self.inertia * z3
