"""`autopilot run`: the command line of the autopilot node (`firmware/node.py`), as `ship-plant run`'s is
`plant_emulator/run_cli.py`: options, the settings store, the bus and the NMEA 0183 ports, the task loop
until a signal, the duration or the tick count, the summary."""

from __future__ import annotations

import argparse
import faulthandler
import signal
import sys
from collections.abc import Callable
from typing import Any

import can

from bus.cli_common import UsageError, can_open_error, number, print_json
from bus.n2k.claim import make_name
from bus.transports.nmea_ports import LinePort, open_line_port
from firmware.c_app import FIRMWARE_HELP, FIRMWARES
from firmware.c_core import CORE_HELP, CORES, CoreUnavailable, resolve
from firmware.core import io as core_io
from firmware.hal.accept import AcceptPolicy
from firmware.node import DEFAULT_ADDRESS, DEFAULT_UNIQUE, AutopilotNode, build_design, make_core
from firmware.settings import bank_name


def open_can_spec(spec: str) -> can.BusABC:
    """A python-can bus from `socketcan:vcan0 | virtual:NAME | zenoh[:ENDPOINT]` (bus.transports)."""
    from bus.transports.can_spec import open_can

    return open_can(spec)


def add_run_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--can", default="zenoh", metavar="SPEC",
                   help="CAN bus: socketcan:vcan0 | virtual:NAME (in this process only) | zenoh[:ENDPOINT] "
                        "(default zenoh: tcp/127.0.0.1:7447, where `ship-plant run` meets it by default)")
    p.add_argument("--nmea", action="append", metavar="SPEC",
                   help="NMEA 0183 port (repeatable): udp:HOST:PORT | tcp:HOST:PORT | tcp-server:HOST:PORT | "
                        "serial:DEVICE | zenoh[:ENDPOINT] | local:NAME | none (default udp:127.0.0.1:10110)")
    p.add_argument("--heading-from", choices=("n0183", "n2k"), default="n0183",
                   help="where the heading and rate of turn come from: n0183 (HDT/THS and ROT on --nmea, "
                        "default) or n2k (127250 and 127251 on --can)")
    p.add_argument("--speed-from", choices=("n0183", "n2k"), default="n0183",
                   help="where the speed through water comes from: n0183 (VHW on --nmea, default) or n2k "
                        "(128259 on --can)")
    p.add_argument("--clock", choices=("lockstep", "realtime"), default="realtime",
                   help="realtime: the task runs every --ts s of wall clock (default); lockstep: one step "
                        "per System Time 126992 from a `ship-plant run --clock lockstep`, answered at once")
    p.add_argument("--ts", type=float, default=0.1, help="task period, s (0.02..1, default 0.1)")
    p.add_argument("--settings", metavar="FILE", help="persistent settings store (EEPROM emulation file)")
    p.add_argument("--firmware", choices=FIRMWARES, default="python", help=FIRMWARE_HELP)
    p.add_argument("--core", choices=CORES, default="fixed",
                   help=CORE_HELP + "; the twin is firmware/twin_core.py, behind the same step call")
    p.add_argument("--bank", help="controller bank: paper | linearized | FILE.toml (default: the stored one)")
    p.add_argument("--beta", type=float, help="IMC design parameter beta, s (default: the bank's)")
    p.add_argument("--accept-from", action="append", metavar="SRC",
                   help="command source (repeatable): name:0xNAME | addr:N | port:SPEC | any")
    p.add_argument("--address", type=number(0, 251, integer=True), default=DEFAULT_ADDRESS,
                   help=f"preferred NMEA 2000 address, 0..251 (default {DEFAULT_ADDRESS})")
    p.add_argument("--unique", type=number(0, 0x1FFFFF, integer=True, base=0), default=DEFAULT_UNIQUE,
                   help="NAME unique number, 0..0x1FFFFF (default 0x0A0001)")
    p.add_argument("--duration", type=number(0, 1e9, lo_open=True, unit="s"),
                   help="stop after this many seconds (wall clock in realtime)")
    p.add_argument("--ticks", type=number(1, 10**12, integer=True), help="stop after this many steps")
    p.add_argument("--idle-timeout", type=number(0, 86400, lo_open=True, unit="s"), default=10.0,
                   help="lockstep: stop when no System Time arrives for this long, s (default 10; "
                        "before the first one at least 60)")
    p.add_argument("--marker", choices=("auto", "on", "off"), default="auto",
                   help="lockstep: wait for the plant's $PSSTK tick marker on NMEA 0183 (auto: when the "
                        "heading or speed comes over a non-local port)")
    p.add_argument("--json", action="store_true", help="print a JSON summary at exit")


def run_cli(args: argparse.Namespace) -> int:
    from firmware.hal.settings_file import SettingsFile

    store = SettingsFile(args.settings) if args.settings else None
    settings = store.settings if store is not None else SettingsFile.defaults()
    boot_alarms = core_io.ALARM_SETTINGS_CORRUPT if (store is not None and store.corrupt) else 0
    design = build_design(args.bank, args.beta, args.ts, settings)
    cfg: core_io.Config = design.config
    if getattr(args, "firmware", "python") == "c":
        return run_c_node(args, store, cfg)
    try:
        resolved = resolve(getattr(args, "core", "fixed"))
    except CoreUnavailable as exc:
        raise UsageError(f"--core c: {exc}") from None
    if resolved.notice:
        print(f"autopilot: {resolved.notice}", file=sys.stderr)
    core_args = make_core(resolved.build, cfg, boot_alarms, design)
    if store is not None and args.bank and bank_name(args.bank) != settings.bank:
        store.set_bank(bank_name(args.bank))  # the name of the bank it runs (a file's name, not its path)
    policy = AcceptPolicy.parse(args.accept_from)
    if args.ticks is not None and args.ticks <= 0:
        raise UsageError("--ticks must be positive")
    if args.duration is not None and not (args.duration > 0):
        raise UsageError("--duration must be positive")
    specs = args.nmea or ["udp:127.0.0.1:10110"]
    if "none" in specs:
        if len(specs) > 1:
            raise UsageError("--nmea none: no NMEA 0183 port, so no other --nmea beside it")
        src = [f"--{n}-from n0183" for n in ("heading", "speed") if getattr(args, f"{n}_from") == "n0183"]
        if src:
            raise UsageError(f"--nmea none: {' and '.join(src)} needs an NMEA 0183 port "
                             "(or --heading-from n2k --speed-from n2k)")
        specs = []
    try:
        bus = open_can_spec(args.can)
    except (ValueError, OSError, can.CanError) as exc:
        raise UsageError(can_open_error(args.can, exc)) from None
    ports: list[LinePort] = []
    try:
        for spec in specs:
            try:
                ports.append(open_line_port(spec, bind=True))
            except (ValueError, OSError) as exc:
                raise UsageError(f"--nmea {spec}: {exc}") from None
        lockstep = args.clock == "lockstep"
        uses_0183 = args.heading_from == "n0183" or args.speed_from == "n0183"
        wait_marker = args.marker == "on" or (
            args.marker == "auto" and lockstep and uses_0183
            and not all(s.startswith("local:") for s in specs))
        node = AutopilotNode(
            bus, ports, cfg, lockstep=lockstep, heading_from=args.heading_from, speed_from=args.speed_from,
            policy=policy, name=make_name("autopilot", args.unique), address=args.address,
            boot_alarms=boot_alarms, settings=store, wait_marker=wait_marker, **core_args)
        py_node = node

        def _realtime(stop: Callable[[], bool]) -> None:
            lim = args.ticks
            py_node.run_realtime(args.duration, lambda: stop() or (lim is not None and py_node.ticks >= lim))

        stopped = _serve(node, args, lockstep, _realtime)
        summary = node.summary()
        if resolved.notice:
            summary["core_notice"] = resolved.notice
        _check_lockstep_ticks(summary, args, lockstep, stopped)
        # the summary leaves before the ports and the bus close: a transport slow to shut down (Zenoh's
        # session on a loaded machine) or a supervisor that kills the process once its wait runs out then
        # cannot take the run's summary with it
        if args.json:
            print_json(summary)
        else:
            print(f"autopilot: {summary['ticks']} ticks, mode {summary['mode']}, "
                  f"{summary['hal']['dropped_total']} inputs dropped", file=sys.stderr, flush=True)
    finally:
        for p in ports:
            p.close()
        bus.shutdown()
    return 0


def _serve(node: Any, args: argparse.Namespace, lockstep: bool,
           realtime: Callable[[Callable[[], bool]], None]) -> bool:
    """Start `node` (the Python node or the C node) and run it to its end: in lockstep on the plant's System
    Time until --ticks or the idle timeout, in real time through `realtime(stop)`; SIGTERM and SIGINT stop
    it. Whether a signal stopped it."""
    stopping = [False]

    def _stop(signum: int, frame: Any) -> None:
        stopping[0] = True

    signal.signal(signal.SIGTERM, _stop)
    signal.signal(signal.SIGINT, _stop)
    # SIGUSR1: every thread's stack on stderr (a supervisor asks before it kills a process that did not stop)
    # (a process of its own only: called in process, e.g. under pytest's capture, stderr may have no file)
    try:
        faulthandler.register(signal.SIGUSR1, file=sys.stderr.fileno(), all_threads=True)
    except (AttributeError, OSError, ValueError):  # io.UnsupportedOperation is an OSError and a ValueError
        pass
    node.start()
    if lockstep:
        node.run_lockstep(args.idle_timeout, args.ticks, lambda: stopping[0])
    else:
        realtime(lambda: stopping[0])
    return stopping[0]


def _check_lockstep_ticks(summary: dict[str, Any], args: argparse.Namespace, lockstep: bool,
                          stopped: bool) -> None:
    """A lockstep run that saw no System Time (and was not stopped) is the user's wiring: one line."""
    if lockstep and not summary["ticks"] and not stopped:
        raise UsageError(f"no System Time (126992) from a lockstep plant on --can {args.can} within "
                         f"{max(60.0, args.idle_timeout):g} s: start `ship-plant run --clock lockstep` "
                         "with the same --can")


def run_c_node(args: argparse.Namespace, store: Any, cfg: core_io.Config) -> int:
    """`autopilot run --firmware c`: the C node (firmware/c/app on the host board, `firmware.c_app`) on the
    bus, with the configuration of the bank (`cfg`) and the settings file as its store."""
    from firmware.c_app import CAppNode, CAppUnavailable, check_supported, load_lib

    if getattr(args, "core", "fixed") not in ("fixed", "c"):
        raise UsageError(f"--firmware c runs the C node's own core (no --core {args.core})")
    policy = AcceptPolicy.parse(args.accept_from)
    check_supported(args.heading_from, args.speed_from, policy, args.nmea)
    if args.ticks is not None and args.ticks <= 0:
        raise UsageError("--ticks must be positive")
    try:
        lib = load_lib()
    except CAppUnavailable as exc:
        raise UsageError(f"--firmware c: {exc}") from None
    if store is not None and args.bank and bank_name(args.bank) != store.settings.bank:
        store.set_bank(bank_name(args.bank))  # as the Python node: the name of the bank it runs
    try:
        bus = open_can_spec(args.can)
    except (ValueError, OSError, can.CanError) as exc:
        raise UsageError(can_open_error(args.can, exc)) from None
    node = None
    try:
        lockstep = args.clock == "lockstep"
        try:
            node = CAppNode(bus, cfg, lockstep=lockstep, policy=policy, address=args.address,
                            unique=args.unique, settings_path=args.settings, lib=lib)
        except ValueError as exc:  # a bank whose configuration does not fit the C record
            raise UsageError(f"--firmware c: {exc}") from None
        c_node = node

        def _realtime(stop: Callable[[], bool]) -> None:
            lim = args.ticks
            c_node.run_realtime(args.duration, lambda: stop() or (lim is not None and c_node.ticks >= lim),
                                args.ts)

        stopped = _serve(node, args, lockstep, _realtime)
        summary = node.summary()
        _check_lockstep_ticks(summary, args, lockstep, stopped)
        if args.json:
            print_json(summary)
        else:
            print(f"autopilot (C node): {summary['ticks']} ticks, mode {summary['mode']}, "
                  f"{summary['hal']['dropped_total']} inputs dropped", file=sys.stderr, flush=True)
    finally:
        if node is not None:
            node.close()
        bus.shutdown()
    return 0
