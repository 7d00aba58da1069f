# The C/S Arctic Drillship (config/vessels/csad.yaml: six azimuths of 1.5 N, slewing 2 rad/s,
# thrust rate-limited as its propellers spin up) holding station in calm water against a
# constant disturbance, from 0.58 m and 5 deg off. Allocation: the constrained QP every sample
# (dp_allocation/layout.py). Gains derived from the vessel (dp_hil/scenario/scenario.py:
# derived_gains: a full-scale bandwidth of 0.08 rad/s Froude-scaled, K1 = omega, K2 = 2 omega M,
# K0 = 2 omega; the paper's conditions checked Froude-scaled to its model).
name: csad_calm
description: "CSAD (6 azimuths) holds [0, 0, 0] from 0.58 m / 5 deg off against a constant d"
rate_hz: 50.0
duration_s: 120.0
vessel: csad
allocation:
  method: constrained
initial: {x: 0.5, y: -0.3, psi_deg: 5.0}
setpoint: {x: 0.0, y: 0.0, psi_deg: 0.0}
disturbance:
  d: [0.5, 0.3, 0.05]             # N, N, N m at model scale: 6 % / 3 % of the thrust there is
