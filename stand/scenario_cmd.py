"""`stand run SCENARIO.toml [--out DIR]`: run one scenario, leave a run folder."""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from bus.cli_common import UsageError, print_json, writable_dir
from firmware.c_core import CORE_HELP
from stand import drive
from stand import scenario as S


def add_parser(subparsers) -> None:  # type: ignore[no-untyped-def]
    p = subparsers.add_parser(
        "run",
        help="run a scenario file (TOML) and write its run folder",
        description="Run a scenario (a TOML file, or the name of a shipped one: "
        + ", ".join(s.stem for s in S.shipped())
        + ") and write the run folder: candump.log.gz, nmea0183.log.gz (--logs plain: candump.log, "
        "nmea0183.log), timeseries.csv, metrics.json, plots/*.png, report.md, scenario.toml.",
    )
    p.add_argument("scenario", help="scenario file or shipped scenario name")
    p.add_argument("--out", type=Path, help="run folder (default runs/<name>-<time>)")
    p.add_argument(
        "--can",
        help="CAN transport spec (socketcan:vcan0 | virtual:NAME | zenoh[:ENDPOINT]); "
        "overrides the scenario's bus.can",
    )
    p.add_argument("--nmea", help="NMEA 0183 port spec; overrides the scenario's bus.nmea")
    p.add_argument("--seed", type=int, help="overrides the scenario's seed")
    p.add_argument("--bank", help="overrides autopilot.bank: paper | linearized | fixed-unom | FILE.toml")
    p.add_argument("--beta", type=float, help="overrides autopilot.beta (s)")
    p.add_argument("--switching", choices=S.SWITCHING, help="overrides autopilot.switching")
    add_core_options(p)
    add_log_options(p)
    p.add_argument("--json", action="store_true", help="print metrics.json on stdout (one JSON object)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("--list", action="store_true", help=argparse.SUPPRESS)
    p.set_defaults(func=run)


def add_core_options(p: argparse.ArgumentParser) -> None:
    """--rudder-limit, --core and --law (shared by `stand run` and `stand crossing`)."""
    p.add_argument(
        "--rudder-limit",
        type=float,
        metavar="DEG",
        help="the autopilot's rudder limit setting, deg (overrides autopilot.rudder_limit_deg; default: the "
        "steering gear's maximum angle)",
    )
    p.add_argument(
        "--core",
        choices=S.CORES,
        help=CORE_HELP + "; overrides autopilot.core (c and python write the same run folder)",
    )
    p.add_argument(
        "--autopilot",
        choices=("node", "pil", "c"),
        help="node: the Python firmware node (default) | pil: the firmware in C on QEMU's Cortex-M4 "
        "(`autopilot pil`: its SLCAN line on the stand's bus, Zenoh on a free port unless --can names a bus; "
        "all-NMEA 2000 wiring; the image's paper bank: --bank paper or the paper plant) | c: the C node "
        "(firmware/c/app, the whole firmware in C, on the host: in process through ctypes, or `autopilot "
        "run --firmware c` when --can names a bus, then all-NMEA 2000 wiring; any bank)",
    )
    p.add_argument(
        "--law",
        choices=S.LAWS,
        help="control law: planned (the planned turn, default) | paper (the paper's PID); overrides "
        "autopilot.law",
    )
    p.add_argument(
        "--weather",
        metavar="off|1..7|auto",
        help="the autopilot's weather setting (yaw deadband): off | 1..7 (manual, 0.25 deg each) | "
        "auto (the sea law; default); overrides autopilot.weather",
    )
    p.add_argument(
        "--wave-model",
        choices=S.WAVE_MODELS,
        help="the plant's wave yaw: resonator (narrow-band at the encounter frequency, the default) | "
        "gauss-markov (the broadband sea before issue 12's sea model); overrides sea.wave_model",
    )


def add_log_options(p: argparse.ArgumentParser) -> None:
    """--logs and --log-every (shared by `stand run` and `stand crossing`)."""
    p.add_argument(
        "--logs",
        choices=("gz", "plain"),
        default="gz",
        help="the run folder's bus logs: gz (candump.log.gz, nmea0183.log.gz; default: about a tenth of the "
        "size, read by `zcat LOG | canplayer` and `stand sniff --file`) | plain (candump.log, nmea0183.log)",
    )
    p.add_argument(
        "--log-every",
        type=int,
        metavar="N",
        help="the bus logs keep every N-th time stamp only (each kept whole: every frame and sentence of "
        "that tick); default 1 (all). Metrics, time series and plots do not change",
    )


def apply_autopilot_overrides(sc: S.Scenario, args: argparse.Namespace) -> None:
    """--bank, --beta, --switching, --rudder-limit, --core onto a scenario (shared by `stand run` and
    `stand crossing`)."""
    if args.bank:
        sc.bank = S.resolve_bank(args.bank)
    if args.beta is not None:
        if not args.beta > 0:
            raise UsageError("--beta must be > 0")
        sc.beta = args.beta
    if args.switching:
        sc.switching = args.switching
    if getattr(args, "rudder_limit", None) is not None:
        problem = S.check_rudder_limit(args.rudder_limit, sc.gear_max_deg)
        if problem:
            raise UsageError(f"--rudder-limit {problem}")
        sc.rudder_limit_deg = args.rudder_limit
    if getattr(args, "core", None):
        sc.core = args.core
    if getattr(args, "autopilot", None):
        sc.autopilot = args.autopilot
    if getattr(args, "logs", None):
        sc.logs = args.logs
    if getattr(args, "log_every", None) is not None:
        if args.log_every < 1:
            raise UsageError("--log-every must be >= 1")
        sc.log_every = args.log_every
    if getattr(args, "law", None):
        sc.law = args.law
    if getattr(args, "weather", None) is not None:
        try:
            sc.weather = S.check_weather(args.weather)
        except ValueError as exc:
            raise UsageError(f"--weather {exc}") from None
    if getattr(args, "wave_model", None):
        sc.wave_model = args.wave_model


STAND_CAN_SPECS = ("inproc[:NAME] (in-process, the default) | virtual[:NAME] | socketcan:CHANNEL | "
                   "zenoh[:ENDPOINT]")
STAND_NMEA_SPECS = ("local[:NAME] (in-process, the default) | udp:HOST:PORT | tcp:HOST:PORT | "
                    "tcp-server:HOST:PORT | serial:DEVICE | zenoh[:ENDPOINT]")


def check_transports(sc: S.Scenario, args: argparse.Namespace) -> None:
    """The scenario's CAN and NMEA 0183 specs (bus.can, bus.nmea, or --can, --nmea), checked before the
    stand is built, so that each error names the spec that is wrong and lists the right ones."""
    from bus.transports.can_spec import parse_can_spec, parse_nmea_spec

    def where(key: str) -> str:
        return f"--{key} {getattr(sc, key)}" if getattr(args, key, None) else \
            f"{sc.source}: bus.{key} = {getattr(sc, key)!r}"

    can_spec, nmea_spec = sc.can or "inproc", sc.nmea or "local"
    can_kind = can_spec.partition(":")[0]
    if can_kind != "inproc":
        try:
            parse_can_spec(can_spec)
        except ValueError as exc:
            raise UsageError(f"{where('can')}: {exc}; CAN specs: {STAND_CAN_SPECS}") from None
    if nmea_spec.partition(":")[0] != "local":
        try:
            parse_nmea_spec(nmea_spec)
        except ValueError as exc:
            raise UsageError(f"{where('nmea')}: {exc}; NMEA 0183 specs: {STAND_NMEA_SPECS}") from None
        if can_kind in ("inproc", "virtual"):
            raise UsageError(f"{where('nmea')}: an NMEA 0183 port between processes runs the autopilot as "
                             f"its own process, and the CAN bus {can_spec!r} lives in this one: add a CAN "
                             "bus between processes (--can zenoh or socketcan:vcan0)")


def default_out(name: str) -> Path:
    return Path("runs") / f"{name}-{time.strftime('%Y%m%d-%H%M%S')}"


def run(args: argparse.Namespace) -> int:
    sc = S.load(S.resolve(args.scenario))
    if args.can:
        sc.can = args.can
    if args.nmea:
        sc.nmea = args.nmea
    if args.seed is not None:
        if args.seed < 0:
            raise UsageError("--seed must be >= 0")
        sc.seed = args.seed
    apply_autopilot_overrides(sc, args)
    check_transports(sc, args)
    out = args.out or default_out(sc.name)
    writable_dir(out, "--out")  # before the run, not after it
    drive.install_sigterm()
    metrics = drive.run(
        sc,
        out,
        drive.RunSetup(
            progress=not args.no_progress and sys.stderr.isatty(),
            paper_table=sc.route == "crossing" and sc.duration_scale == 1,
        ),
    )
    if metrics.get("core_notice"):
        print(f"stand: {metrics['core_notice']}", file=sys.stderr)
    if args.json:
        print_json(metrics)
    else:
        print(f"run folder: {out}")
        print(
            f"  sim {metrics['sim_time_s'] / 3600:.2f} h in {metrics['wall_time_s']:.1f} s "
            f"(x{metrics.get('real_time_factor') or 0:.0f} real time); heading RMS "
            f"{metrics.get('heading_rms_deg')} deg; max overshoot {metrics.get('max_overshoot_deg')} deg; "
            f"controllers {metrics['controllers_used']}; switches {metrics['switches']}; "
            f"alarms {sum(1 for a in metrics['alarms'] if a.get('state') == 'raised')}"
        )
    return 130 if metrics.get("interrupted") else 0
