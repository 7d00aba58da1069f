# The paper's hardware-in-the-loop case (DESIGN.md, "Paper scenario"): CyberShip II with the
# diagonal model of eq (5)-(6), constant disturbance d, gains K0, K1, K2 of the paper, and no
# thrust limits (the paper's scenario is unconstrained).
name: paper_no_observer
description: "Paper case without the disturbance observer (d_hat = 0): shows the steady offset"
rate_hz: 100.0
duration_s: 40.0
vessel:                       # the true vessel the plant integrates, eq (5)-(6)
  M: [25.8, 33.8, 2.76]       # m11, m22, m33 [kg, kg, kg m^2]
  D: [2.0, 7.0, 0.5]          # d11, d22, d33
  thrusters:                  # MSS initCS2.m, relative to the CG, body FRD (y starboard)
    - {name: stern_port,      x: -0.54, y: -0.075, axis: surge}
    - {name: stern_starboard, x: -0.54, y: 0.075,  axis: surge}
    - {name: bow,             x: 0.465, y: 0.0,    axis: sway}
# model: what observer, controller and allocator believe (M, D, thrusters); defaults to vessel
plant:
  substeps: 4                 # RK4 sub-steps per sample
allocation:
  method: clip                # eq (22); irrelevant here: no limits
initial: {x: 5.0, y: 5.0, psi_deg: 10.0, nu: [0.0, 0.0, 0.0]}
setpoint: {x: 10.0, y: 10.0, psi_deg: 0.0}
disturbance:
  d: [1.0, 1.0, 0.1]          # body frame [N, N, N m]
gains:
  K0: [5.0, 5.0, 5.0]
  K1: [2.0, 2.0, 2.0]
  K2: [7.0, 7.0, 7.0]
observer: none                # no disturbance observer: d_hat = 0
