# Offshore supply vessel, full scale (L 83 m, B 18 m, T 5 m, Cb 0.65, m = 4.977e6 kg), Fossen's
# MSS CRAFT/SHIP/models/osv.m (2024) and its DP simulation CRAFT/SHIP/SIMosv.m:
# - M = MRB + MA in surge, sway and yaw about the body origin CO: MRB from rbody with the CG at
#   r_bg = [-4.5, 0, -1.2] m and R66 = 0.25 L (m, m, m xg, m (R66^2 + xg^2)); MA the 3-DOF part
#   of osv.m's MA (1e9 [0.0006, 0.0020, -0.0091, 1.2416]);
# - D = Dmtrx's diag(M11 / T1, M22 / T2, M66 / T6) with T1 = T2 = 100 s, T6 = 1 s; osv.m adds a
#   quadratic surge drag and cross-flow drag, which dp_plant's linear model leaves out;
# - two bow tunnels at x = 37 and 35 m, 300 kN both ways; two stern azimuths at (-41.5, +/-7) m,
#   655 kN both ways (SIMosv.m; osv.m gives the starboard one 420 kN), within +/- 60 deg
#   (SIMosv's az_max), slewing 0.3 rad/s (its max_rate_alpha); thrust rate 0.1 K_max per s (its
#   max_rate_u on the normalised u = |n/n_max| n/n_max); starting at SIMosv's alpha0, -28 deg
#   (starboard) and 28 deg (port), the angles that minimise the condition number of T.
# Wind and wave drift: estimates for an 83 m supply vessel (frontal 300 m^2, lateral 900 m^2),
# Fossen 2021's typical coefficients; MSS gives none for this model.
name: osv
description: Offshore supply vessel, full scale, 2 tunnels + 2 azimuths (MSS osv.m)
source: "Fossen's MSS CRAFT/SHIP/models/osv.m and SIMosv.m (2024)"
scale: 1.0
M: [[5576887.5, 0.0, 0.0], [0.0, 6976887.5, -31495993.75], [0.0, -31495993.75, 3485243096.09375]]
D: [55768.875, 69768.875, 3485243096.09375]
thrusters:
  - {name: bow_1,   type: tunnel,  x: 37.0,  y: 0.0,  max_thrust_N: 300000.0, rate_limit_N_s: 30000.0}
  - {name: bow_2,   type: tunnel,  x: 35.0,  y: 0.0,  max_thrust_N: 300000.0, rate_limit_N_s: 30000.0}
  - {name: az_stbd, type: azimuth, x: -41.5, y: 7.0,  max_thrust_N: 655000.0, rate_limit_N_s: 65500.0,
     angle_deg: -28.0, angle_range_deg: [-60.0, 60.0], slew_deg_s: 17.188733854}
  - {name: az_port, type: azimuth, x: -41.5, y: -7.0, max_thrust_N: 655000.0, rate_limit_N_s: 65500.0,
     angle_deg: 28.0, angle_range_deg: [-60.0, 60.0], slew_deg_s: 17.188733854}
wind: {c_x: 0.7, c_y: 0.8, c_n: 0.1, frontal_area_m2: 300.0, lateral_area_m2: 900.0, length_m: 83.0}
waves: {drift_c_x: 0.1, drift_c_y: 0.3, drift_c_n: 0.01, length_m: 83.0, beam_m: 18.0}
