"""`ship-plant`: the plant emulator's console script.

    ship-plant linearize --speeds 3.5,5.6,7.0,8.4,10.5 [--json | --bank-toml]
    ship-plant steady --rpm 70 | --speed 7.0 [--model container|paper] [--json]
    ship-plant maneuver zigzag --angle 10 --rpm 70 --steering mss [--json]
    ship-plant maneuver turn --rudder 35 --rpm 80 --steering mss [--json]
    ship-plant run ...        (the bus node, plant_emulator/run_cli.py, when installed)

SI units in JSON (m, m/s, s, rad/s, 1/s); degrees only where a key says `_deg`.
"""

from __future__ import annotations

import argparse
import importlib
import math
import sys
from collections.abc import Sequence
from typing import Any

from bus.cli_common import UsageError, dispatch, make_parser, print_json
from bus.nmea0183 import NM

DEFAULT_SPEEDS = "3.5,5.6,7.0,8.4,10.5"
BANK_RATIOS = (0.5, 0.8, 1.2, 1.5)


def finite_float(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"not a finite number: {text!r}")
    return value


def speed_list(text: str) -> list[float]:
    out = []
    for item in text.split(","):
        item = item.strip()
        value = finite_float(item)
        if value <= 0:
            raise argparse.ArgumentTypeError(f"speed must be > 0 m/s: {item!r}")
        out.append(value)
    if not out:
        raise argparse.ArgumentTypeError("no speeds given")
    return out


def _positive_h(h: float) -> float:
    if h <= 0:
        raise UsageError(f"h must be > 0 s, got {h!r}")
    return h


def _call(func: Any, *args: Any, **kwargs: Any) -> Any:
    from .container import ModelDomainError

    try:
        return func(*args, **kwargs)
    except (ValueError, ModelDomainError) as exc:
        raise UsageError(str(exc)) from None


# ---- linearize -------------------------------------------------------------------------------------------
def _run_linearize(args: argparse.Namespace) -> int:
    from .linearize import bank_toml, linearize, steady_yaw_rate

    if args.u_nom <= 0:
        raise UsageError(f"u-nom must be > 0 m/s, got {args.u_nom!r}")
    speeds = args.speeds
    if speeds is None:  # the bank's four working points by default, the reference table's five otherwise
        speeds = (
            [round(r * args.u_nom, 9) for r in BANK_RATIOS] if args.bank_toml else speed_list(DEFAULT_SPEEDS)
        )
    from .container import rpm_for_speed

    for s in speeds:
        rpm = _call(rpm_for_speed, s)
        if rpm > 160:
            raise UsageError(f"speed {s!r} m/s needs {rpm:.1f} rpm, above the engine's 160 rpm")
    fits = [_call(linearize, s) for s in speeds]
    if args.bank_toml:
        sys.stdout.write(bank_toml(fits, args.u_nom))
        return 0
    points = []
    for f in fits:
        d = f.as_dict()
        d["speed_ratio"] = round(f.speed / args.u_nom, 9)
        if args.check:
            for deg in (0.1, 0.5):
                r = steady_yaw_rate(f.speed, math.radians(deg))
                d[f"step_{deg}deg_rel_error"] = r / (f.K * math.radians(deg)) - 1.0
        points.append(d)
    if args.json:
        print_json(
            {"model": "container", "sign": "starboard-positive", "u_nom": args.u_nom, "points": points}
        )
        return 0
    print("Nomoto models of the Son & Nomoto container ship (r/delta, + rudder = bow to starboard)")
    print(
        "{:>6} {:>7} {:>8} {:>7} {:>7} {:>6} {:>6} {:>6} {:>6} {:>8} {:>7}".format(
            "U m/s", "rpm", "K 1/s", "T s", "T1 s", "T2 s", "T3 s", "K'", "T'", "K 2dof", "T 2dof"
        )
    )
    for d in points:
        print(
            f"{d['speed']:6.2f} {d['rpm']:7.2f} {d['K']:8.5f} {d['T']:7.1f} {d['T1']:7.1f} {d['T2']:6.2f} "
            f"{d['T3']:6.2f} {d['K_prime']:6.3f} {d['T_prime']:6.3f} {d['K_2dof']:8.5f} {d['T_2dof']:7.1f}"
        )
        if args.check:
            print(
                f"        nonlinear check: 0.1 deg step {100 * d['step_0.1deg_rel_error']:+.2f} %, "
                f"0.5 deg step {100 * d['step_0.5deg_rel_error']:+.2f} %"
            )
    return 0


def _add_linearize(sub: Any) -> None:
    p = sub.add_parser(
        "linearize",
        help="linearise the container ship to Nomoto models at given speeds",
        description="Numerical linearisation of the nonlinear container ship about steady "
        "straight running: Nomoto K, T (first-order equivalent) and T1, T2, T3.",
    )
    p.add_argument(
        "--speeds",
        type=speed_list,
        default=None,
        help=f"comma-separated speeds in m/s (default {DEFAULT_SPEEDS}; with --bank-toml "
        "0.5, 0.8, 1.2, 1.5 x u-nom)",
    )
    p.add_argument("--u-nom", type=finite_float, default=7.0, help="nominal speed for speed_ratio (7.0 m/s)")
    out = p.add_mutually_exclusive_group()
    out.add_argument("--json", action="store_true", help="one JSON object on stdout")
    out.add_argument("--bank-toml", action="store_true", help="print the firmware's `linearized` bank (TOML)")
    p.add_argument(
        "--check",
        action="store_true",
        help="also compare with the nonlinear model's steady yaw rate after 0.1 and 0.5 deg steps",
    )
    p.set_defaults(func=_run_linearize)


# ---- steady ----------------------------------------------------------------------------------------------
def _run_steady(args: argparse.Namespace) -> int:
    if args.model == "container":
        from .container import rpm_for_speed, steady_speed
    else:
        from .nomoto import rpm_for_speed, steady_speed  # type: ignore[assignment]
    if args.rpm is not None:
        if not 0 < args.rpm <= 160:
            raise UsageError(f"rpm {args.rpm!r} outside (0, 160]")
        rpm, speed = args.rpm, _call(steady_speed, args.rpm)
    else:
        if args.speed <= 0:
            raise UsageError(f"speed must be > 0 m/s, got {args.speed!r}")
        rpm, speed = _call(rpm_for_speed, args.speed), args.speed
        if rpm > 160:
            raise UsageError(f"speed {args.speed!r} m/s needs {rpm:.1f} rpm, above the engine's 160 rpm")
    if args.json:
        print_json({"model": args.model, "rpm": rpm, "speed": speed, "speed_kn": speed * 3600.0 / NM})
    else:
        print(
            f"{args.model}: {rpm:.2f} rpm <-> {speed:.4f} m/s ({speed * 3600.0 / NM:.2f} kn) steady straight"
        )
    return 0


def _add_steady(sub: Any) -> None:
    p = sub.add_parser("steady", help="steady straight-line speed at an rpm (or the rpm for a speed)",
                       description="The steady straight-line speed the ship reaches at a shaft speed, or the "
                       "shaft speed it needs for a speed through water (rudder amidships, calm water).")
    g = p.add_mutually_exclusive_group(required=True)
    g.add_argument("--rpm", type=finite_float, help="shaft speed (rpm)")
    g.add_argument("--speed", type=finite_float, help="speed through water (m/s)")
    p.add_argument("--model", choices=("container", "paper"), default="container",
                   help="plant model: container (Son & Nomoto, default) or paper (the paper's Nomoto plant)")
    p.add_argument("--json", action="store_true", help="one JSON object on stdout")
    p.set_defaults(func=_run_steady)


# ---- maneuver --------------------------------------------------------------------------------------------
def _verdict(d: dict[str, Any]) -> str:
    return "PASS" if d["pass"] else "FAIL"


def _run_zigzag(args: argparse.Namespace) -> int:
    from .maneuvers import zigzag

    d = _call(zigzag, args.angle, args.rpm, args.steering, args.model, args.change, _positive_h(args.h))
    if args.json:
        print_json(d)
        return 0
    a = d["angle_deg"]
    print(
        f"zig-zag {a:g}/{d['heading_change_deg']:g} ({d['model']}, steering {d['steering']}, "
        f"{d['rpm']:g} rpm, V = {d['approach_speed']:.2f} m/s, L/V = {d['L_over_V']:.1f} s)"
    )
    lim1 = d["imo_limit1_deg"]
    lim2 = d["imo_limit2_deg"]
    print(f"  first overshoot   {d['overshoot1_deg']:6.2f} deg" + (f"   (IMO <= {lim1:.1f})" if lim1 else ""))
    print(f"  second overshoot  {d['overshoot2_deg']:6.2f} deg" + (f"   (IMO <= {lim2:.1f})" if lim2 else ""))
    print(f"  time to 2nd execute {d['time_to_second_execute_s']:.1f} s")
    if d["imo_initial_turning_limit_L"]:
        print(f"  initial turning   {d['initial_turning_L']:6.2f} L     (IMO <= 2.5 L)")
    print(f"IMO MSC.137(76): {_verdict(d)}")
    return 0


def _run_turn(args: argparse.Namespace) -> int:
    from .maneuvers import turning_circle

    rudder = -abs(args.rudder) if args.side == "port" else args.rudder
    d = _call(turning_circle, rudder, args.rpm, args.steering, args.model, _positive_h(args.h))
    if args.json:
        print_json(d)
        return 0
    print(
        f"turning circle ({d['model']}, steering {d['steering']}, "
        f"rudder order {d['rudder_order_deg']:g} deg, applied {d['rudder_applied_deg']:.1f} deg, "
        f"{d['rpm']:g} rpm, V = {d['approach_speed']:.2f} m/s)"
    )
    print(f"  advance            {d['advance_m']:7.0f} m  {d['advance_L']:5.2f} L   (IMO <= 4.5 L)")
    print(f"  transfer           {d['transfer_m']:7.0f} m  {d['transfer_L']:5.2f} L")
    print(
        f"  tactical diameter  {d['tactical_diameter_m']:7.0f} m  {d['tactical_diameter_L']:5.2f} L   "
        f"(IMO <= 5 L)"
    )
    print(f"  steady radius      {d['steady_radius_m']:7.0f} m  {d['steady_radius_L']:5.2f} L")
    print(f"  final speed        {d['final_speed']:7.2f} m/s (speed loss {d['speed_loss_pct']:.1f} %)")
    print(f"IMO MSC.137(76): {_verdict(d)}")
    return 0


def _add_maneuver(sub: Any) -> None:
    p = sub.add_parser("maneuver", help="IMO MSC.137(76) standard manoeuvres (open loop): zigzag, turn",
                       description="The IMO MSC.137(76) standard manoeuvres, open loop (no autopilot): the "
                       "zig-zag test and the turning circle, with the IMO criteria.")
    msub = p.add_subparsers(dest="maneuver", metavar="MANEUVER", parser_class=type(p))
    msub.required = True

    def common(q: argparse.ArgumentParser, rpm: float) -> None:
        q.add_argument(
            "--rpm", type=finite_float, default=rpm, help=f"approach shaft speed (default {rpm:g})"
        )
        q.add_argument("--steering", choices=("mss", "paper"), default="mss", help="steering gear profile")
        q.add_argument("--model", choices=("container", "paper"), default="container", help="plant model")
        q.add_argument("--h", type=finite_float, default=0.1, help="integration step (s, default 0.1)")
        q.add_argument("--json", action="store_true", help="one JSON object on stdout")

    z = msub.add_parser("zigzag", help="zig-zag a/a (first execute to starboard)",
                        description="Zig-zag a/a: rudder --angle to starboard, and to the other side each "
                        "time the heading has changed --change deg; first and second overshoot, time to the "
                        "second execute, initial turning ability, against the IMO limits.")
    z.add_argument("--angle", type=finite_float, default=10.0, help="rudder angle (deg, default 10)")
    z.add_argument("--change", type=finite_float, default=None, help="heading change (deg, default = angle)")
    common(z, 70.0)
    z.set_defaults(func=_run_zigzag)
    t = msub.add_parser("turn", help="turning circle",
                        description="Turning circle at --rudder deg: advance, transfer, tactical diameter, "
                        "steady radius and speed loss, against the IMO limits.")
    t.add_argument("--rudder", type=finite_float, default=35.0, help="rudder order (deg, default 35)")
    t.add_argument("--side", choices=("starboard", "port"), default="starboard",
                   help="the side the rudder goes to (default starboard)")
    common(t, 80.0)
    t.set_defaults(func=_run_turn)


# ---- run (the bus node) ----------------------------------------------------------------------------------
def _add_run(sub: Any, wanted: bool) -> None:
    """`run`: the node's own options when the command is `run`; for any other command only its line in
    --help, so that the node and the bus are not imported (it dispatches through `main` if reached)."""
    help_text = "run the plant as a node on the bus"
    if wanted:
        node = importlib.import_module("plant_emulator.run_cli")
        p = sub.add_parser(
            "run", help=help_text,
            description="Run the ship as nodes on the bus: gyro, speed log, GNSS and steering gear, each "
            "its own NMEA 2000 device, heading and speed also as NMEA 0183 sentences; the gear follows the "
            "autopilot's 127245 rudder orders. In real time or as the lockstep time master of an `autopilot "
            "run --clock lockstep`; --event and --timeline play plant and operator events. The defaults meet "
            "an `autopilot run` with its defaults in another shell (Zenoh on tcp/127.0.0.1:7447, NMEA 0183 "
            "on udp:127.0.0.1:10110).")
        node.add_run_arguments(p)
        p.set_defaults(func=node.run_cli)
    else:
        p = sub.add_parser("run", help=help_text, add_help=False)
        p.add_argument("rest", nargs=argparse.REMAINDER, help=argparse.SUPPRESS)
        p.set_defaults(func=lambda args: main(["run", *args.rest]))


def build_parser(argv: Sequence[str] | None = None) -> argparse.ArgumentParser:
    parser, sub = make_parser(
        "ship-plant",
        "The ship plant emulator: Son & Nomoto container ship and the "
        "paper's Nomoto plant, steering gear, engine, sea and sensors.",
    )
    _add_linearize(sub)
    _add_steady(sub)
    _add_maneuver(sub)
    words = list(sys.argv[1:] if argv is None else argv)
    wants_run = bool(words) and words[0] == "run"  # import the node (and the bus) only for `run`
    _add_run(sub, wants_run)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    return dispatch(build_parser(argv), argv)


if __name__ == "__main__":
    raise SystemExit(main())
