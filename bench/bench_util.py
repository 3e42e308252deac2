"""Helpers the lockstep benches share (bench_lockstep.py, lockstep_blocks.py, profile_plant_tick.py):
a free loopback port, a process's CPU from /proc, and a plant node's boot until the autopilot process has
claimed its address. Imported as `bench_util` (each bench runs with bench/ first on sys.path)."""

from __future__ import annotations

import math
import os
import socket
import subprocess
import time
from typing import Any


def free_port(kind: int = socket.SOCK_STREAM) -> int:
    """A loopback port the system gives out now (TCP unless `kind` says UDP)."""
    with socket.socket(socket.AF_INET, kind) as so:
        so.bind(("127.0.0.1", 0))
        return int(so.getsockname()[1])


def proc_cpu(pid: int) -> float:
    """CPU seconds (user + system) of a process so far, from /proc (Linux); NaN elsewhere."""
    try:
        with open(f"/proc/{pid}/stat") as f:
            fields = f.read().rsplit(")", 1)[1].split()
        return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")
    except (OSError, ValueError, IndexError):
        return math.nan


def boot_until_claimed(node: Any, proc: subprocess.Popen[bytes] | None, deadline_s: float) -> bool:
    """Start a lockstep plant node at sim time -0.5 s and run its boot (the gear asking who is who every
    0.2 s once it has claimed) until the autopilot process has claimed its address: False if it has not
    within `deadline_s` wall seconds or the process ended."""
    node.sim_t = -0.5
    node.start()
    deadline = time.monotonic() + deadline_s
    last = 0.0
    while node.sim_t < 0.0 or node.autopilot_address() is None:
        node.sim_t = min(0.0, node.sim_t + 0.1)
        if node.gear.claimed and time.monotonic() - last > 0.2:
            node.request_claims()
            last = time.monotonic()
        node.dispatch(0.02)
        if time.monotonic() > deadline or (proc is not None and proc.poll() is not None):
            return False
    return True
