"""A bare rclpy chain of the dp_hil graph's shape, for `dp-hil bench`: the same four processes,
topics, message types, QoS and hops (from the topic table), `/clock` from the plant to all, but
nodes that do no math: each publishes its outputs for sample k as soon as it has its inputs for
k (default-constructed messages stamped k), and the plant publishes sample k+1 when the thrust
command for k arrives (lockstep). What it measures is the middleware and rclpy's own cost: the
ceiling the dp_hil graph is compared with.

`python -m dp_hil.graph.bare_chain ROLE --executor single|events --steps N --namespace NS`;
the plant prints one JSON line: steps, wall time, steps/s, round trip p50/p99/max [ms].
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from collections.abc import Sequence
from typing import Any

import numpy as np
import rclpy
from rclpy.node import Node
from rclpy.parameter import Parameter
from rosgraph_msgs.msg import Clock

from dp_common.choices import Mode
from dp_common.params import EXECUTORS
from dp_hil.ros.conversions import ns_to_time, stamp_ns
from dp_hil.ros.process import StopFlag, make_executor
from dp_hil.ros.qos import CLOCK_QOS, PROFILES
from dp_hil.ros.roster import LOOP
from dp_hil.ros.topics import BY_NAME, CLOCK, Topic, existing, message_class, readers

ROLES = LOOP  # the graph's four loop roles (dp_hil.ros.roster)
PERIOD_NS = 10_000_000  # 100 Hz stamps (the chain does not wait for them)
# the paper scenario's graph: ideal sensors with a velocity sensor, thrust from thrust/applied
PARAMS: dict[str, dict[str, Any]] = {
    "plant": {"sensors.velocity": True, "mode": Mode.LOCKSTEP},
    "observer": {"sensors.velocity": True, "thrust_source": "applied", "sensor_source": "plant"},
    "allocator": {"publish_allocated": False},
}


def shape(role: str) -> tuple[list[Topic], list[Topic]]:
    """(published, read) chain topics of a role in the paper graph."""
    topics = [t for t in existing(PARAMS) if t.chain]
    published = [t for t in topics if t.publisher == role]
    read = [t for t in topics if role in readers(t, PARAMS)]
    return published, read


class BareNode:
    """One role: outputs for k once every input of k is there (the plant: sample k+1 once the
    command for k is)."""

    def __init__(self, role: str, namespace: str, steps: int) -> None:
        # use_sim_time as in a lockstep graph: rclpy's time source reads /clock in every node
        self.node = Node(
            role,
            namespace=namespace,
            parameter_overrides=[Parameter("use_sim_time", value=True)],
        )
        self.role, self.steps = role, steps
        published, read = shape(role)
        self.pubs = {
            t.name: self.node.create_publisher(message_class(t.type), t.name, PROFILES[t.qos])
            for t in published
        }
        self.msgs = {t.name: message_class(t.type)() for t in published}
        self.need = {t.name for t in read}
        # a topic the plant publishes after applying command k (thrust/applied) is the input
        # of sample k + 1 (the observer's eq 24 thrust over [t_k, t_k+1]); sample 0 has none
        self.after = {t.name for t in read if t.per_run == 0}
        self.have: dict[int, set[str]] = {0: set(self.after)}
        for t in read:
            self.node.create_subscription(
                message_class(t.type), t.name, self._on(t.name), PROFILES[t.qos]
            )
        self.clock = (
            self.node.create_publisher(Clock, CLOCK, CLOCK_QOS) if role == "plant" else None
        )
        self.k = 0
        self.sent_at: dict[int, float] = {}
        self.round_trips_ms: list[float] = []
        self.started = 0.0
        self.finished = 0.0

    def _on(self, topic: str) -> Any:
        def callback(msg: Any) -> None:
            k = stamp_ns(msg) // PERIOD_NS + (topic in self.after)
            got = self.have.setdefault(k, set())
            got.add(topic)
            if got >= self.need:
                del self.have[k]
                self._answer(k)

        return callback

    def _publish(self, names: Sequence[str], k: int) -> None:
        stamp = ns_to_time(k * PERIOD_NS)
        for name in names:
            msg = self.msgs[name]
            msg.header.stamp = stamp
            self.pubs[name].publish(msg)

    def _answer(self, k: int) -> None:
        if self.role != "plant":
            self._publish(list(self.pubs), k)
            return
        sent = self.sent_at.pop(k, None)
        if sent is not None:
            self.round_trips_ms.append((time.perf_counter() - sent) * 1e3)
        # what the plant publishes after applying the command for k: thrust/applied etc.
        after = [n for n in self.pubs if _per_run(n) == 0]
        self._publish(after, k)
        if k + 1 >= self.steps:
            self.finished = time.perf_counter()
            return
        self.sample(k + 1)

    def sample(self, k: int) -> None:
        """The plant's sample k: /clock, then the sensors and the truth."""
        assert self.clock is not None
        self.clock.publish(Clock(clock=ns_to_time(k * PERIOD_NS)))
        self.sent_at[k] = time.perf_counter()
        self._publish([n for n in self.pubs if _per_run(n) == 1], k)

    def ready(self) -> bool:
        """Every publisher matched with the readers the table names."""
        published, _ = shape(self.role)
        return all(
            self.pubs[t.name].get_subscription_count() >= len(readers(t, PARAMS)) for t in published
        )


def _per_run(topic: str) -> int | None:
    return BY_NAME[topic].per_run


def main(argv: Sequence[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="bare_chain", description=__doc__)
    p.add_argument("role", choices=ROLES)
    p.add_argument("--executor", choices=EXECUTORS, default="single")
    p.add_argument("--steps", type=int, default=2000)
    p.add_argument("--namespace", default="/bare")
    p.add_argument("--timeout", type=float, default=120.0)
    args = p.parse_args(argv)
    rclpy.init(signal_handler_options=rclpy.signals.SignalHandlerOptions.NO)
    stop = StopFlag()
    bare = BareNode(args.role, args.namespace, args.steps)
    executor = make_executor(args.executor)
    executor.add_node(bare.node)
    deadline = time.monotonic() + args.timeout
    try:
        if args.role == "plant":
            while not bare.ready():  # all four up and matched, then the run starts
                executor.spin_once(timeout_sec=0.05)
                if stop.requested or time.monotonic() > deadline:
                    return 1
            time.sleep(0.5)  # the others' subscriptions match their own inputs too
            bare.started = time.perf_counter()
            bare.sample(0)
            while not bare.finished and not stop.requested and time.monotonic() < deadline:
                executor.spin_once(timeout_sec=0.1)
            if not bare.finished:
                return 1
            trips = np.asarray(bare.round_trips_ms)
            wall = bare.finished - bare.started
            print(
                json.dumps(
                    {
                        "executor": args.executor,
                        "steps": args.steps,
                        "wall_s": wall,
                        "steps_per_s": args.steps / wall,
                        "round_trip_p50_ms": float(np.percentile(trips, 50)),
                        "round_trip_p99_ms": float(np.percentile(trips, 99)),
                        "round_trip_max_ms": float(trips.max()),
                    }
                ),
                flush=True,
            )
        else:
            while not stop.requested and time.monotonic() < deadline:
                executor.spin_once(timeout_sec=0.1)
    finally:
        executor.shutdown()
        bare.node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
