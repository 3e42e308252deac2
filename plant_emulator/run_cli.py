"""`ship-plant run`'s command line: its arguments and the run loop around `PlantNode`."""

from __future__ import annotations

import argparse
import math
import signal
import sys
import time
from typing import Any

import can

from bus.cli_common import UsageError, print_json

from .node import AUTOPILOT_NAME, PlantNode, open_line_port
from .plant import Plant, PlantConfig


# ---- console ---------------------------------------------------------------------------------------------
def add_run_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--can", default="virtual:stand", metavar="SPEC",
                   help="CAN bus: socketcan:vcan0 | virtual:NAME | zenoh[:ENDPOINT] (default virtual:stand)")
    p.add_argument("--nmea", default="udp:127.0.0.1:10110", metavar="SPEC",
                   help="NMEA 0183 port: udp:HOST:PORT | tcp:HOST:PORT | tcp-server:HOST:PORT | "
                        "serial:DEVICE | "
                        "zenoh[:ENDPOINT] | local:NAME | none (default udp:127.0.0.1:10110)")
    p.add_argument("--heading-from", choices=("n0183", "n2k"), default="n0183",
                   help="where the autopilot takes the heading from: NMEA 0183 HDT/ROT or NMEA 2000 "
                        "127250/127251")
    p.add_argument("--speed-from", choices=("n0183", "n2k"), default="n0183",
                   help="NMEA 0183 VHW or NMEA 2000 128259")
    p.add_argument("--clock", choices=("lockstep", "realtime"), default="realtime")
    p.add_argument("--model", choices=("container", "paper"), default="container")
    p.add_argument("--steering", choices=("mss", "paper"), help="steering-gear profile (default per model)")
    p.add_argument("--sea", default="calm", help="sea state: calm | moderate | rough")
    p.add_argument("--speed", type=float, help="initial speed, m/s")
    p.add_argument("--heading", type=float, default=0.0, help="initial heading, degrees true")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--h", type=float, default=0.1, help="plant step, s (default 0.1)")
    p.add_argument("--ts", type=float, default=0.1, help="tick (control period), s; a multiple of h")
    p.add_argument("--duration", type=float, default=60.0, help="simulated seconds to run (default 60)")
    p.add_argument("--answer-timeout", type=float, default=1.0,
                   help="lockstep: wall seconds to wait for the autopilot's answer before a missed tick")
    p.add_argument("--wait-autopilot", type=float, default=10.0,
                   help="wall seconds to wait at start for the autopilot's address claim (default 10)")
    p.add_argument("--autopilot-name", type=lambda s: int(s, 0), default=AUTOPILOT_NAME,
                   help="NAME whose 127245 orders the steering gear follows (default the autopilot's)")
    p.add_argument("--marker", choices=("auto", "on", "off"), default="auto",
                   help="lockstep: send $PSSTK tick markers after each tick's sentences "
                        "(auto: on a non-local port)")
    p.add_argument("--json", action="store_true", help="print a JSON summary at exit")


def _finite(name: str, v: float | None, positive: bool = False) -> None:
    if v is None:
        return
    if not math.isfinite(v) or (positive and v <= 0):
        raise UsageError(f"--{name} {v!r} must be a finite{' positive' if positive else ''} number")


def run_cli(args: argparse.Namespace) -> int:
    for n in ("h", "ts", "duration", "answer_timeout"):
        _finite(n.replace("_", "-"), getattr(args, n), positive=True)
    _finite("heading", args.heading)
    n = args.ts / args.h
    if abs(n - round(n)) > 1e-9 or round(n) < 1:
        raise UsageError(f"--ts {args.ts} must be a multiple of --h {args.h}")
    _finite("speed", args.speed, positive=True)
    try:
        plant = Plant(PlantConfig(model=args.model, h=args.h, steering=args.steering, speed=args.speed,
                                  heading=math.radians(args.heading) % (2 * math.pi), sea=args.sea,
                                  seed=args.seed))
    except (ValueError, KeyError) as exc:
        raise UsageError(str(exc)) from None
    return _run(args, plant)


def _open(args: argparse.Namespace) -> tuple[can.BusABC, Any]:
    from bus.transports.can_spec import open_can

    try:
        bus = open_can(args.can)
    except (ValueError, OSError, can.CanError) as exc:
        raise UsageError(f"--can {args.can}: {exc}") from None
    port = None
    if args.nmea != "none":
        try:
            port = open_line_port(args.nmea)
        except (ValueError, OSError) as exc:
            bus.shutdown()
            raise UsageError(f"--nmea {args.nmea}: {exc}") from None
    return bus, port


def _run(args: argparse.Namespace, plant: Plant) -> int:
    bus, port = _open(args)
    lockstep = args.clock == "lockstep"
    uses_0183 = args.heading_from == "n0183" or args.speed_from == "n0183"
    marker = args.marker == "on" or (args.marker == "auto" and lockstep and uses_0183
                                     and not args.nmea.startswith("local:"))
    stopping = [False]

    def _stop(signum: int, frame: Any) -> None:
        stopping[0] = True

    signal.signal(signal.SIGTERM, _stop)
    signal.signal(signal.SIGINT, _stop)
    try:
        t_wall0 = time.monotonic()
        if lockstep:
            node = PlantNode(plant, bus, port, ts=args.ts, heading_from=args.heading_from,
                             speed_from=args.speed_from, autopilot_name=args.autopilot_name, marker=marker,
                             answer_timeout=args.answer_timeout)
            # boot: claim, then find the autopilot (simulated time stands at -0.5 s .. 0)
            node.sim_t = -0.5
            node.start()
            deadline = time.monotonic() + args.wait_autopilot
            last_req = -1.0
            while node.sim_t < 0.0 or node.autopilot_address() is None:
                if node.sim_t < 0.0:
                    node.sim_t = min(0.0, node.sim_t + 0.1)
                now = time.monotonic()
                if node.gear.claimed and now - last_req > 0.2:
                    node.request_claims()
                    last_req = now
                node.dispatch(0.02)
                if now > deadline or stopping[0]:
                    break
            if node.autopilot_address() is None and not stopping[0]:
                raise UsageError(f"no autopilot (NAME 0x{args.autopilot_name:016X}) claimed an address on "
                                 f"{args.can} within {args.wait_autopilot:g} s (--wait-autopilot)")
            n_ticks = int(round(args.duration / args.ts))
            t_run0 = time.monotonic()
            for _ in range(n_ticks):
                if stopping[0]:
                    break
                node.lockstep_tick()
            wall = time.monotonic() - t_run0
        else:
            node = PlantNode(plant, bus, port, ts=plant.h, heading_from=args.heading_from,
                             speed_from=args.speed_from, autopilot_name=args.autopilot_name,
                             clock=lambda: time.time(), lockstep=False)
            node.start()
            n_ticks = int(round(args.duration / plant.h))
            t_run0 = time.monotonic()
            next_t = t_run0
            last_req = -1.0
            for _ in range(n_ticks):
                if stopping[0]:
                    break
                while True:
                    now = time.monotonic()
                    if now >= next_t:
                        break
                    node.dispatch(min(next_t - now, 0.05))
                if node.gear.claimed and node.autopilot_address() is None and now - last_req > 1.0:
                    node.request_claims()
                    last_req = now
                node.publish()
                node.dispatch(0.0)
                node.answered = True  # no handshake in real time
                node.advance()
                next_t += plant.h
            wall = time.monotonic() - t_run0
        summary = node.summary()
        summary["wall_s"] = wall
        summary["ticks_per_s"] = summary["ticks"] / wall if wall > 0 else None
        summary["clock"] = args.clock
        summary["wait_s"] = t_run0 - t_wall0
    finally:
        if "node" in locals():
            node.close()
        if port is not None:
            port.close()
        bus.shutdown()
    if args.json:
        print_json(summary)
    else:
        print(f"ship-plant: {summary['ticks']} ticks, {summary['missed_ticks']} missed", file=sys.stderr)
    return 0


__all__ = ["add_run_arguments", "run_cli"]
