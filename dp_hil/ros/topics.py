"""Topic names of the contract (relative to the vessel namespace, except /clock, /diagnostics)."""

POSE = "state/pose"
TWIST = "state/twist"
THRUST_APPLIED = "thrust/applied"
THRUST_COMMAND = "thrust/command"
THRUST_ALLOCATED = "thrust/allocated"
CONTROL_WRENCH = "control/wrench"
DISTURBANCE_ESTIMATE = "disturbance/estimate"
DISTURBANCE_TRUTH = "disturbance/truth"
SETPOINT = "setpoint"
CLOCK = "/clock"
DIAGNOSTICS = "/diagnostics"

# the observer's thrust input, by `observer_thrust`: what the plant applied (eq 24, B tau_p),
# what the allocator sent to the thrusters (B u: eq 24 as a vessel without thrust measurement
# has it), or what the controller asked for before any saturation (eq 8, B tau_c)
THRUST_SOURCE_TOPICS = {
    "applied": THRUST_APPLIED,
    "allocated": THRUST_ALLOCATED,
    "commanded": CONTROL_WRENCH,
}
