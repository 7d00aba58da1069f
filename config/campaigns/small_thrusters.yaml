# Where the baseline campaign's 10 seeds cannot tell the laws apart (issue: campaigns at scale):
# the small thrusters (1 / 1 / 1.5 N) in the moderate and rough seas, 50 seeds per group.
#   .venv/bin/dp-hil campaign config/campaigns/small_thrusters.yaml
name: small_thrusters
duration_s: 60.0
axes:
  scenario:
    moderate: ../scenarios/sea_moderate.yaml
    rough: ../scenarios/sea_rough.yaml
  controller:
    backstepping+observer: {control_law: backstepping, observer: nonlinear}
    backstepping: {control_law: backstepping, observer: none}
    pid: {control_law: pid, observer: none}
  thrust_limits_N:
    small: [1.0, 1.0, 1.5]
  seed: [1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16, 17, 18, 19, 20, 21, 22, 23, 24, 25,
         26, 27, 28, 29, 30, 31, 32, 33, 34, 35, 36, 37, 38, 39, 40, 41, 42, 43, 44, 45, 46, 47, 48,
         49, 50]
