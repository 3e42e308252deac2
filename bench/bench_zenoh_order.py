"""Frames of two handles of one process, as another process sees them: reversed pairs, old layout vs new.

    .venv/bin/python bench/bench_zenoh_order.py [--pairs 2000] [--json]

The lockstep flake of issue 14 item 9: in a stand with the autopilot in its own process, the stand process
has two CAN handles, the plant's (the lockstep time master, whose session is the Zenoh router) and the
bridge panel's. The panel's command must reach the autopilot before the System Time 126992 of the tick it
is meant for, or the autopilot takes it a tick late. This bench sends, per pair, a command on the panel's
handle and then a System Time on the plant's, and a child process (the autopilot, a Zenoh client) counts the
pairs whose System Time came first. Side by side, in one run:

* own, back to back:  a Zenoh session per handle (the layout before), the two frames sent one after the other
* own, echo wait:     the same, but the System Time only once the command is back on the plant's handle (what
                      `stand/external_sync.py` waits for before a tick): the stand's protocol before the fix
* shared, back to back / echo wait: the handles share the process's one session (`session="shared"`, the
                      default now)

The child runs this file with ``--role child``. Loopback only, no multicast, no gossip.
"""

from __future__ import annotations

import argparse
import json
import socket
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import can  # noqa: E402

from bus.transports.zenoh_bus import ZenohBus  # noqa: E402

CHANNEL = "order"
CMD_ID = (3 << 26) | (65301 << 8) | 0x30  # the panel's command (proprietary 65301 shape)
TIME_ID = (3 << 26) | (126992 << 8) | 0x84  # the plant's System Time
READY_ID = 0x18EEFF01
STOP_ID = 0x18EEFFFF


def free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def child(endpoint: str) -> int:
    """The autopilot: count the pairs whose System Time came before their command."""
    bus = ZenohBus(CHANNEL, connect=endpoint, session="own")
    try:
        while not bus.wait_for_receivers(0.1):
            pass
        bus.send(can.Message(arbitration_id=READY_ID, data=b""))
        seen_cmd: set[int] = set()
        reversed_pairs = 0
        pairs = 0
        while True:
            m = bus.recv(30.0)
            if m is None or m.arbitration_id == STOP_ID:
                break
            k = int.from_bytes(m.data, "big")
            if m.arbitration_id == CMD_ID:
                seen_cmd.add(k)
            elif m.arbitration_id == TIME_ID:
                pairs += 1
                if k not in seen_cmd:
                    reversed_pairs += 1
        print(json.dumps({"pairs": pairs, "reversed": reversed_pairs}), flush=True)
    finally:
        bus.shutdown()
    return 0


def run_layout(session: str, echo_wait: bool, pairs: int) -> dict[str, Any]:
    ep = f"tcp/127.0.0.1:{free_port()}"
    plant = ZenohBus(CHANNEL, endpoint=ep, session=session)  # the first handle: the router
    panel = ZenohBus(CHANNEL, endpoint=ep, session=session)
    proc = subprocess.Popen([sys.executable, __file__, "--role", "child", "--endpoint", ep],
                            stdout=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 60.0
        while True:  # the child is up and subscribed
            m = plant.recv(0.5)
            if m is not None and m.arbitration_id == READY_ID:
                break
            if time.monotonic() > deadline or proc.poll() is not None:
                raise RuntimeError("the child process did not come up")
        t0 = time.perf_counter()
        for k in range(pairs):
            data = k.to_bytes(4, "big")
            panel.send(can.Message(arbitration_id=CMD_ID, data=data))
            if echo_wait:
                while True:
                    m = plant.recv(5.0)
                    if m is None:
                        raise RuntimeError("the command did not come back on the plant's handle")
                    if m.arbitration_id == CMD_ID and int.from_bytes(m.data, "big") == k:
                        break
            plant.send(can.Message(arbitration_id=TIME_ID, data=data))
            time.sleep(0.0002)  # a tick's worth of other work, so that pairs do not pile up in one batch
        wall = time.perf_counter() - t0
        plant.send(can.Message(arbitration_id=STOP_ID, data=b""))
        out, _ = proc.communicate(timeout=60)
        res = json.loads(out.strip().splitlines()[-1])
        res.update(session=session, echo_wait=echo_wait, wall_s=round(wall, 3),
                   same_session=plant._session is panel._session)
        return res
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
        plant.shutdown()
        panel.shutdown()


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--pairs", type=int, default=2000, help="command + System Time pairs per layout")
    ap.add_argument("--json", action="store_true", help="print one JSON object")
    ap.add_argument("--role", choices=("parent", "child"), default="parent", help=argparse.SUPPRESS)
    ap.add_argument("--endpoint", help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.role == "child":
        return child(args.endpoint)
    if args.pairs <= 0:
        print("bench_zenoh_order: --pairs must be positive", file=sys.stderr)
        return 2
    rows = [run_layout(s, e, args.pairs) for s in ("own", "shared") for e in (False, True)]
    if args.json:
        print(json.dumps({"pairs": args.pairs, "layouts": rows}))
        return 0
    print(f"{'layout':28} {'reversed pairs':>16} {'of':>6}  {'wall s':>7}")
    for r in rows:
        name = f"{r['session']}, {'echo wait' if r['echo_wait'] else 'back to back'}"
        print(f"{name:28} {r['reversed']:>16} {r['pairs']:>6}  {r['wall_s']:>7.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
