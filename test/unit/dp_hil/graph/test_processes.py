"""The launcher's own UDP links take ports no DDS domain maps to (RTPS: 7400 + 250 domain +
...): a system-chosen one (32768 and up) can be one the run's own domain's discovery is sent
to, and its datagrams would reach the link as a stranger's."""

from __future__ import annotations

import socket

from dp_hil.graph.processes import LAUNCHER_PORTS, free_udp_port


def test_a_free_port_is_below_every_dds_port_and_nothing_listens_on_it() -> None:
    ports = {free_udp_port() for _ in range(20)}
    assert all(LAUNCHER_PORTS[0] <= p < LAUNCHER_PORTS[1] <= 7400 for p in ports)
    assert len(ports) > 1  # chosen at random: parallel runs rarely try the same one
    port = ports.pop()
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sock:
        sock.bind(("127.0.0.1", port))
