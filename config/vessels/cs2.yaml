# CyberShip II, NTNU's 1:70 model of an offshore supply vessel (L = 1.255 m, m = 23.8 kg): the
# paper's vessel. M, D: the paper's eq (5)-(6) (diagonal; MSS initCS2.m has the full matrices,
# config/scenarios/cs2_full_model.yaml). Thrusters: MSS initCS2.m (two stern propellers at
# lx = -0.54, ly = -/+0.075 m, a bow tunnel at lx = 0.465 m), unlimited and instant as in the
# paper's scenario; config/scenarios/paper_saturated.yaml gives them 4 / 4 / 2 N. Wind and wave
# drift: the full-scale estimate for the ~88 m supply vessel CyberShip II models (dp_plant's
# defaults: Fossen 2021 sec. 10.1 coefficients, projected areas of a ship of that size).
name: cs2
description: CyberShip II, 1:70 supply-vessel model (the paper's)
source: "Paper eq (5)-(6); Fossen's MSS initCS2.m (thruster positions)"
scale: 70.0
M: [25.8, 33.8, 2.76]
D: [2.0, 7.0, 0.5]
thrusters:
  - {name: stern_port,      type: fixed,  x: -0.54, y: -0.075}
  - {name: stern_starboard, type: fixed,  x: -0.54, y: 0.075}
  - {name: bow,             type: tunnel, x: 0.465, y: 0.0}
wind: {c_x: 0.7, c_y: 0.8, c_n: 0.1, frontal_area_m2: 300.0, lateral_area_m2: 900.0, length_m: 87.85}
waves: {drift_c_x: 0.1, drift_c_y: 0.3, drift_c_n: 0.01, length_m: 87.85, beam_m: 20.3}
