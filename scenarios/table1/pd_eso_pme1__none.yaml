# Table 1 of DeBoer et al. (2023): PD+ESO PME1, none disturbance.
# Paper RMSE is in aafo_bench/paper.py; `aafo-bench reproduce table1` compares.
name: t1_pd_eso_pme1_none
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
  kind: none
controller:
  kind: pd
  rate_hz: 1000.0
  kp_nm_per_rad: 200.0
  kd_nms_per_rad: 4.0
eso:
  enabled: true
  # Han's fal integrated at the physics rate, u_d reaching the actuator at the device's
  # 200 Hz (docs/decisions.md D2, D16); `aafo-bench schema eso` lists what it sets.
  preset: table1_sim
metrics:
  settle_s: 1.1              # RMSE over the last three strides (the paper's 3-step snapshot)
expect:                      # `check` gate: 1.25 x ours, 2 s.f. up (tools/expect_bounds.py)
  rmse_rad: {max: 0.0062}
