"""The allocator's command_udp parameter (dp_allocation/params.py): where its commands go as the
UDP command datagram, or nowhere but thrust/command; anything else refused by name."""

from __future__ import annotations

import pytest

from dp_allocation.params import ALLOCATOR, udp_target


def test_a_target_is_host_and_port_or_a_port_on_the_loopback_address() -> None:
    assert udp_target("command_udp", "") is None
    assert udp_target("command_udp", "10.0.0.2:10111") == ("10.0.0.2", 10111)
    assert udp_target("command_udp", "10111") == ("127.0.0.1", 10111)
    assert ALLOCATOR.settings({"command_udp": "127.0.0.1:9"}).command_udp == ("127.0.0.1", 9)


@pytest.mark.parametrize("text", ["host:", "host:port", "127.0.0.1:0", "127.0.0.1:70000"])
def test_anything_else_is_refused_by_name(text: str) -> None:
    with pytest.raises(ValueError, match=r"command_udp: expected HOST:PORT"):
        udp_target("command_udp", text)
