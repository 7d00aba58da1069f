"""QoS of the topic contract. Subscribers use the same profile as the publisher they match.

Chain topics (state, estimate, wrench, thrust) are reliable and transient-local with a deep
history: in lockstep a sample that a late-matching reader missed at start-up would stall the
loop, and transient-local hands it the samples it missed (up to CHAIN_DEPTH). Their writers
assert liveliness automatically with a lease of LIVELINESS_LEASE_S and the chain's readers ask
for it: a killed writer is seen dead within about 1 s, while its participant stays in
discovery for its lease (4 s, dp_hil/graph/fastdds_discovery.xml); the one-source rule
(dp_hil.ros.sources) trusts a respawned node's writer beside it at once. A writer with a longer
lease (rclpy's default: infinite) cannot match a chain reader; a reader asking nothing (the
recorder's, rclpy's default) matches them all.
"""

from rclpy.duration import Duration
from rclpy.qos import (
    DurabilityPolicy,
    HistoryPolicy,
    LivelinessPolicy,
    QoSProfile,
    ReliabilityPolicy,
)

CHAIN_DEPTH = 200
# Readers that must not lose a sample even when their process lags (launcher monitor,
# recorder): the DDS layer keeps accepting and acknowledging into this queue while Python
# catches up; a reader queue of CHAIN_DEPTH drops the oldest samples after a 2 s lag.
LOSSLESS_READER_DEPTH = 10_000
LIVELINESS_LEASE_S = 0.5  # chain writers' automatic liveliness (a killed one: dead in ~1 s)


def _latched(depth: int, lease_s: float | None = None) -> QoSProfile:
    """Reliable, transient-local, keep-last(depth); lease_s: automatic liveliness with that
    lease (offered by a writer, asked for by a reader)."""
    profile = QoSProfile(
        history=HistoryPolicy.KEEP_LAST,
        depth=depth,
        reliability=ReliabilityPolicy.RELIABLE,
        durability=DurabilityPolicy.TRANSIENT_LOCAL,
    )
    if lease_s is not None:
        profile.liveliness = LivelinessPolicy.AUTOMATIC
        profile.liveliness_lease_duration = Duration(seconds=lease_s)
    return profile


def volatile(depth: int, reliable: bool = False) -> QoSProfile:
    """Keep-last(depth), volatile; best effort unless reliable. Best effort for the optional
    nodes' readers beside the loop (the Foxglove view, the NMEA output, the consequence
    analysis): they match every publisher and cost the loop no acknowledgements."""
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST,
        depth=depth,
        reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
        durability=DurabilityPolicy.VOLATILE,
    )


CHAIN_QOS = _latched(CHAIN_DEPTH, LIVELINESS_LEASE_S)
CHAIN_READER_QOS = _latched(LOSSLESS_READER_DEPTH)
# Operator setpoint: the last one is kept for late joiners.
SETPOINT_QOS = _latched(1)
# The controller's second setpoint reader: volatile, so it also matches a volatile publisher
# (`ros2 topic pub`'s default QoS), which the transient-local reader cannot.
SETPOINT_LIVE_QOS = volatile(1, reliable=True)
DIAGNOSTICS_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST, depth=10, reliability=ReliabilityPolicy.RELIABLE
)
# rclpy's TimeSource subscribes best-effort; a reliable writer serves it as well.
CLOCK_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST, depth=10, reliability=ReliabilityPolicy.RELIABLE
)

# the topic table's QoS names (dp_hil.ros.topics)
PROFILES = {
    "chain": CHAIN_QOS,
    "setpoint": SETPOINT_QOS,
    "clock": CLOCK_QOS,
    "diagnostics": DIAGNOSTICS_QOS,
}


def copy_of(profile: QoSProfile) -> QoSProfile:
    """A new profile equal to profile (rclpy writes qos_overrides into the one it is given;
    QoSProfile does not deepcopy)."""
    return QoSProfile(
        history=profile.history,
        depth=profile.depth,
        reliability=profile.reliability,
        durability=profile.durability,
        lifespan=profile.lifespan,
        deadline=profile.deadline,
        liveliness=profile.liveliness,
        liveliness_lease_duration=profile.liveliness_lease_duration,
        avoid_ros_namespace_conventions=profile.avoid_ros_namespace_conventions,
    )
