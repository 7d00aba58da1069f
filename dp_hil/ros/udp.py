"""UDP datagrams into a node: a thread receives and hands each datagram, with its arrival time
and sender, to the node's callback at once, on that thread (no executor hop, no period to wait:
the pinned EventsExecutor has no guard conditions to wake it with). The callback runs under
`lock`, which the node's executor callbacks that share its state take too. rclpy publishers may
be used from any thread."""

from __future__ import annotations

import select
import socket
import threading
import time
from collections.abc import Callable

DATAGRAM = 65535
Address = tuple[str, int]


class UdpReceiver:
    """Listens on host:port; on_datagram(received [s, wall clock], data, sender) runs on the
    receiving thread under `lock`. ValueError naming the address when it cannot listen there."""

    def __init__(
        self, host: str, port: int, on_datagram: Callable[[float, bytes, Address], None]
    ) -> None:
        if not 1 <= port <= 65535:
            raise ValueError(f"port must be 1-65535, got {port}")
        self.address = f"udp://{host}:{port}"
        sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        try:
            sock.bind((host, port))
        except OSError as exc:
            sock.close()
            raise ValueError(f"cannot listen on {self.address}: {exc}") from None
        sock.setblocking(False)
        self._sock = sock
        self._on_datagram = on_datagram
        self.lock = threading.Lock()
        self._running = True
        self._thread = threading.Thread(target=self._receive, name="udp", daemon=True)
        self._thread.start()

    def _receive(self) -> None:
        while self._running:
            ready, _, _ = select.select([self._sock], [], [], 0.2)
            if not ready:
                continue
            arrived = []  # everything the socket holds first: a burst must not overflow it
            while True:
                try:
                    data, sender = self._sock.recvfrom(DATAGRAM)
                except BlockingIOError:
                    break
                except OSError:
                    return
                arrived.append((time.time(), data, sender))
            with self.lock:
                for item in arrived:
                    self._on_datagram(*item)

    def close(self) -> None:
        self._running = False
        self._thread.join(timeout=1.0)
        self._sock.close()
