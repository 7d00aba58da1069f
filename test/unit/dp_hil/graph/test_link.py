"""The user-space link of --split netns (dp_hil.graph.link): its settings, and the wire's delay,
order and loss, on pipes (each write one packet, taken before the next)."""

from __future__ import annotations

import os

import pytest

from dp_hil.graph.link import LinkSpec, Wire


def test_link_settings_parse_and_bad_ones_are_named() -> None:
    assert LinkSpec.parse("delay=10,jitter=1,loss=1%") == LinkSpec(10.0, 1.0, 0.01)
    assert LinkSpec.parse("loss=0.05, seed=7") == LinkSpec(0.0, 0.0, 0.05, 7)
    with pytest.raises(ValueError, match="key one of"):
        LinkSpec.parse("latency=3")
    with pytest.raises(ValueError, match="'x' is not a number"):
        LinkSpec.parse("delay=x")
    with pytest.raises(ValueError, match="loss must be in"):
        LinkSpec.parse("loss=1.5")
    with pytest.raises(ValueError, match="delay_ms must be in"):
        LinkSpec(delay_ms=-1.0)
    assert LinkSpec.parse(LinkSpec(2.0, 1.0, 0.01, 3).argument()) == LinkSpec(2.0, 1.0, 0.01, 3)


def _wire(spec: LinkSpec) -> tuple[Wire, int, int, int]:
    """A wire whose vessel end reads from a pipe and whose control end writes to one."""
    vessel_in, vessel_out = os.pipe()  # what the vessel sends: written by the test
    control_in, control_out = os.pipe()  # what reaches the control side: read by the test
    os.set_blocking(vessel_in, False)
    wire = Wire(spec, {"vessel": vessel_in, "control": control_out})
    return wire, vessel_out, control_in, vessel_in


def test_the_wire_delays_in_order_and_drops_the_set_fraction() -> None:
    spec = LinkSpec(delay_ms=5.0, jitter_ms=2.0, loss=0.05, seed=11)
    wire, send, receive, _ = _wire(spec)
    os.set_blocking(receive, False)
    n = 4000
    released: list[float] = []
    for i in range(n):
        os.write(send, i.to_bytes(4, "big"))
        wire.take("vessel", now=i * 1e-3)  # one packet per ms
    delivered = []
    t = 0.0
    while wire.queue:
        t = wire.queue[0][0]
        wire.release(t)
        released.append(t)
        while True:
            try:
                chunk = os.read(receive, 4096)
            except BlockingIOError:
                break
            delivered += [int.from_bytes(chunk[k : k + 4], "big") for k in range(0, len(chunk), 4)]
    dropped = wire.counts["vessel_dropped"]
    assert wire.counts["vessel_sent"] == n
    assert dropped + len(delivered) == n == dropped + wire.counts["vessel_delivered"]
    assert 0.035 < dropped / n < 0.065  # 5 % of 4000: 200 +- 3 sigma (~41)
    assert delivered == sorted(delivered)  # the order is kept
    assert released == sorted(released)
    mean = float(wire.stats()["vessel_mean_delay_ms"])
    assert 5.0 <= mean < 7.0  # the delay never below the set one's draw, order adds a little


def test_the_same_seed_drops_the_same_packets() -> None:
    def dropped(seed: int) -> list[int]:
        wire, send, _, _ = _wire(LinkSpec(loss=0.2, seed=seed))
        out = []
        for i in range(300):
            os.write(send, b"x")
            before = wire.counts["vessel_dropped"]
            wire.take("vessel", now=0.0)
            if wire.counts["vessel_dropped"] > before:
                out.append(i)
        return out

    assert dropped(3) == dropped(3) != dropped(4)
