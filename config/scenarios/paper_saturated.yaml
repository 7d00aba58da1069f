# The paper's case under input saturation (issue: saturation): same vessel, disturbance and
# gains, thrusters limited to |T1|, |T2| <= 4 N and |T3| <= 2 N (DESIGN.md). Holding d needs
# B^-1(-d) = [1.93, -2.93, -1.0] N: feasible with a 27 % margin. The unconstrained law asks for
# ~80 N of surge at the start, so the transient is spent saturated.
name: paper_saturated
description: "Paper case with CS2-sized thrusters: |T1|, |T2| <= 4 N (main propellers at ~2000 rpm), |T3| <= 2 N"
rate_hz: 100.0
duration_s: 60.0
vessel:                       # the true vessel the plant integrates, eq (5)-(6)
  M: [25.8, 33.8, 2.76]       # m11, m22, m33 [kg, kg, kg m^2]
  D: [2.0, 7.0, 0.5]          # d11, d22, d33
  thrusters:                  # MSS initCS2.m, relative to the CG, body FRD (y starboard)
    - {name: stern_port,      x: -0.54, y: -0.075, axis: surge, max_thrust_N: 4.0}
    - {name: stern_starboard, x: -0.54, y: 0.075,  axis: surge, max_thrust_N: 4.0}
    - {name: bow,             x: 0.465, y: 0.0,    axis: sway,  max_thrust_N: 2.0}
# model: what observer, controller and allocator believe (M, D, thrusters); defaults to vessel
plant:
  substeps: 4                 # RK4 sub-steps per sample
allocation:
  method: scale               # clip (eq 22) | scale (keep direction) | qp (box least squares)
  thrust_limits_N: [4.0, 4.0, 2.0]   # what the allocator plans with (= the physical limits)
  weights: [1.0, 1.0, 10.0]   # qp priorities on X, Y, N: heading first
initial: {x: 5.0, y: 5.0, psi_deg: 10.0, nu: [0.0, 0.0, 0.0]}
setpoint: {x: 10.0, y: 10.0, psi_deg: 0.0}
disturbance:
  d: [1.0, 1.0, 0.1]          # body frame [N, N, N m]
gains:
  K0: [5.0, 5.0, 5.0]
  K1: [2.0, 2.0, 2.0]
  K2: [7.0, 7.0, 7.0]
observer: nonlinear
observer_thrust: applied      # eq (24): what the thrusters really gave; allocated: what they were sent; commanded: eq (8)
fuzzy:                        # eq (25)-(28) compensator; off by default (see the issue's table)
  enabled: false
reference_model:              # beyond the paper: third-order setpoint filter
  enabled: false
