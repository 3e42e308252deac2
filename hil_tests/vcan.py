"""Is there a usable vcan0 here, and can we make one? (stdlib only: run-vcan uses it before any venv.)"""

from __future__ import annotations

import os
import shutil
import socket
import subprocess
from pathlib import Path


def vcan_available(channel: str = "vcan0") -> str | None:
    """None when `channel` exists and an AF_CAN raw socket binds to it, else the reason why not."""
    if not Path(f"/sys/class/net/{channel}").exists():
        return f"no {channel} on this machine"
    if not hasattr(socket, "AF_CAN"):
        return "this Python has no socket.AF_CAN"
    try:
        with socket.socket(socket.AF_CAN, socket.SOCK_RAW, socket.CAN_RAW) as s:
            s.bind((channel,))
    except OSError as exc:
        return f"cannot bind a CAN_RAW socket to {channel}: {exc}"
    return None


def try_create_vcan(channel: str = "vcan0") -> str | None:
    """Create and bring up `channel` on this host if it is missing; None on success, else why not."""
    if vcan_available(channel) is None:
        return None
    ip = shutil.which("ip")
    if ip is None:
        return "no ip command (apt-get install iproute2)"
    if not Path(f"/sys/class/net/{channel}").exists():
        if os.geteuid() != 0:
            return f"no {channel}, and creating one needs root"
        if shutil.which("modprobe"):
            subprocess.run(["modprobe", "vcan"], capture_output=True, timeout=30)
        res = subprocess.run([ip, "link", "add", "dev", channel, "type", "vcan"], capture_output=True,
                             text=True, timeout=30)
        if res.returncode != 0:
            return f"ip link add dev {channel} type vcan: {res.stderr.strip() or res.returncode}"
    subprocess.run([ip, "link", "set", "up", channel], capture_output=True, timeout=30)
    return vcan_available(channel)
