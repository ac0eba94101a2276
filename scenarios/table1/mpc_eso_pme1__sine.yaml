# Table 1 of DeBoer et al. (2023): MPC+ESO PME1, sine disturbance.
# Paper RMSE is in aafo_bench/paper.py; `aafo-bench reproduce table1` compares.
name: t1_mpc_eso_pme1_sine
seed: 0
duration_s: 4.4              # four strides of 1.1 s
plant:
  variant: pme1            # simulated plant differs; controllers keep nominal J, B, K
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
  # The paper runs the ESO at 200 Hz; its Table 1 is reproduced only by an observer
  # integrated at the physics rate with Han's fal exponents (docs/decisions.md, D2).
  rate_hz: 10000.0
  omega0_rad_s: 100.0      # triple pole at -100: beta = 3e2, 3e4, 1e6
  alphas: [1.0, 0.5, 0.25]
  delta_rad: 0.001
metrics:
  settle_s: 1.1              # RMSE over the last three strides (the paper's 3-step snapshot)
expect:                      # `aafo-bench check` gate: 1.25 x ours, 2 s.f. rounded up
  rmse_rad: {max: 0.0046}    # ours 3.63e-3 rad; paper (Table 1) 9.30e-3 rad
