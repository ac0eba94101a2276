# Table 1 of DeBoer et al. (2023): MPC+ESO, sine disturbance.
# Paper RMSE is in aafo_bench/paper.py; `aafo-bench reproduce table1` compares.
name: t1_mpc_eso_sine
seed: 0
duration_s: 4.4              # four strides of 1.1 s
plant:
  variant: nominal
  timestep_s: 0.0001
gait:
  period_s: 1.1
  angle_range_rad: 0.57      # Winter's stride scaled to the paper's range
  peak_moment_nm_per_kg: 1.35
reference:
  kind: gait
disturbance:
  kind: sine
  amplitude_nm: 40.0
  frequency_hz: 1.0
controller:
  kind: mpc
  rate_hz: 100.0
  horizon_n: 5
  horizon_m: 3
  alpha: 0.65             # initial-horizon saturation gain (eq. 10)
  iterations: 50           # x: total iterations
  newton_iterations: 2     # z: Newton-Raphson iterations before Gauss-Newton
eso:
  enabled: true
  # Han's fal integrated at the physics rate, u_d reaching the actuator at the device's
  # 200 Hz (docs/decisions.md D2, D16); `aafo-bench schema eso` lists what it sets.
  preset: table1_sim
replicates:                  # the paper's solver is chaotic: the mean of 16 runs (D20)
  count: 16                  # a wide cell: n keeps 3 sqrt(2) sd / sqrt(n) under 1 % (docs/table1.md)
metrics:
  settle_s: 1.1              # RMSE over the last three strides (the paper's 3-step snapshot)
expect:                      # `check` gate: 1.25 x ours, 2 s.f. up (tools/expect_bounds.py)
  rmse_rad: {max: 0.0069}
