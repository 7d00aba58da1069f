# Fossen's offshore supply vessel at full scale (config/vessels/osv.yaml: two bow tunnels of
# 300 kN, two stern azimuths of 655 kN within +/- 60 deg slewing 0.3 rad/s, thrust rate-limited)
# holding station from 5.8 m / 3 deg off against a constant load (50 kN, 30 kN, 500 kN m),
# with the gains derived from the vessel (a 0.08 rad/s bandwidth: K1 = omega, K2 = 2 omega M,
# K0 = 2 omega; the paper's gains would not move a 5,000 t hull) and the constrained allocation.
name: osv_calm
description: "OSV (2 tunnels, 2 azimuths, full scale) holds [0, 0, 0] from 5.8 m / 3 deg off"
rate_hz: 20.0
duration_s: 300.0
vessel: osv
allocation:
  method: constrained
initial: {x: 5.0, y: -3.0, psi_deg: 3.0}
setpoint: {x: 0.0, y: 0.0, psi_deg: 0.0}
disturbance:
  d: [50000.0, 30000.0, 500000.0]   # N, N, N m: a steady load about 10 % of the thrust there is
