"""A link with delay, jitter and loss between the two hosts of `--split netns`, in user space
(this kernel has no netem: `tc qdisc add ... netem` says "Specified qdisc kind is unknown").

Instead of a veth pair, each namespace gets a TUN device (point-to-point, the same addresses),
and this process is the wire: it reads every IP packet one side sends and writes it to the
other side after delay + jitter, or drops it with probability `loss`. Per direction the order is
kept (a packet is never released before the one ahead of it, as on a serial line or a switch
port); jitter is normal with the given standard deviation, the delay never below zero; the draws
are seeded, so a setting is repeatable packet for packet. DDS's own reliability works on top of
it (a lost datagram of a reliable topic is repaired after a NACK or a heartbeat); discovery
traffic crosses the same link.

`python -m dp_hil.graph.link VESSEL_NS VESSEL_DEV CONTROL_NS CONTROL_DEV STATS_JSON SPEC` (run
by `dp_hil.graph.netns.two_hosts`): attaches to both devices, prints "ready", forwards until
SIGINT/SIGTERM, then writes its counters to STATS_JSON.
"""

from __future__ import annotations

import fcntl
import heapq
import json
import os
import random
import selectors
import signal
import struct
import sys
import threading
import time
from dataclasses import dataclass
from pathlib import Path

_TUNSETIFF = 0x400454CA
_IFF_TUN, _IFF_NO_PI = 0x0001, 0x1000
MTU = 65535


@dataclass(frozen=True)
class LinkSpec:
    """One link setting: one-way delay and jitter (standard deviation) [ms], loss [0..1]."""

    delay_ms: float = 0.0
    jitter_ms: float = 0.0
    loss: float = 0.0
    seed: int = 1

    def __post_init__(self) -> None:
        for name in ("delay_ms", "jitter_ms"):
            value = getattr(self, name)
            if not 0.0 <= value <= 10_000.0:
                raise ValueError(f"link {name} must be in [0, 10000] ms, got {value}")
        if not 0.0 <= self.loss < 1.0:
            raise ValueError(f"link loss must be in [0, 1), got {self.loss}")

    @classmethod
    def parse(cls, text: str) -> LinkSpec:
        """ "delay=2,jitter=1,loss=0.01" (ms, ms, fraction; a percent sign is accepted)."""
        keys = {"delay": "delay_ms", "jitter": "jitter_ms", "loss": "loss", "seed": "seed"}
        values: dict[str, float | int] = {}
        for part in filter(None, (p.strip() for p in text.split(","))):
            key, sep, value = part.partition("=")
            if not sep or key.strip() not in keys:
                raise ValueError(
                    f"link setting {part!r}: expected key=value with key one of {list(keys)}"
                )
            value = value.strip()
            try:
                number = float(value.rstrip("%")) / (100.0 if value.endswith("%") else 1.0)
            except ValueError:
                raise ValueError(f"link setting {part!r}: {value!r} is not a number") from None
            values[keys[key.strip()]] = int(number) if key.strip() == "seed" else number
        return cls(**values)  # type: ignore[arg-type]

    def label(self) -> str:
        return f"delay {self.delay_ms:g} ms, jitter {self.jitter_ms:g} ms, loss {self.loss:.0%}"

    def argument(self) -> str:
        return f"delay={self.delay_ms},jitter={self.jitter_ms},loss={self.loss},seed={self.seed}"


def _attach(netns: str, device: str) -> int:
    """An fd on the TUN device `device` of namespace netns (made by `ip tuntap add`); the fd
    stays bound to it when this thread goes back."""
    from dp_hil.graph.setns import join

    home = f"/proc/self/task/{threading.get_native_id()}/ns/net"
    back = os.open(home, os.O_RDONLY)  # kept open: the path names this thread's current one
    try:
        join(f"/run/netns/{netns}")
        try:
            fd = os.open("/dev/net/tun", os.O_RDWR | os.O_NONBLOCK)
            flags = _IFF_TUN | _IFF_NO_PI
            fcntl.ioctl(fd, _TUNSETIFF, struct.pack("16sH", device.encode(), flags))
        finally:
            join(f"/proc/self/fd/{back}")
    finally:
        os.close(back)
    return fd


class Wire:
    """Both directions of the link: a queue of (release time, sequence, target fd, packet)."""

    def __init__(self, spec: LinkSpec, ends: dict[str, int]) -> None:
        self.spec = spec
        self.ends = ends  # side -> fd
        self.rng = random.Random(spec.seed)
        self.queue: list[tuple[float, int, str, bytes]] = []
        self.last_release = {side: 0.0 for side in ends}
        self.seq = 0
        self.counts = {
            f"{side}_{what}": 0 for side in ends for what in ("sent", "dropped", "delivered")
        }
        self.delay_sum_ms = {side: 0.0 for side in ends}

    def take(self, side: str, now: float) -> None:
        """Read everything `side` has sent; queue it for the other side or drop it."""
        fd = self.ends[side]
        other = next(s for s in self.ends if s != side)
        while True:
            try:
                packet = os.read(fd, MTU)
            except BlockingIOError:
                return
            self.counts[f"{side}_sent"] += 1
            if self.spec.loss and self.rng.random() < self.spec.loss:
                self.counts[f"{side}_dropped"] += 1
                continue
            delay = self.spec.delay_ms
            if self.spec.jitter_ms:
                delay = max(0.0, self.rng.gauss(delay, self.spec.jitter_ms))
            release = max(now + delay * 1e-3, self.last_release[other])
            self.last_release[other] = release
            self.delay_sum_ms[side] += (release - now) * 1e3
            self.seq += 1
            heapq.heappush(self.queue, (release, self.seq, other, packet))

    def release(self, now: float) -> float | None:
        """Write what is due; returns the seconds until the next packet is (None: none)."""
        while self.queue and self.queue[0][0] <= now:
            _, _, side, packet = heapq.heappop(self.queue)
            try:
                os.write(self.ends[side], packet)
                origin = next(s for s in self.ends if s != side)
                self.counts[f"{origin}_delivered"] += 1
            except OSError:
                pass  # the device is gone (the namespaces are being removed)
        return self.queue[0][0] - now if self.queue else None

    def stats(self) -> dict[str, float | int | str]:
        out: dict[str, float | int | str] = {"setting": self.spec.label(), **self.counts}
        for side, total in self.delay_sum_ms.items():
            delivered = self.counts[f"{side}_delivered"] or 1
            out[f"{side}_mean_delay_ms"] = round(total / delivered, 3)
        return out


def main(argv: list[str]) -> int:
    vessel_ns, vessel_dev, control_ns, control_dev, stats_path, spec_text = argv
    spec = LinkSpec.parse(spec_text)
    stop = []
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: stop.append(True))
    ends = {"vessel": _attach(vessel_ns, vessel_dev), "control": _attach(control_ns, control_dev)}
    wire = Wire(spec, ends)
    selector = selectors.DefaultSelector()
    for side, fd in ends.items():
        selector.register(fd, selectors.EVENT_READ, side)
    print("ready", flush=True)
    try:
        timeout: float | None = None
        while not stop:
            for key, _ in selector.select(0.2 if timeout is None else min(timeout, 0.2)):
                wire.take(str(key.data), time.monotonic())
            timeout = wire.release(time.monotonic())
    finally:
        Path(stats_path).write_text(json.dumps(wire.stats(), indent=2) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
