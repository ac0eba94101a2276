"""The paper's reported numbers (DeBoer, Hosseini, Rossa 2023), for side-by-side reports."""

from __future__ import annotations

CONTROLLERS_TABLE1 = (
    "MPC",
    "MPC+ESO",
    "MPC+ESO PME1",
    "MPC+ESO PME2",
    "PD",
    "PD+ESO",
    "PD+ESO PME1",
    "PD+ESO PME2",
)
DISTURBANCES_TABLE1 = ("none", "gait", "sine")

# Table 1: simulation RMSE of the ankle angle [rad] (printed in 1e-3 rad).
_T1 = {
    "MPC": (2.09, 336, 540),
    "MPC+ESO": (1.80, 9.74, 8.36),
    "MPC+ESO PME1": (3.29, 11.0, 9.30),
    "MPC+ESO PME2": (1.56, 9.54, 7.38),
    "PD": (5.20, 142, 166),
    "PD+ESO": (5.16, 11.5, 9.52),
    "PD+ESO PME1": (5.46, 11.7, 9.68),
    "PD+ESO PME2": (4.96, 11.3, 9.41),
}
TABLE1_RMSE_RAD: dict[tuple[str, str], float] = {
    (c, d): v * 1e-3
    for c, vals in _T1.items()
    for d, v in zip(DISTURBANCES_TABLE1, vals, strict=True)
}

# Computation time on an Intel Core2 Quad 2.5 GHz in C++ (Section 4) [us].
TIMING_US = {
    "mpc": {"mean": 99.29, "std": 70.66, "max": 396.9},
    "eso": {"mean": 42.8, "std": 3.7, "max": 89.5},
    "pd": {"mean": 0.34, "std": 0.08, "max": 0.7},
}

# Section 3: settling times of a 0.1 rad step [s].
PD_SETTLING_S = 0.054
MPC_SETTLING_S = 0.127

# Table 2: test stand, trajectory over 3.3 s. RMSE [rad] and average current [A].
DISTURBANCES_TABLE2 = ("none", "light", "medium", "heavy")
CONTROLLERS_TABLE2 = ("MPC+ESO", "PD+ESO")
_T2 = {  # disturbance: (rmse MPC+ESO, rmse PD+ESO, current MPC+ESO, current PD+ESO)
    "none": (89.4e-3, 70.6e-3, 0.484, 0.467),
    "light": (95.4e-3, 86.9e-3, 0.432, 0.427),
    "medium": (97.5e-3, 90.0e-3, 0.446, 0.448),
    "heavy": (106.2e-3, 105.5e-3, 0.528, 0.648),
}
TABLE2: dict[tuple[str, str, str], float] = {}
for _d, (_rm, _rp, _im, _ip) in _T2.items():
    TABLE2[("rmse_rad", "MPC+ESO", _d)] = _rm
    TABLE2[("rmse_rad", "PD+ESO", _d)] = _rp
    TABLE2[("mean_abs_current_a", "MPC+ESO", _d)] = _im
    TABLE2[("mean_abs_current_a", "PD+ESO", _d)] = _ip

# Section 4: peak spring torques [N m] and the dorsiflexion limit without disturbance [rad].
PEAK_SPRING_TORQUE_NM = {"light": 16.7, "medium": 27.94, "heavy": 31.54}
DORSIFLEXION_LIMIT_RAD = 0.174
MOTOR_DELAY_S = 0.090
