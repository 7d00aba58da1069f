# The C/S Arctic Drillship (config/vessels/csad.yaml: six azimuths of 1.5 N, slewing 2 rad/s,
# thrust rate-limited as its propellers spin up) holding station in calm water against a
# constant disturbance, from 0.58 m and 5 deg off. Allocation: the constrained QP every sample
# (dp_allocation/layout.py). Gains: the paper's (K1 = 2, K2 = 7, K0 = 5); with CSAD's 50x
# heavier hull they give a slow, unsaturated approach (vessel-derived gains: issue 24, item 5).
# In process only for now: the graph has no thruster feedback topic yet.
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
