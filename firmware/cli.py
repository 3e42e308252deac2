"""`autopilot`: the firmware's console script.

    autopilot gains [--bank paper|linearized|FILE.toml] [--beta S] [--ts S] [--json]
    autopilot design [--bank ...] [--ts S] [--json | --markdown]     discretisation + quantisation tables
    autopilot closed-loop [--bank ...] [--json]                       course changes, 2-DOF beside 1-DOF
    autopilot twin [--bank ...] [--hold S] [--json]                   fixed point vs the float twin
    autopilot figures OUTDIR                                          the PNGs of docs/firmware.md
    autopilot settings FILE [--json]                                  what a settings store holds
    autopilot run ...                                                 the bus node (firmware/run_cli.py)
    autopilot pil ...                                                 the C node on QEMU's Cortex-M4 (pil.py)
    autopilot export-c OUTDIR ...                                     the C tables (design/export_c.py)
    autopilot identify DIR|LOG... [--json] [--bank-toml FILE] [--plot DIR]   Nomoto models from sea trials
"""

from __future__ import annotations

import argparse
import math
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from bus.cli_common import UsageError, dispatch, make_parser, number, print_json, writable_dir


def _design(args: argparse.Namespace) -> Any:
    from firmware.design.banks import BankError
    from firmware.design.config import design_for
    from firmware.settings import DEFAULTS

    settings = DEFAULTS
    if getattr(args, "paper_law", False):
        settings = settings.with_changes(law=0)
    if getattr(args, "one_dof", False):
        settings = settings.with_changes(two_dof=0)
    if args.beta is not None and not (args.beta > 0 and math.isfinite(args.beta)):
        raise UsageError(f"--beta must be a positive number of seconds, not {args.beta}")
    try:
        return design_for(args.bank, ts=args.ts, settings=settings, beta=args.beta)
    except BankError as exc:
        raise UsageError(str(exc)) from None
    except ValueError as exc:
        raise UsageError(str(exc)) from None


def _progress(done: int, total: int, label: str) -> None:
    """A one-line progress indication on stderr, only when it is a terminal."""
    if not sys.stderr.isatty():
        return
    width = 30
    filled = width * done // max(1, total)
    end = "\n" if done >= total else ""
    sys.stderr.write(f"\r[{'#' * filled}{'.' * (width - filled)}] {done}/{total} {label:<20}{end}")
    sys.stderr.flush()


def _bank_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--bank", default="paper",
                   help="paper (Table 1), linearized (the container ship's linearisation) or a bank TOML")
    p.add_argument("--beta", type=float, default=None,
                   help="IMC design parameter beta in s (default: the bank's)")
    p.add_argument("--ts", type=float, default=0.1, help="task period in s, 0.02..1 (default 0.1)")


def cmd_gains(args: argparse.Namespace) -> int:
    from firmware.design.report import gains_dict, gains_text

    d = _design(args)
    if args.json:
        print_json(gains_dict(d))
    else:
        print(gains_text(d))
    return 0


def cmd_design(args: argparse.Namespace) -> int:
    from firmware.design.report import design_dict, markdown_tables

    d = _design(args)
    if args.json:
        print_json(design_dict(d))
    else:
        print(markdown_tables(d), end="")
    return 0


def cmd_closed_loop(args: argparse.Namespace) -> int:
    from firmware.design.figures import closed_loop_markdown, closed_loop_table

    args.paper_law = True  # the paper's PID: its setpoint path (2-DOF) beside the paper's 1-DOF
    args.one_dof = False
    d2 = _design(args)
    args.one_dof = True
    d1 = _design(args)
    rows = closed_loop_table(d2, d1, duration=args.duration, progress=_progress)
    if args.json:
        print_json({"bank": d2.bank.name, "ts": d2.ts, "plant": "design-time Nomoto + paper gear",
                    "rows": rows})
    else:
        print(closed_loop_markdown(rows), end="")
    return 0


def cmd_twin(args: argparse.Namespace) -> int:
    from firmware.design.sim import twin_comparison

    d = _design(args)
    n = len(d.bank.points)
    rows = []
    for i in range(n):
        _progress(i, n, f"point {i + 1}")
        rows.append({**twin_comparison(d, i, hold_s=args.hold), "point": i + 1})
    _progress(n, n, "done")
    if args.json:
        print_json({"bank": d.bank.name, "ts": d.ts, "hold_s": args.hold, "rows": rows})
    else:
        print("| point | max rudder diff (deg) | max heading diff (deg) | rms rudder diff (deg) "
              "| rms rudder (deg) |")
        print("|---|---|---|---|---|")
        for r in rows:
            print(f"| {r['point']} | {r['max_rudder_diff_deg']:.4f} "
                  f"| {r['max_heading_diff_deg']:.4f} | {r['rms_rudder_diff_deg']:.4f} "
                  f"| {r['rms_rudder_fixed_deg']:.3f} |")
    return 0


def cmd_figures(args: argparse.Namespace) -> int:
    from firmware.design.figures import make_figures

    d = _design(args)
    writable_dir(args.outdir, "OUTDIR")
    for path in make_figures(d, args.outdir):
        print(path)
    return 0


def _setting_names() -> dict[str, tuple[str, ...]]:
    """The names `--set` takes for the law and the weather setting (their owner: firmware/settings.py)."""
    from firmware.settings import LAW_NAMES, TURN_MODE_NAMES, WEATHER_AUTO

    return {"law": LAW_NAMES, "turn_mode": TURN_MODE_NAMES,
            "weather": ("off",) + tuple(f"manual {i}" for i in range(1, WEATHER_AUTO)) + ("auto",)}


def _setting_changes(items: list[str]) -> dict[str, int | str]:
    """``NAME=VALUE`` items -> Settings changes (names for law and weather, integers otherwise)."""
    from firmware.settings import LAW_NAMES, TURN_MODE_NAMES, WEATHER_AUTO, field_names

    names = set(field_names())
    setting_names = _setting_names()
    out: dict[str, int | str] = {}
    for item in items:
        name, sep, value = item.partition("=")
        name, value = name.strip(), value.strip()
        if not sep or name not in names:
            raise UsageError(f"--set {item!r}: NAME=VALUE with NAME one of {', '.join(sorted(names))}")
        if name == "bank":
            out[name] = value
            continue
        if name in setting_names and value in setting_names[name]:
            value = str(setting_names[name].index(value))
        try:
            v = int(value)
        except ValueError:
            raise UsageError(f"--set {item!r}: {name} needs an integer") from None
        bad = ((name == "law" and not 0 <= v < len(LAW_NAMES))
               or (name == "turn_mode" and not 0 <= v < len(TURN_MODE_NAMES))
               or (name == "weather" and not 0 <= v <= WEATHER_AUTO))
        if bad or (v < 0 and name != "rudder_limit"):
            raise UsageError(f"--set {item!r}: out of range")
        out[name] = v
    return out


def cmd_settings(args: argparse.Namespace) -> int:
    import struct

    from firmware.settings import FileEeprom, SettingsStore

    path = Path(args.file)
    if not path.exists() and not args.set:  # --set makes a new store
        raise UsageError(f"{path}: no such settings file (a new store is made by `autopilot run --settings "
                         f"{path}` or by `autopilot settings {path} --set NAME=VALUE`)")
    if path.exists() and not path.is_file():
        raise UsageError(f"{path}: not a file")
    store = SettingsStore(FileEeprom(args.file))
    r = store.load()
    if args.set:
        changes = _setting_changes(args.set)
        try:
            store.save(r.settings.with_changes(**changes))
        except struct.error as exc:
            raise UsageError(f"--set: a value does not fit its field ({exc})") from None
        except OSError as exc:
            raise UsageError(f"cannot write {args.file}: {exc.strerror}") from None
        r = store.load()
    obj = {"file": str(args.file), "corrupt": r.corrupt, "slot": r.slot, "seq": r.seq,
           "valid_slots": r.valid_slots, "settings": r.settings.as_dict()}
    if args.json:
        print_json(obj)
    else:
        state = "no valid slot: defaults (alarm at boot)" if r.corrupt else f"slot {r.slot}, sequence {r.seq}"
        print(f"{args.file}: {state}")
        setting_names = _setting_names()
        for k, v in r.settings.as_dict().items():
            label = setting_names.get(k)
            named = label is not None and isinstance(v, int) and 0 <= v < len(label)
            extra = f" ({label[v]})" if named and label is not None and isinstance(v, int) else ""
            print(f"  {k} = {v}{extra}")
    return 0


def cmd_identify(args: argparse.Namespace) -> int:
    from firmware import identify as logs
    from firmware.design import identify as ident

    try:
        points, errors = logs.identify(args.logs, weather=args.weather)
    except ident.IdentifyError as exc:
        raise UsageError(str(exc)) from None
    if errors:  # refused: no numbers, a clear message (one line per log)
        raise UsageError("cannot identify: " + "; ".join(errors))
    if args.bank_toml is not None:
        args.bank_toml.parent.mkdir(parents=True, exist_ok=True)
        args.bank_toml.write_text(ident.bank_toml(points, args.u_nom, args.bank_toml.stem), encoding="utf-8")
    if args.plot is not None:
        ident.plot(points, writable_dir(args.plot, "--plot"))
    if args.json:
        print_json(ident.as_json(points))
    else:
        print(ident.text(points))
        if args.bank_toml is not None:
            print(f"bank: {args.bank_toml} (stand run --bank {args.bank_toml}, autopilot design --bank ...)")
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser, sub = make_parser("autopilot", "Fixed-point ship autopilot firmware: design tools, bus node.")

    p = sub.add_parser("gains", help="IMC-PID gains per working point (Table 1 layout) and their fixed point",
                       description="The bank's working points (speed, Nomoto K and T) and the IMC-PID gains "
                       "designed for each (the paper's Table 1 layout), beside the fixed-point values the "
                       "firmware core runs with.")
    _bank_args(p)
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=cmd_gains)

    p = sub.add_parser("design", help="discretisation check, Q formats and quantisation errors",
                       description="How the continuous IMC-PID controllers become the core's integer tables: "
                       "the discretisation at the task period, the Q formats chosen and the quantisation "
                       "error of every coefficient.")
    _bank_args(p)
    g = p.add_mutually_exclusive_group()
    g.add_argument("--json", action="store_true", help="print one JSON object")
    g.add_argument("--markdown", action="store_true", help="markdown tables (the default)")
    p.set_defaults(func=cmd_design)

    p = sub.add_parser("closed-loop",
                       help="course changes 10/30/90 deg at every point, 2-DOF beside 1-DOF",
                       description="Course changes of 10, 30 and 90 deg at every working point of the bank "
                       "on the design-time Nomoto plant with the paper's steering gear: overshoot, settling "
                       "time, largest rudder and rudder travel, the two-degree-of-freedom controller beside "
                       "the one-degree one.")
    _bank_args(p)
    p.add_argument("--duration", type=number(0, 86400, lo_open=True, unit="s"), default=1200.0,
                   help="seconds per run, (0, 86400] (default 1200)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=cmd_closed_loop)

    p = sub.add_parser("twin",
                       help="fixed point vs float twin: 30 deg change then heading keeping in a sea",
                       description="The integer firmware core against its floating-point twin at every "
                       "working point: a 30 deg course change, then --hold s of heading keeping in a sea; "
                       "the largest and RMS differences of rudder and heading.")
    _bank_args(p)
    p.add_argument("--hold", type=number(0, 86400, lo_open=True, unit="s"), default=3600.0,
                   help="heading keeping, s, (0, 86400] (default 3600)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=cmd_twin)

    p = sub.add_parser("figures", help="write the design figures (PNG) into OUTDIR",
                       description="Draw the figures of docs/firmware.md (the nominal step, the course "
                       "changes, the fixed point against the twin) as PNG files into OUTDIR (made if "
                       "needed).")
    _bank_args(p)
    p.add_argument("outdir", help="output folder")
    p.set_defaults(func=cmd_figures)

    p = sub.add_parser("identify", help="Nomoto models (K, T, weather helm) from sea-trial logs; a bank",
                       description="Identify the ship from its sea trials (`stand trials`), from the logs "
                       "alone: heading 127250, rate of turn 127251, rudder angle 127245 and speed through "
                       "water 128259 (and the autopilot's 65300 mode to find its TRIAL window), decoded "
                       "with the project's codec. Per log (one speed): the first-order Nomoto K, T and the "
                       "rudder offset (weather helm) with 95 %% intervals and the fit's residual; the "
                       "second-order model where it fits better; K at the relay's large rudder. A log "
                       "that cannot identify (too little excitation, speed not steady, heading lost, a "
                       "seaway's yaw that moves K by more than 5 %% or T by more than 10 %% when fitted "
                       "again under the log's own residual) is refused with the reason. Each argument: a "
                       "candump log (plain or .gz), a run folder or a folder of run folders.")
    p.add_argument("logs", nargs="+", metavar="DIR|LOG", help="candump logs, run folders or a trials folder")
    p.add_argument("--json", action="store_true",
                   help='print {"points": [{"speed", "K", "T", "K_ci", "T_ci", "offset_deg", '
                   '"fit_rms_deg"}]} '
                   "(SI: m/s, 1/s, s)")
    p.add_argument("--bank-toml", type=Path, metavar="FILE",
                   help="write the identified bank (autopilot design, stand run --bank, autopilot export-c)")
    p.add_argument("--u-nom", type=number(0.1, 50.0, unit="m/s"), default=7.0,
                   help="the bank's nominal speed, m/s (default 7.0)")
    p.add_argument("--plot", type=Path, metavar="DIR", help="plots of measured against predicted yaw rate")
    p.add_argument("--weather", action="store_true",
                   help="the weather model on a larger PRBS (1.5 deg or more): the wind's weathervane "
                   "stiffness and a slowly varying yaw disturbance in the cubic model (off by default: on "
                   "the container ship's calm +-3 deg trials it costs 12-23 %% of K at 8.4-10.5 m/s)")
    p.set_defaults(func=cmd_identify)

    p = sub.add_parser("settings", help="show (or change with --set) what a settings store file holds",
                       description="Read a settings store (the EEPROM image `autopilot run --settings FILE` "
                       "keeps): which of its two slots is valid and newest, and the settings it holds; "
                       "--set NAME=VALUE changes a setting and saves it.")
    p.add_argument("file", help="the settings store file")
    p.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                   help="change a setting and save it (repeatable), e.g. law=paper, law=planned, "
                   "weather=auto, weather=3, gear_rate=50 (0.1 deg/s), rudder_limit=1745 (0.0001 rad), "
                   "turn_mode=radius, radius=1500 (m)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=cmd_settings)

    from firmware import (
        run_cli,  # the bus node's command line (python-can): imported when the parser is built
    )
    from firmware.design import export_c

    p = sub.add_parser("run", help="run the autopilot as a node on the bus",
                       description="Run the autopilot firmware as an NMEA 2000 / NMEA 0183 node: it claims "
                       "an address, reads heading and speed, steps its control task in real time or in "
                       "lockstep with `ship-plant run`, and sends rudder orders and its status. The defaults "
                       "meet a `ship-plant run` with its defaults in another shell (Zenoh on "
                       "tcp/127.0.0.1:7447, NMEA 0183 on udp:127.0.0.1:10110).")
    run_cli.add_run_arguments(p)
    p.set_defaults(func=run_cli.run_cli)

    p = sub.add_parser("pil", help="the firmware image on an emulated Cortex-M4 (QEMU), on the bus via SLCAN",
                       description="Processor in the loop: build the firmware image (firmware/c, `make pil`) "
                       "if needed, run it on QEMU's mps2-an386 (Cortex-M4) with its UART as an SLCAN "
                       "(Lawicel) line, open that line with python-can's slcan interface and bridge it to "
                       "the bus named by --can, where `autopilot run --can` would sit. Needs qemu-system-arm "
                       "and gcc-arm-none-eabi (Debian packages).")
    from firmware import pil

    pil.add_arguments(p)
    p.set_defaults(func=pil.run_cli)

    p = sub.add_parser("export-c", help="write the generated C tables for the C port",
                       description="Write the bank's generated tables (ap_tables.h) for the C port of the "
                       "firmware core into OUTDIR, as firmware/c builds them.")
    export_c.add_arguments(p)
    p.set_defaults(func=export_c.run)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    return dispatch(build_parser(), argv)


if __name__ == "__main__":
    raise SystemExit(main())
