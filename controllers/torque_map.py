"""Eq. 7: the DN-SEA's crank-rocker four-bar, which maps ankle torque to motor torque.

Plane of the mechanism: x anterior, z up, ankle pivot at the origin, angles measured
counter-clockwise from +x. The rocker (link c) is fixed to the foot bed, so its absolute
angle is ``psi = psi0 + theta`` with ``theta`` the ankle angle (dorsiflexion positive). The
crank (link a) turns on the gearbox output at ``crank_pivot``; the coupler (link b) joins
the two tips.

With a rigid coupler, a tension F along b gives the crank torque ``F a sin(th_b - phi)`` and
the rocker torque ``-F c sin(th_b - psi)``, so statics gives

    u_m = u_a * a sin(th_b - phi) / (c sin(th_b - psi)),

which is the paper's ``a cos(th_m - th_b) / (c sin(th - th_b))`` up to sign, with the motor
angle measured from the crank's normal (``th_m = phi + pi/2``) and ``th = psi``. The map
is also the virtual-work ratio ``d psi / d phi``, which the tests check.
"""

from __future__ import annotations

import math

import numpy as np


class FourBarTorqueMap:
    """Kinematics and static torque ratio of the DN-SEA four-bar (rigid coupler).

    Args:
        crank: crank length a [m].
        coupler: coupler length b (unloaded) [m].
        rocker: rocker length c [m].
        crank_pivot: gearbox-output axis (x, z) relative to the ankle axis [m].
        rocker_angle0: absolute rocker angle psi0 at zero ankle angle [rad].
        branch: +1 or -1, which of the two assembly modes [-].
        theta_limits: ankle range (lo, hi) [rad] over which ``ratio`` is evaluated; angles
            outside are clamped to it, so a prediction that leaves the mechanism's range
            still gets a finite, continuous penalty.
    """

    def __init__(
        self,
        crank: float,
        coupler: float,
        rocker: float,
        crank_pivot: tuple[float, float],
        rocker_angle0: float,
        branch: int = 1,
        theta_limits: tuple[float, float] = (-np.inf, np.inf),
    ) -> None:
        self.a = float(crank)
        self.b = float(coupler)
        self.c = float(rocker)
        self.pivot = (float(crank_pivot[0]), float(crank_pivot[1]))
        self.psi0 = float(rocker_angle0)
        self.branch = 1.0 if branch >= 0 else -1.0
        self.theta_limits = (float(theta_limits[0]), float(theta_limits[1]))

    def solve(self, theta, coupler=None):
        """Close the loop for ankle angle(s) theta [rad], optionally with another coupler length.

        Args:
            theta: ankle angle(s) [rad].
            coupler: coupler length(s) [m]; the unloaded b when None.

        Returns:
            ``(phi, theta_b, crank_tip, rocker_tip)``: crank angle [rad], coupler angle
            (crank tip to rocker tip) [rad], and the two tips' (x, z) [m], shape (..., 2).
        """
        theta = np.asarray(theta, dtype=float)
        psi = self.psi0 + theta
        q = np.stack([self.c * np.cos(psi), self.c * np.sin(psi)], axis=-1)
        pivot = np.asarray(self.pivot)
        dvec = q - pivot
        dist = np.hypot(dvec[..., 0], dvec[..., 1])
        ex = dvec / dist[..., None]
        ey = np.stack([-ex[..., 1], ex[..., 0]], axis=-1)
        b = self.b if coupler is None else np.asarray(coupler, dtype=float)
        along = (self.a**2 - b**2 + dist**2) / (2.0 * dist)
        # Where the loop cannot close, the toggle pose (crank along the line to the rocker
        # tip) is the nearest one; callers clamp angles to ``theta_limits`` before that.
        h2 = np.maximum(self.a**2 - along**2, 0.0)
        p = pivot + along[..., None] * ex + self.branch * np.sqrt(h2)[..., None] * ey
        crank_vec = p - pivot
        phi = np.arctan2(crank_vec[..., 1], crank_vec[..., 0])
        coupler_vec = q - p
        theta_b = np.arctan2(coupler_vec[..., 1], coupler_vec[..., 0])
        return phi, theta_b, p, q

    def ratio(self, theta):
        """Motor (gearbox-output) torque per unit ankle torque, ``u_m / u_a`` [-]."""
        theta = np.clip(theta, *self.theta_limits)
        phi, theta_b, _, _ = self.solve(theta)
        psi = self.psi0 + theta
        return self.a * np.sin(theta_b - phi) / (self.c * np.sin(theta_b - psi))

    def solve_scalar(self, theta: float, coupler: float | None = None):
        """``solve`` for one angle in plain float arithmetic: ``(phi, theta_b, psi)`` [rad]."""
        b = self.b if coupler is None else coupler
        psi = self.psi0 + theta
        qx, qz = self.c * math.cos(psi), self.c * math.sin(psi)
        dx, dz = qx - self.pivot[0], qz - self.pivot[1]
        dist = math.hypot(dx, dz)
        ex, ez = dx / dist, dz / dist
        along = (self.a * self.a - b * b + dist * dist) / (2.0 * dist)
        h = self.branch * math.sqrt(max(self.a * self.a - along * along, 0.0))
        px = self.pivot[0] + along * ex - h * ez
        pz = self.pivot[1] + along * ez + h * ex
        phi = math.atan2(pz - self.pivot[1], px - self.pivot[0])
        theta_b = math.atan2(qz - pz, qx - px)
        return phi, theta_b, psi

    def ratio_scalar(self, theta: float) -> float:
        """``ratio`` for one angle in plain float arithmetic (the MPC's hot path) [-]."""
        lo, hi = self.theta_limits
        theta = lo if theta < lo else hi if theta > hi else theta
        phi, theta_b, psi = self.solve_scalar(theta)
        return self.a * math.sin(theta_b - phi) / (self.c * math.sin(theta_b - psi))

    def ratio_bound(self) -> float:
        """An upper bound of ``|ratio|`` over the working range [-].

        1 % above the largest value on a dense grid (the map is smooth). A penalty term with
        ``|u - u_d| * ratio_bound() <= u_m_max`` is zero, so the MPC's cost can skip the
        four-bar there.
        """
        lo, hi = self.theta_limits
        lo, hi = max(lo, -np.pi), min(hi, np.pi)
        return 1.01 * float(np.max(np.abs(self.ratio(np.linspace(lo, hi, 20001)))))

    def ratio_paper_form(self, theta):
        """Eq. 7 exactly as printed, ``a cos(th_m - th_b) / (c sin(th - th_b))`` [-].

        Uses ``th_m = phi + pi/2`` and ``th = psi``; equals ``-ratio(theta)``.
        """
        phi, theta_b, _, _ = self.solve(theta)
        psi = self.psi0 + np.asarray(theta, dtype=float)
        return self.a * np.cos(phi + np.pi / 2 - theta_b) / (self.c * np.sin(psi - theta_b))

    def crank_angle(self, theta, coupler=None):
        """Crank angle phi [rad] that closes the loop at ankle angle theta [rad].

        Args:
            theta: ankle angle(s) [rad].
            coupler: coupler length(s) [m]; the unloaded b when None.
        """
        return self.solve(theta, coupler)[0]
