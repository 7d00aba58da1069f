# C/S Arctic Drillship (CSAD), NTNU Marine Cybernetics laboratory, 1:90 model of a drillship
# (Lpp 2.578 m, B 0.444 m, T 0.133 m, m = 127.5 kg), as published with MCSimPython 0.1.6
# (PyPI; its vessel_data/CSAD/):
# - M = MRB + A(omega -> inf) and D = B(omega -> inf) + Bv in surge, sway and yaw, to the last digit as
#   its 3-DOF manoeuvring model CSADMan3DOF builds them from vessel_json.json (about the
#   model's body origin; MRB's yaw inertia 61.77 kg m^2 as published);
# - six azimuths (thruster_data.py): positions lx, ly; thrust_max 1.5 N; alpha_dot_max 2 rad/s;
#   thrust T = K n|n| with n_dot_max 5 1/s^2, so the thrust rate limit 2 sqrt(K T_max) n_dot_max
#   per thruster (K = 0.3763, 0.3901, 0.3776, 0.5641, 0.4799, 0.5588); both ways (n may be
#   negative), free all round (MCSimPython restricts no sector).
# Wind and wave drift: MCSimPython has none for CSAD; estimates for the full-scale ship
# (232 m x 40 m): frontal area B x 25 m, lateral area L x 28 m (hull above water, superstructure
# and derrick), Fossen 2021's typical coefficients. State them as estimates.
name: csad
description: C/S Arctic Drillship, 1:90 model, six azimuths (NTNU, MCSimPython)
source: "MCSimPython 0.1.6 vessel_data/CSAD (vessel_json.json, thruster_data.py), CSADMan3DOF"
scale: 90.0
M: [[128.9965958387293, 0.0, 0.0], [0.0, 139.144401, 0.59218287], [0.0, 0.59218287, 70.16320879999999]]
D: [[85.14653745502135, 0.0, 0.0], [0.0, 667.223762, 43.089149], [0.0, 43.089149, 276.112354]]
thrusters:
  - {name: t1, type: azimuth, x: 1.0678,  y: 0.0,     max_thrust_N: 1.5, slew_deg_s: 114.591559026, rate_limit_N_s: 7.51}
  - {name: t2, type: azimuth, x: 0.9344,  y: 0.11,    max_thrust_N: 1.5, slew_deg_s: 114.591559026, rate_limit_N_s: 7.65}
  - {name: t3, type: azimuth, x: 0.9344,  y: -0.11,   max_thrust_N: 1.5, slew_deg_s: 114.591559026, rate_limit_N_s: 7.53}
  - {name: t4, type: azimuth, x: -1.1644, y: 0.0,     max_thrust_N: 1.5, slew_deg_s: 114.591559026, rate_limit_N_s: 9.20}
  - {name: t5, type: azimuth, x: -0.9911, y: -0.1644, max_thrust_N: 1.5, slew_deg_s: 114.591559026, rate_limit_N_s: 8.48}
  - {name: t6, type: azimuth, x: -0.9911, y: 0.1644,  max_thrust_N: 1.5, slew_deg_s: 114.591559026, rate_limit_N_s: 9.16}
wind: {c_x: 0.7, c_y: 0.8, c_n: 0.1, frontal_area_m2: 1000.0, lateral_area_m2: 6500.0, length_m: 232.0}
waves: {drift_c_x: 0.1, drift_c_y: 0.3, drift_c_n: 0.01, length_m: 232.0, beam_m: 40.0}
