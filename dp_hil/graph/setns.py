"""Entering a network namespace (setns): the calling thread, or a child before it runs. Used by
the two-host split (netns.py) and the link emulator (link.py), which both need it."""

from __future__ import annotations

import ctypes
import os
from collections.abc import Callable

_CLONE_NEWNET = 0x40000000


def join(path: str) -> None:
    """Move the calling thread into the network namespace at path (/run/netns/NAME, or a
    /proc/.../ns/net to go back); threads and processes it starts afterwards are in it too."""
    libc = ctypes.CDLL("libc.so.6", use_errno=True)
    fd = os.open(path, os.O_RDONLY)
    try:
        if libc.setns(fd, _CLONE_NEWNET) != 0:
            errno = ctypes.get_errno()
            raise OSError(errno, f"setns into {path}: {os.strerror(errno)}")
    finally:
        os.close(fd)


def preexec_into(netns: str) -> Callable[[], None]:
    """A Popen preexec_fn that moves the child into netns before it runs."""

    def move() -> None:
        try:
            join(f"/run/netns/{netns}")
        except OSError:
            os._exit(70)

    return move
