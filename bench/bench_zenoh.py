"""Two processes over Zenoh on loopback: round-trip latency and lockstep ticks per second.

    .venv/bin/python bench/bench_zenoh.py [--n 2000] [--ticks 5000] [--json]

The parent opens a `ZenohBus` as a router on a free tcp/127.0.0.1 port and starts a child process that joins
it as a client (the stand's default layout). Measured, in one run:

* rtt      one 8-byte CAN frame to the child and back (python-can `send`/`recv` through ZenohBus on both
           sides); 50 warm-up frames discarded; min, median, p99, max.
* lockstep a lockstep-shaped exchange: each tick the parent (the plant, time master) sends a 126992-like
           System Time frame carrying the tick number, the child (the autopilot) answers with a 127245-like
           Rudder frame carrying it back, and the parent starts the next tick only when the answer has come.
           Ticks per second over ``--ticks`` ticks. Variant ``lockstep-full``: per tick the plant also sends a
           rudder-position frame first (2 frames), the autopilot answers with 127245 and a 4-frame fast-packet
           127237 (5 frames).
* express  the same two figures with ``express=True`` on both sides (each frame sent by itself), side by side
* baseline the same round trip with bare Zenoh sessions (put/subscribe, no python-can), and a plain UDP echo
           between the two processes, to show what the python-can layer costs.

The child runs this file with ``--role``; nothing else is needed. Loopback only, no multicast, no gossip.
"""

from __future__ import annotations

import argparse
import json
import os
import queue
import socket
import statistics
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import can  # noqa: E402

from bus.transports.zenoh_bus import ZenohBus  # noqa: E402

PING_ID = 0x18EEFF01
SYSTIME_ID = (3 << 26) | (126992 << 8) | 0x84  # plant's GNSS node
RUDDER_POS_ID = (2 << 26) | (127245 << 8) | 0x81  # plant's steering gear
RUDDER_ORDER_ID = (2 << 26) | (127245 << 8) | 0x80  # autopilot
HTC_STATUS_ID = (2 << 26) | (127237 << 8) | 0x80  # autopilot
STOP_ID = 0x18EEFFFF
CHANNEL = "bench"
RECV_TIMEOUT = 2.0


def free_port(kind: int = socket.SOCK_STREAM) -> int:
    with socket.socket(socket.AF_INET, kind) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def percentiles(samples: list[float]) -> dict[str, float]:
    s = sorted(samples)
    return {"n": len(s), "min_us": s[0] * 1e6, "median_us": statistics.median(s) * 1e6,
            "p99_us": s[min(len(s) - 1, int(0.99 * len(s)))] * 1e6, "max_us": s[-1] * 1e6}


# ---------------------------------------------------------------------------------------------------------
# child roles
# ---------------------------------------------------------------------------------------------------------

def child_bus(endpoint: str, express: bool) -> int:
    """The autopilot side: echo pings; answer each System Time with the tick's rudder order (and status)."""
    bus = ZenohBus(CHANNEL, connect=endpoint, express=express)
    print("ready", flush=True)
    try:
        while True:
            m = bus.recv(10.0)
            if m is None or m.arbitration_id == STOP_ID:
                return 0
            if m.arbitration_id == PING_ID:
                bus.send(can.Message(arbitration_id=PING_ID + 1, data=m.data))
            elif m.arbitration_id == SYSTIME_ID:
                full = m.data[7] == 1
                bus.send(can.Message(arbitration_id=RUDDER_ORDER_ID, data=m.data[:4] + b"\xff\xff\xff\xff"))
                if full:
                    for k in range(4):
                        bus.send(can.Message(arbitration_id=HTC_STATUS_ID, data=bytes([k]) + bytes(7)))
    finally:
        bus.shutdown()


def child_zenoh(endpoint: str) -> int:
    from bus.transports.zenoh_config import open_session

    session, _ = open_session(connect=endpoint)
    pub = session.declare_publisher("bench/raw/pong")
    q: queue.SimpleQueue[bytes] = queue.SimpleQueue()
    sub = session.declare_subscriber("bench/raw/ping", lambda s: q.put(s.payload.to_bytes()))
    print("ready", flush=True)
    try:
        while True:
            try:
                data = q.get(timeout=10.0)
            except queue.Empty:
                return 0
            if data == b"stop":
                return 0
            pub.put(data)
    finally:
        sub.undeclare()
        session.close()


def child_udp(port: int) -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", port))
        s.settimeout(10.0)
        print("ready", flush=True)
        while True:
            try:
                data, addr = s.recvfrom(64)
            except TimeoutError:
                return 0
            if data == b"stop":
                return 0
            s.sendto(data, addr)


def spawn(*args: str) -> subprocess.Popen[str]:
    proc = subprocess.Popen([sys.executable, __file__, *args], stdout=subprocess.PIPE, text=True,
                            env={**os.environ, "PYTHONUNBUFFERED": "1"})
    assert proc.stdout is not None
    line = proc.stdout.readline().strip()
    if line != "ready":
        proc.kill()
        raise RuntimeError(f"child {args[:2]} did not start: {line!r}")
    return proc


class ChildExited(RuntimeError):
    """The other process of an exchange is gone (every later tick would wait out its receive timeout)."""


def _check_child(proc: subprocess.Popen[str]) -> None:
    code = proc.poll()
    if code is not None:
        raise ChildExited(f"the echoing child exited (code {code}) during the exchange")


def finish(proc: subprocess.Popen[str]) -> None:
    try:
        proc.wait(timeout=10)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait()


# ---------------------------------------------------------------------------------------------------------
# measurements
# ---------------------------------------------------------------------------------------------------------

def measure_bus(n: int, ticks: int, express: bool, warmup: int = 50) -> dict[str, Any]:
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    bus = ZenohBus(CHANNEL, listen=endpoint, express=express)
    proc = spawn("--role", "bus", "--endpoint", endpoint, *(["--express"] if express else []))
    out: dict[str, Any] = {"endpoint": endpoint, "express": express}
    try:
        if not bus.wait_for_receivers(10.0):
            raise RuntimeError("the child never subscribed")
        rtts: list[float] = []
        lost = 0
        for i in range(n + warmup):
            data = i.to_bytes(4, "little") + bytes(4)
            t0 = time.perf_counter()
            bus.send(can.Message(arbitration_id=PING_ID, data=data))
            m = bus.recv(RECV_TIMEOUT)
            dt = time.perf_counter() - t0
            if m is None or bytes(m.data) != data:
                lost += 1
                _check_child(proc)
                continue
            if i >= warmup:
                rtts.append(dt)
        out["rtt"] = {**percentiles(rtts), "lost": lost}
        for name, full in (("lockstep", False), ("lockstep_full", True)):
            missed = 0
            answers = 5 if full else 1
            t0 = time.perf_counter()
            for k in range(ticks):
                tick = k.to_bytes(4, "little")
                if full:
                    bus.send(can.Message(arbitration_id=RUDDER_POS_ID, data=bytes(8)))
                bus.send(can.Message(arbitration_id=SYSTIME_ID, data=tick + b"\xff\xff\xff" +
                                     (b"\x01" if full else b"\x00")))
                got = 0
                ok = False
                while got < answers:
                    m = bus.recv(RECV_TIMEOUT)
                    if m is None:
                        _check_child(proc)
                        break
                    got += 1
                    if m.arbitration_id == RUDDER_ORDER_ID and bytes(m.data[:4]) == tick:
                        ok = True
                if not ok or got < answers:
                    missed += 1
            elapsed = time.perf_counter() - t0
            out[name] = {"ticks": ticks, "seconds": elapsed, "ticks_per_second": ticks / elapsed,
                         "missed": missed, "frames_per_tick": (2 if full else 1) + answers}
        bus.send(can.Message(arbitration_id=STOP_ID, data=b""))
    finally:
        finish(proc)
        bus.shutdown()
    return out


def measure_raw_zenoh(n: int, warmup: int = 50) -> dict[str, Any]:
    from bus.transports.zenoh_config import open_session

    endpoint = f"tcp/127.0.0.1:{free_port()}"
    session, _ = open_session(listen=endpoint)
    pub = session.declare_publisher("bench/raw/ping")
    q: queue.SimpleQueue[bytes] = queue.SimpleQueue()
    sub = session.declare_subscriber("bench/raw/pong", lambda s: q.put(s.payload.to_bytes()))
    proc = spawn("--role", "zenoh", "--endpoint", endpoint)
    rtts: list[float] = []
    lost = 0
    try:
        deadline = time.monotonic() + 10
        while not getattr(pub.matching_status, "matching", False) and time.monotonic() < deadline:
            time.sleep(0.005)
        for i in range(n + warmup):
            data = i.to_bytes(4, "little") + bytes(10)
            t0 = time.perf_counter()
            pub.put(data)
            try:
                back = q.get(timeout=RECV_TIMEOUT)
            except queue.Empty:
                lost += 1
                continue
            dt = time.perf_counter() - t0
            if back != data:
                lost += 1
            elif i >= warmup:
                rtts.append(dt)
        pub.put(b"stop")
    finally:
        finish(proc)
        sub.undeclare()
        session.close()
    return {**percentiles(rtts), "lost": lost}


def measure_udp(n: int, warmup: int = 50) -> dict[str, Any]:
    port = free_port(socket.SOCK_DGRAM)
    proc = spawn("--role", "udp", "--port", str(port))
    rtts: list[float] = []
    lost = 0
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.settimeout(RECV_TIMEOUT)
        try:
            for i in range(n + warmup):
                data = i.to_bytes(4, "little") + bytes(10)
                t0 = time.perf_counter()
                s.sendto(data, ("127.0.0.1", port))
                try:
                    back, _ = s.recvfrom(64)
                except TimeoutError:
                    lost += 1
                    continue
                dt = time.perf_counter() - t0
                if i >= warmup and back == data:
                    rtts.append(dt)
            s.sendto(b"stop", ("127.0.0.1", port))
        finally:
            finish(proc)
    return {**percentiles(rtts), "lost": lost}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--n", type=int, default=2000, help="round trips per latency figure")
    ap.add_argument("--ticks", type=int, default=5000, help="lockstep ticks per figure")
    ap.add_argument("--json", action="store_true", help="print one JSON object")
    ap.add_argument("--role", choices=("bus", "zenoh", "udp"), help=argparse.SUPPRESS)
    ap.add_argument("--endpoint", help=argparse.SUPPRESS)
    ap.add_argument("--port", type=int, help=argparse.SUPPRESS)
    ap.add_argument("--express", action="store_true", help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.role == "bus":
        return child_bus(args.endpoint, args.express)
    if args.role == "zenoh":
        return child_zenoh(args.endpoint)
    if args.role == "udp":
        return child_udp(args.port)
    if args.n < 10 or args.ticks < 10:
        print("bench_zenoh: error: --n and --ticks must be at least 10", file=sys.stderr)
        return 2
    res: dict[str, Any] = {"bus": measure_bus(args.n, args.ticks, express=False),
                           "bus_express": measure_bus(args.n, args.ticks, express=True),
                           "raw_zenoh": measure_raw_zenoh(args.n), "udp": measure_udp(args.n)}
    res["python"] = sys.version.split()[0]
    res["cpus"] = os.cpu_count()
    if args.json:
        print(json.dumps(res))
        return 0
    print(f"two processes on loopback, {res['cpus']} CPUs, Python {res['python']}")
    print(f"{'round trip (8-byte frame)':<34}{'n':>6}{'min':>9}{'median':>9}{'p99':>9}{'max':>9}  lost  (us)")
    rows = (("ZenohBus (default, batched)", res["bus"]["rtt"]),
            ("ZenohBus express=True", res["bus_express"]["rtt"]),
            ("bare Zenoh put/subscribe", res["raw_zenoh"]), ("plain UDP echo", res["udp"]))
    for name, r in rows:
        print(f"{name:<34}{r['n']:>6}{r['min_us']:>9.0f}{r['median_us']:>9.0f}{r['p99_us']:>9.0f}"
              f"{r['max_us']:>9.0f}{r['lost']:>6}")
    for key, label in (("bus", "default"), ("bus_express", "express=True")):
        for name in ("lockstep", "lockstep_full"):
            r = res[key][name]
            print(f"{name:<14} {label:<13} {r['frames_per_tick']} frames/tick: {r['ticks_per_second']:8.0f} "
                  f"ticks/s ({r['ticks']} ticks in {r['seconds']:.2f} s, {r['missed']} missed)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
