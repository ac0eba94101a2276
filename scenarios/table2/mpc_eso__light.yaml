# Table 2 of DeBoer et al. (2023): MPC+ESO on the test stand, light springs.
# `aafo-bench reproduce table2` compares with the paper (aafo_bench/paper.py).
name: t2_mpc_eso_light
seed: 0
duration_s: 6.6              # two strides of 3.3 s
plant:
  kind: stand
  springs: light             # 3.0 N/mm
  timestep_s: 0.00005        # 20 kHz: the motor position PD runs every step
  motor_delay_s: 0.09        # Fig. 11b
gait:
  period_s: 3.3              # the trajectory slowed to 3.3 s on the stand
  angle_range_rad: 0.57
  peak_moment_nm_per_kg: 1.35
reference:
  kind: gait
disturbance:
  kind: none                 # the springs are the disturbance
controller:
  kind: mpc
  rate_hz: 100.0
eso:
  enabled: true
  rate_hz: 200.0             # the device's rate; Han's fal is unstable there (docs/decisions.md D2)
  alphas: [1.0, 1.0, 1.0]
  omega0_rad_s: 100.0
replicates:                  # the paper's solver is chaotic: the mean of 192 runs (D20)
  count: 192                 # n keeps 3 sqrt(2) sd / sqrt(n) under 1 % (docs/table2.md)
metrics:
  settle_s: 3.3              # RMSE and currents over the second stride
  sample_hz: 500.0           # the device logs at 100 Hz; 500 Hz resolves the 3.3 s stride
# CI gates at 1.25x our value, 2 s.f. up, written by tools/expect_bounds.py from a fresh
# run (not tuned by hand); the values and the paper's are in docs/table2.md.
expect:
  rmse_rad: {max: 0.089}
  mean_abs_current_a: {max: 0.62}
  max_closure_error_m: {max: 1.0e-4}   # the four-bar stays closed
