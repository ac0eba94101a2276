"""Discrete PD comparator of the paper's Section 3 (1 kHz, Kp = 200, Kd = 4)."""

from __future__ import annotations


class PDController:
    """``u = Kp (th_d - th) + Kd (th_d' - th')``.

    Args:
        kp: proportional gain [N m / rad]; the paper's 200.
        kd: derivative gain [N m s / rad]; the paper's 4.
    """

    def __init__(self, kp: float = 200.0, kd: float = 4.0) -> None:
        self.kp = float(kp)
        self.kd = float(kd)

    def reset(self) -> None:
        """The PD law has no internal state; kept for the common controller interface."""

    def step(self, ref: float, ref_vel: float, angle: float, velocity: float) -> float:
        """One PD update.

        Args:
            ref: desired angle [rad].
            ref_vel: desired velocity [rad/s].
            angle: measured angle [rad].
            velocity: measured velocity [rad/s].

        Returns:
            Ankle torque command u [N m].
        """
        return self.kp * (ref - angle) + self.kd * (ref_vel - velocity)
