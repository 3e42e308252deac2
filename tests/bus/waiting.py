"""Waiting in the bus tests: on a condition, with a deadline (never a sleep that hopes the other side is
ready; the CI machine may be loaded)."""

from __future__ import annotations

import time
from collections.abc import Callable


def wait_until(ready: Callable[[], bool], what: str, timeout: float = 10.0) -> None:
    """Poll `ready` until it is true; fail the test after `timeout` seconds."""
    deadline = time.monotonic() + timeout
    while not ready():
        if time.monotonic() > deadline:
            raise AssertionError(f"timed out after {timeout} s waiting for {what}")
        time.sleep(0.005)


def virtual_receivers(channel: str) -> int:
    """How many python-can virtual buses are open on `channel` (a thread's bus has joined when it counts)."""
    from can.interfaces import virtual

    with virtual.channels_lock:
        return len(virtual.channels.get(channel, []))
