# The paper's case in weather (issue: a sea worth positioning in; waves and sensors to come):
# the constant d becomes the mean of a Gauss-Markov bias, plus a varying current and a gusty
# wind. Current and wind are stated at full scale and Froude-scaled to the 1:70 model.
name: cs2_weather
description: "Paper case with a slowly varying bias, a 0.5 m/s current and 10 m/s gusty wind (full scale)"
rate_hz: 100.0
duration_s: 60.0
vessel:
  M: [25.8, 33.8, 2.76]
  D: [2.0, 7.0, 0.5]
  thrusters:
    - {name: stern_port,      x: -0.54, y: -0.075, axis: surge}
    - {name: stern_starboard, x: -0.54, y: 0.075,  axis: surge}
    - {name: bow,             x: 0.465, y: 0.0,    axis: sway}
plant:
  substeps: 4
allocation:
  method: clip
initial: {x: 5.0, y: 5.0, psi_deg: 10.0, nu: [0.0, 0.0, 0.0]}
setpoint: {x: 10.0, y: 10.0, psi_deg: 0.0}
disturbance:
  d: [1.0, 1.0, 0.1]            # the bias's mean, body frame [N, N, N m], model scale
environment:
  seed: 1                       # every random process; another seed is another run
  scale: 70.0                   # CyberShip II is a 1:70 model
bias:                           # first-order Gauss-Markov per axis around d (model scale)
  sigma: [0.2, 0.2, 0.02]       # [N, N, N m]
  time_constant_s: 120.0
current:                        # full scale
  speed_mps: 0.5
  direction_deg: 45.0           # towards north-east
  speed_sigma_mps: 0.05
  speed_time_constant_s: 1800.0
  direction_sigma_deg: 5.0
  direction_time_constant_s: 1800.0
  max_speed_mps: 0.8
wind:                           # full scale; coefficients of Fossen 2021 sec. 10.1.1
  speed_mps: 10.0
  direction_deg: 200.0          # blowing towards south-south-west
  gust_sigma_mps: 2.0
  gust_time_constant_s: 30.0
gains:
  K0: [5.0, 5.0, 5.0]
  K1: [2.0, 2.0, 2.0]
  K2: [7.0, 7.0, 7.0]
observer: nonlinear
