"""One source per chain input: a chain topic has one publisher, the node the topic table names,
in the reader's namespace.

Before a message reaches a node's callback the node asks whether its input is trusted: when the
subscription's number of matched publishers or their liveliness changes, the input's publishers
are looked up in the ROS graph (node name, namespace, endpoint GID). Anything but exactly that
one endpoint (a stranger on the domain, a second graph in the namespace) is an ERROR naming each
endpoint; with stranger_action safe the input is ignored while it lasts. One exception: a
respawned node's dead predecessor, which stays in discovery for its participant's lease (4 s),
has lost its liveliness within LIVELINESS_LEASE_S (the chain's writers assert it; dp_hil.ros.qos):
endpoints of the expected name of which exactly one is alive and the others dead are its
successor and the dead, and the live one is trusted at once (a second live graph is two alive).
This rclpy's message info has no publisher GID, so the rule is per topic, not per message.
"""

from __future__ import annotations

from collections.abc import Callable

from rclpy.event_handler import QoSLivelinessChangedInfo
from rclpy.node import Node
from rclpy.subscription import Subscription


class Source:
    """The one publisher a chain input may have (`node` in this namespace) and what the graph
    showed at the last look."""

    def __init__(self, node: str, sub: Subscription) -> None:
        self.node = node
        self.sub = sub
        self.matched = -1  # matched publishers at the last look (-1: not looked yet)
        self.sole = False  # exactly the expected endpoint
        self.others: list[str] = []  # "ns/node (GID ...)" of every other endpoint
        self.ignored = 0  # messages ignored because of them
        self.alive = -1  # matched publishers asserting liveliness (-1: no event yet)
        self.dead = 0  # matched publishers that lost it (a killed process still in discovery)
        self.successor = False  # trusted as the live one beside dead predecessors


def endpoint_name(namespace: str, name: str, gid: bytes) -> str:
    """How an endpoint is named in a log line: "ns/node (GID <16 bytes hex>"."""
    return f"{namespace.rstrip('/')}/{name} (GID {gid[:16].hex()}"


class Sources:
    """The expected publisher of each chain input of `node`; safe() says whether an input with
    a stranger on it is ignored (stranger_action safe) or only reported."""

    def __init__(self, node: Node, safe: Callable[[], bool]) -> None:
        self._node = node
        self._safe = safe
        self.by_topic: dict[str, Source] = {}
        self.events = 0  # strangers seen (each new set of them once)

    def watch(self, topic: str, publisher: str, sub: Subscription) -> Source:
        source = Source(publisher, sub)
        self.by_topic[topic] = source
        return source

    def clear(self) -> None:
        self.by_topic.clear()

    def trusted(self, source: Source) -> bool:
        """May a message on this input be used? Looks at the graph when the number of matched
        publishers changed (cheap otherwise)."""
        if source.sub.get_publisher_count() != source.matched:
            self.identify(source)
        if source.sole:
            return True
        source.ignored += 1
        return self._safe() is False

    def liveliness(self, source: Source, info: QoSLivelinessChangedInfo) -> None:
        """The input's publishers' liveliness changed (a killed one lost it): look again."""
        source.alive, source.dead = info.alive_count, info.not_alive_count
        self.identify(source)

    def identify(self, source: Source) -> None:
        topic = source.sub.topic_name
        source.matched = source.sub.get_publisher_count()
        ns = self._node.get_namespace()
        infos = self._node.get_publishers_info_by_topic(topic)
        ours = [i for i in infos if i.node_name == source.node and i.node_namespace == ns]
        strangers = len(infos) - len(ours)
        # a respawned node beside its dead predecessors: one alive, the rest dead, all matched
        successor = (
            len(ours) > 1
            and strangers == 0
            and source.matched == len(ours)
            and source.alive == 1
            and source.dead == len(ours) - 1
        )
        others = [i for i in infos if i not in ours[:1]] if not successor else []
        found = [
            endpoint_name(i.node_namespace, i.node_name, bytes(i.endpoint_gid))
            + (
                ", a second endpoint of that name: a dead predecessor still in discovery, or "
                "a second graph)"
                if i.node_name == source.node and i.node_namespace == ns
                else ")"
            )
            for i in others
        ]
        # the graph must name the one endpoint DDS matched (a lagging graph is not trusted)
        source.sole = successor or (len(ours) == 1 and not others and source.matched == 1)
        log = self._node.get_logger()
        if successor and not source.successor:
            log.info(
                f"{topic}: {len(ours) - 1} endpoint(s) of {ns.rstrip('/')}/{source.node} without "
                "liveliness (a dead predecessor still in discovery) beside one alive: the live "
                "one is trusted"
            )
        source.successor = successor
        if found and found != source.others:
            self.events += 1
            action = "its input ignored" if self._safe() else "reported only"
            log.error(
                f"stranger on {topic}: {', '.join(found)}; only {ns.rstrip('/')}/{source.node} "
                f"may publish it; {action}"
            )
        elif source.others and not found:
            log.info(f"{topic}: the stranger is gone; input accepted again")
        source.others = found

    def look(self) -> None:
        """Notice strangers that come and go even when no message arrives."""
        for source in self.by_topic.values():
            if not source.sole or source.sub.get_publisher_count() != source.matched:
                self.identify(source)

    def strangers(self) -> list[str]:
        return [
            f"{s.sub.topic_name}: {', '.join(s.others)}" for s in self.by_topic.values() if s.others
        ]

    def unidentified(self) -> list[str]:
        """Chain inputs whose one publisher is not identified yet (or not alone): what keeps a
        node with stranger_action safe from activation."""
        short = []
        for topic, source in self.by_topic.items():
            if source.sub.get_publisher_count() > 0 and not source.sole:
                self.identify(source)
                if not source.sole:
                    seen = (
                        "also " + ", ".join(source.others)
                        if source.others
                        else "not in the ROS graph yet"
                    )
                    short.append(f"{topic} (source {source.node}: {seen})")
        return short
