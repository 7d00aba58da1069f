# Model mismatch (DESIGN.md, "Vessel numbers"): the plant integrates Fossen's full linear DP
# model of CyberShip II (MSS initCS2.m: sway-yaw coupling in M and D), while observer,
# controller and allocator keep the paper's diagonal model of eq (5)-(6). The observer lumps
# the unmodelled coupling into d_hat, so the vessel still reaches the setpoint.
name: cs2_full_model
description: "Paper case, true plant with the full MSS M and D; control side on the paper's diagonal model"
rate_hz: 100.0
duration_s: 40.0
vessel:                       # the true vessel the plant integrates
  M: [[25.8, 0.0, 0.0], [0.0, 33.8, 1.0115], [0.0, 1.0115, 2.76]]
  D: [[2.0, 0.0, 0.0], [0.0, 7.0, 0.1], [0.0, 0.1, 0.5]]
  thrusters:                  # MSS initCS2.m, relative to the CG, body FRD (y starboard)
    - {name: stern_port,      x: -0.54, y: -0.075, axis: surge}
    - {name: stern_starboard, x: -0.54, y: 0.075,  axis: surge}
    - {name: bow,             x: 0.465, y: 0.0,    axis: sway}
model:                        # what observer, controller and allocator believe (paper, eq 5-6)
  M: [25.8, 33.8, 2.76]
  D: [2.0, 7.0, 0.5]
plant:
  substeps: 4
allocation:
  method: clip
initial: {x: 5.0, y: 5.0, psi_deg: 10.0, nu: [0.0, 0.0, 0.0]}
setpoint: {x: 10.0, y: 10.0, psi_deg: 0.0}
disturbance:
  d: [1.0, 1.0, 0.1]
gains:
  K0: [5.0, 5.0, 5.0]
  K1: [2.0, 2.0, 2.0]
  K2: [7.0, 7.0, 7.0]
observer: nonlinear
