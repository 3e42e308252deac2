"""`stand crossing`: the paper's voyage Oran -> Barcelona -> La Spezia -> Tunis, the project's main job.

Default: the container ship with the `linearized` bank, in moderate sea with a current (the shipped
scenario `crossing.toml`); `--paper`: the paper's Nomoto plant and its Table 1 bank (`crossing-paper.toml`).
The whole voyage by default; `--duration-scale F` (or `--quick`) shortens every segment to F of its length,
keeping the course changes, for tests and demonstrations.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from bus.cli_common import UsageError, print_json, writable_dir
from stand import drive
from stand import route as R
from stand import scenario as S
from stand.crossing_legs import DEFAULT_LEGS, LEGS_MODES
from stand.scenario_cmd import (
    add_core_options,
    add_log_options,
    apply_autopilot_overrides,
    check_transports,
    default_out,
)

QUICK_SCALE = 0.02
# A shortened crossing's preset rate of turn for the container ship (unless the scenario sets
# `[autopilot] rot_deg_s`): what it turns at its 10 deg rudder limit at harbour speed. At the firmware's
# default 0.3 deg/s it falls more than 10 deg behind the turning setpoint in the port turns (off-heading
# alarm). The paper's ship (35 deg gear) turns at 0.3 deg/s and keeps it; so does the whole crossing (its
# figures in the README were measured so).
QUICK_ROT_DEG_S = 0.15
QUICK_ROT_PLANTS = ("container",)


def add_parser(subparsers) -> None:  # type: ignore[no-untyped-def]
    p = subparsers.add_parser(
        "crossing",
        help="the paper's crossing Oran - Barcelona - La Spezia - Tunis",
        description="Steer the paper's voyage Oran -> Barcelona -> La Spezia -> Tunis with the autopilot on "
        "the "
        "stand (lockstep, in-process bus with every frame encoded and decoded, unless --can/--nmea "
        "name real transports) and write the run folder with the report beside the paper.",
    )
    p.add_argument(
        "--paper",
        action="store_true",
        help="the paper's plant and bank (default: container ship, linearized bank)",
    )
    p.add_argument(
        "--bank",
        help="controller bank: paper | linearized | fixed-unom | FILE.toml (default: "
        "linearized; with --paper: paper)",
    )
    p.add_argument("--beta", type=float, help="IMC design parameter beta, s")
    p.add_argument(
        "--switching",
        choices=S.SWITCHING,
        help="plain: the paper's rule (no hysteresis, no dwell, no bumpless transfer); hysteresis: the "
        "firmware's default (bumpless)",
    )
    add_core_options(p)
    add_log_options(p)
    p.add_argument("--sea", metavar="STATE",
                   help="sea state 0-9 (WMO, or its name: calm, smooth, slight, moderate, rough, very-rough, "
                        "high, very-high, phenomenal; default the scenario's, 4)")
    p.add_argument("--can", help="CAN transport spec: socketcan:vcan0 | virtual:NAME | zenoh[:ENDPOINT]")
    p.add_argument(
        "--nmea", help="NMEA 0183 port spec: udp:HOST:PORT | tcp:... | zenoh[:ENDPOINT] | local:NAME"
    )
    p.add_argument("--seed", type=int, help="random seed (default 1)")
    p.add_argument(
        "--duration-scale",
        type=float,
        metavar="F",
        default=1.0,
        help="shorten every segment of the route to F (0 < F <= 1) of its length; default 1",
    )
    p.add_argument(
        "--leg",
        type=int,
        choices=(1, 2, 3),
        help="sail one leg only (1 Oran-Barcelona, 2 Barcelona-La Spezia, 3 La Spezia-Tunis)",
    )
    p.add_argument("--quick", action="store_true", help=f"a short crossing: --duration-scale {QUICK_SCALE}")
    p.add_argument(
        "--legs",
        choices=LEGS_MODES,
        default=DEFAULT_LEGS,
        help="serial: one voyage, the legs one after the other (default) | parallel: each leg its own voyage "
        "from its port, side by side on the local workers of the campaign engine (run folders leg1/ leg2/ "
        "leg3/ in --out; the crossing's results made from them)",
    )
    p.add_argument(
        "--mode",
        choices=S.MODES,
        default="heading",
        help="heading: the officer's navigator orders a heading at each waypoint (default) | track: the "
        "chart plotter holds the route and sends the track (129283/129284/129285 or APB/XTE/RMB/RTE/WPL), "
        "the autopilot follows it in NAV mode (docs/stand.md, \"Track control\")",
    )
    p.add_argument("--plotter", choices=S.PLOTTER_WIRINGS,
                   help="track mode: the plotter's wiring, n2k (default) | n0183 | both")
    p.add_argument("--turn-radius", type=float, metavar="M",
                   help="track mode: the set radius of the turns, m (50-30000; default: the ship's radius at "
                        "0.8 U_nom and the preset rate of turn, to 100 m)")
    p.add_argument("--out", type=Path, help="run folder (default runs/crossing-<time>)")
    p.add_argument("--json", action="store_true", help="print metrics.json on stdout (one JSON object)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=run)


def scenario_for(args: argparse.Namespace) -> S.Scenario:
    sc = S.load(S.resolve("crossing-paper" if args.paper else "crossing"))
    scale = QUICK_SCALE if args.quick else args.duration_scale
    if not 0.0 < scale <= 1.0:
        raise UsageError(f"--duration-scale must be in (0, 1], got {scale:g}")
    sc.duration_scale = scale
    if args.leg:
        sc.leg = args.leg
        sc.name = f"{sc.name}-leg{args.leg}"
    apply_autopilot_overrides(sc, args)
    if args.sea is not None:
        from plant_emulator.sea import sea_state_number

        try:
            sc.sea_state = sea_state_number(args.sea)
        except ValueError as exc:
            raise UsageError(f"--sea: {exc}") from None
    if args.seed is not None:
        if args.seed < 0:
            raise UsageError("--seed must be >= 0")
        sc.seed = args.seed
    if args.can:
        sc.can = args.can
    if args.nmea:
        sc.nmea = args.nmea
    if scale < 1.0:
        sc.name = f"{sc.name}-x{scale:g}"
        if sc.rot_deg_s is None and sc.plant in QUICK_ROT_PLANTS:
            sc.rot_deg_s = QUICK_ROT_DEG_S
    mode = getattr(args, "mode", "heading")
    if mode == "track":
        sc.mode = "track"
        sc.name = f"{sc.name}-track"
        if getattr(args, "plotter", None):
            sc.plotter = args.plotter
        radius = getattr(args, "turn_radius", None)
        if radius is not None:
            if not 50.0 <= radius <= 30000.0:
                raise UsageError(f"--turn-radius must be in 50..30000 m, got {radius:g}")
            sc.turn_radius_m = radius
        elif sc.turn_radius_m is None:
            from stand.drive import u_nom_of

            sc.turn_radius_m = round(R.turn_radius_m(0.8 * u_nom_of(sc), sc.rot_deg_s) / 100.0) * 100.0
    elif getattr(args, "plotter", None) or getattr(args, "turn_radius", None) is not None:
        raise UsageError("--plotter and --turn-radius are for --mode track")
    check_transports(sc, args)
    return sc


def run(args: argparse.Namespace) -> int:
    sc = scenario_for(args)
    out = args.out or default_out(sc.name)
    writable_dir(out, "--out")  # before the run, not after it
    notes = []
    if sc.duration_scale < 1.0:
        notes.append(
            f"Shortened crossing: every route segment at {sc.duration_scale:g} of its length "
            "(--duration-scale), bearings kept; waypoints closer than "
            f"{R.MIN_SEGMENT_M / 1000:g} km (the harbour approaches) left out, arrival circle at least "
            f"{R.SHORT_ARRIVAL_M / 1000:g} km, preset rate of turn "
            f"{sc.rot_deg_s or R.DEFAULT_ROT_DEG_S:g} deg/s; distances and "
            "times are not comparable with the paper's. The track plot is a sketch of the shortened "
            "route, not a chart."
        )
    title = "The crossing Oran - Barcelona - La Spezia - Tunis" + (" (paper setting)" if args.paper else "")
    drive.install_sigterm()
    setup = drive.RunSetup(
        title=title, paper_table=True, notes=notes, progress=not args.no_progress and sys.stderr.isatty()
    )
    if getattr(args, "legs", DEFAULT_LEGS) == "parallel" and not sc.leg:
        if sc.can or sc.nmea:
            raise UsageError("--legs parallel runs the legs in-process side by side: no --can/--nmea")
        from stand.crossing_legs import run_parallel

        metrics = run_parallel(sc, out, setup)
    else:
        metrics = drive.run(sc, out, setup)
    if metrics.get("core_notice"):
        print(f"stand: {metrics['core_notice']}", file=sys.stderr)
    if args.json:
        print_json(metrics)
    else:
        print(f"run folder: {out}  (report: {out / 'report.md'})")
        for lg in metrics["legs"]:
            print(
                f"  {lg['from']} -> {lg['to']}: {lg['distance_km']} km in {lg['time_h']} h, heading RMS "
                f"{lg['heading_rms_deg']} deg, max {lg['heading_max_deg']} deg"
            )
        print(
            f"  sim {metrics['sim_time_s'] / 3600:.2f} h in {metrics['wall_time_s']:.1f} s "
            f"(x{metrics.get('real_time_factor') or 0:.0f} real time); "
            f"controllers {metrics['controllers_used']}; "
            f"switches {metrics['switches']}"
        )
    return 130 if metrics.get("interrupted") else 0
