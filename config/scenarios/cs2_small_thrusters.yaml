# Small thrusters (|T1|, |T2| <= 1 N, |T3| <= 1.5 N) cannot hold the paper's d (needs 2.93 N
# on the starboard propeller); d = [0.3, 0.3, 0.03] needs B^-1(-d) = [0.58, -0.88, -0.30] N:
# feasible with a 12 % margin.
name: cs2_small_thrusters
description: "Small thrusters 1 / 1 / 1.5 N with a disturbance they can hold, d = [0.3, 0.3, 0.03]"
rate_hz: 100.0
duration_s: 120.0
vessel:                       # the true vessel the plant integrates, eq (5)-(6)
  M: [25.8, 33.8, 2.76]       # m11, m22, m33 [kg, kg, kg m^2]
  D: [2.0, 7.0, 0.5]          # d11, d22, d33
  thrusters:                  # MSS initCS2.m, relative to the CG, body FRD (y starboard)
    - {name: stern_port,      x: -0.54, y: -0.075, axis: surge, max_thrust_N: 1.0}
    - {name: stern_starboard, x: -0.54, y: 0.075,  axis: surge, max_thrust_N: 1.0}
    - {name: bow,             x: 0.465, y: 0.0,    axis: sway,  max_thrust_N: 1.5}
# model: what observer, controller and allocator believe (M, D, thrusters); defaults to vessel
plant:
  substeps: 4                 # RK4 sub-steps per sample
allocation:
  method: scale               # clip (eq 22) | scale (keep direction) | qp (box least squares)
  thrust_limits_N: [1.0, 1.0, 1.5]   # what the allocator plans with (= the physical limits)
  weights: [1.0, 1.0, 10.0]   # qp priorities on X, Y, N: heading first
initial: {x: 5.0, y: 5.0, psi_deg: 10.0, nu: [0.0, 0.0, 0.0]}
setpoint: {x: 10.0, y: 10.0, psi_deg: 0.0}
disturbance:
  d: [0.3, 0.3, 0.03]         # body frame [N, N, N m]
gains:
  K0: [5.0, 5.0, 5.0]
  K1: [2.0, 2.0, 2.0]
  K2: [7.0, 7.0, 7.0]
observer: nonlinear
observer_thrust: applied      # eq (24): the observer sees what the thrusters really gave
fuzzy:                        # eq (25)-(28) compensator; off by default (see the issue's table)
  enabled: false
reference_model:              # beyond the paper: third-order setpoint filter
  enabled: false
