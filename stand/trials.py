"""`stand trials --speeds LIST --out DIR`: the commissioning sea trials, one run folder per speed.

At each speed a scenario is generated (`scenario_text`, the stand's own scenario language, so the run folder
holds it as `scenario.toml`), wired all NMEA 2000 (`[bus] wiring = "n2k"`: heading 127250, rate of turn
127251, speed 128259 and rudder 127245 all in `candump.log`): the ship at that speed through the water (the
engine's speed governor, `stw`), engaged on a heading, left `SETTLE_S` to steady (the heading hold's
integrator finds the weather helm), then the bridge panel's `trial` command: the autopilot's TRIAL mode
(firmware/core/trial.py: a ±1 deg PRBS, a short ±10 deg relay, midships, STANDBY by itself). The run stops
`TAIL_S` after the trial's longest duration. `autopilot identify DIR` reads the folders' `candump.log.gz` and
nothing else.

`DIR/trials.json`: the speeds, their run folders and what each run saw (the trial's start and end times from
the autopilot's 65300 status, how it ended).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path
from typing import Any

from bus.cli_common import UsageError, number, print_json, writable_dir
from firmware.core import trial as T
from stand import drive
from stand import scenario as S
from stand.scenario_cmd import add_log_options, apply_autopilot_overrides

SETTLE_S = 600.0  # engaged before the trial: the heading hold settles, its integrator finds the weather helm
TRIAL_MAX_S = (T.TRIAL_BITS * T.TRIAL_HOLD_S + T.TRIAL_RELAY_S + T.TRIAL_END_S)  # 590 s
TAIL_S = 10.0
HEADING_DEG = 45.0  # the trial's heading (into the current and the wind of the default seaway: off the bow)
DEFAULT_CURRENT_KN = 1.0  # with --sea > 0 and no --current: a current, as the seaway has
U_NOM = {"container": 7.0, "paper": 7.0}


def add_parser(subparsers) -> None:  # type: ignore[no-untyped-def]
    p = subparsers.add_parser(
        "trials",
        help="commissioning sea trials: the autopilot's TRIAL mode at each speed, a run folder each",
        description="Sea trials for commissioning (issue 15): at each speed the ship is engaged, steadied "
        f"for {SETTLE_S:g} s, then the bridge panel starts the autopilot's TRIAL mode (a +-1 deg PRBS "
        "about the weather helm, a short +-10 deg relay, midships, STANDBY by itself; at most "
        f"{TRIAL_MAX_S:g} s). Each speed writes a run folder (candump.log.gz, ...) under --out; "
        "`autopilot identify DIR` reads them.",
    )
    p.add_argument("--plant", choices=S.PLANTS, default="container", help="ship model (default container)")
    p.add_argument("--speeds", required=True,
                   help="comma-separated speeds through the water, m/s (e.g. 3.5,5.6,7,8.4,10.5); a value "
                   "with a trailing u is a fraction of U_nom (0.5u,1u,1.5u)")
    p.add_argument("--sea", metavar="STATE",
                   help="sea state 0-9 or its WMO name (default 0, calm water)")
    p.add_argument("--current", type=number(0.0, 6.0, unit="kn"), metavar="KN",
                   help=f"current, kn (default 0 in calm water, {DEFAULT_CURRENT_KN:g} with --sea > 0)")
    p.add_argument("--current-dir", type=number(0.0, 360.0, unit="deg"), default=120.0, metavar="DEG",
                   help="direction the current sets towards, deg true (default 120)")
    p.add_argument("--amplitude", type=number(0.0, 5.0, unit="deg"), default=0.0, metavar="DEG",
                   help="PRBS rudder amplitude, deg (default 0: the autopilot's 1 deg; from 1.5 deg "
                   "autopilot identify fits the nonlinear (cubic) model over the PRBS and the relay)")
    p.add_argument("--levels", type=int, choices=(1, 2), default=1,
                   help="1 (default): a PRBS of one amplitude; 2: the two-level PRBS, each bit at the "
                   "amplitude or 3 times it (the LFSR chooses; the cubic term apart from K in one trial)")
    p.add_argument("--bank", help="the autopilot's bank while it steadies (default: paper for the paper "
                   "plant, linearized for the container ship)")
    p.add_argument("--seed", type=int, default=1,
                   help="random seed of the first speed (default 1; +1 a speed)")
    p.add_argument("--out", type=Path, required=True, help="the trials' folder (a run folder per speed)")
    add_log_options(p)
    p.add_argument("--json", action="store_true", help="print trials.json on stdout (one JSON object)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=run)


def parse_speeds(text: str, u_nom: float) -> list[float]:
    out: list[float] = []
    for part in text.split(","):
        s = part.strip().lower()
        if not s:
            raise UsageError(f"--speeds: an empty value in {text!r}")
        frac = s.endswith("u")
        try:
            v = float(s[:-1] if frac else s)
        except ValueError:
            raise UsageError(f"--speeds: {part.strip()!r} is not a number") from None
        if frac:
            v *= u_nom
        if not 0.5 <= v <= 15.0 or v != v:
            raise UsageError(f"--speeds: {part.strip()} gives {v:g} m/s, outside 0.5..15 m/s")
        out.append(round(v, 3))
    if len(set(out)) != len(out):
        raise UsageError("--speeds: a speed given twice")
    return out


def scenario_text(plant: str, speed: float, *, sea: int = 0, current_kn: float = 0.0,
                  current_dir: float = 120.0, amplitude_deg: float = 0.0, seed: int = 1,
                  bank: str | None = None, levels: int = 1) -> str:
    """The scenario of one speed's trial (TOML, the stand's scenario language)."""
    bank = bank or ("paper" if plant == "paper" else "linearized")
    dur = SETTLE_S + TRIAL_MAX_S + TAIL_S
    lines = [
        f"# Sea trial at {speed:g} m/s (stand trials): engaged on {HEADING_DEG:g} deg, {SETTLE_S:g} s to",
        "# steady, then the panel's TRIAL command (the autopilot's PRBS, relay, midships, STANDBY).",
        f'name = "trial-{speed:g}"',
        f'description = "sea trial at {speed:g} m/s, sea state {sea}, current {current_kn:g} kn"',
        f"duration = {dur:g}",
        f"seed = {seed}",
        "",
        "[plant]",
        f'model = "{plant}"',
        "wind_instrument = true  # 130306 apparent wind: autopilot identify takes the wind's moment from it",
        "",
        "[autopilot]",
        f'bank = "{bank}"',
        "",
        "[bus]",
        'wiring = "n2k"  # every sensor on NMEA 2000: 127250, 127251, 128259 and 127245 in candump.log',
        "",
        "[initial]",
        "lat = 38.0",
        "lon = 5.0",
        f"heading_deg = {HEADING_DEG:g}",
        f"speed_m_s = {speed:g}",
        "",
    ]
    if sea or current_kn:
        lines += ["[sea]", f"state = {sea}", f"current_kn = {current_kn:g}",
                  f"current_dir_deg = {current_dir:g}", ""]
    lines += [
        "[[event]]", "t = 0", 'action = "stw"', f"speed_m_s = {speed:g}", "",
        "[[event]]", "t = 0", 'action = "engage"', f"heading_deg = {HEADING_DEG:g}", "",
        "[[event]]", f"t = {SETTLE_S:g}", 'action = "trial"', f"amplitude_deg = {amplitude_deg:g}",
    ]
    if levels != 1:
        lines.append(f"levels = {levels}")
    lines += [
        "",
    ]
    return "\n".join(lines)


def trial_span(folder: Path) -> dict[str, Any]:
    """When the run's status showed TRIAL and the mode after it (the run's timeseries.csv, 1 s samples)."""
    from stand.metrics import read_csv

    cols = read_csv(folder / "timeseries.csv")
    start = end = after = None
    for t, m in zip(cols["t"], cols["mode"], strict=True):
        if m == "TRIAL" and start is None:
            start = t
        elif start is not None and m != "TRIAL":
            end, after = t, m
            break
    return {"trial_start_s": start, "trial_end_s": end, "ended_in": after}


def run(args: argparse.Namespace) -> int:
    from plant_emulator.sea import sea_state_number

    sea = 0
    if args.sea is not None:
        try:
            sea = sea_state_number(args.sea)
        except ValueError as exc:
            raise UsageError(f"--sea: {exc}") from None
    current = args.current if args.current is not None else (DEFAULT_CURRENT_KN if sea > 0 else 0.0)
    speeds = parse_speeds(args.speeds, U_NOM[args.plant])
    if args.seed < 0:
        raise UsageError("--seed must be >= 0")
    bank = S.resolve_bank(args.bank) if args.bank else None
    out = writable_dir(args.out, "--out")
    drive.install_sigterm()
    t0 = time.monotonic()
    runs = []
    for i, u in enumerate(speeds):
        text = scenario_text(args.plant, u, sea=sea, current_kn=current, current_dir=args.current_dir,
                             amplitude_deg=args.amplitude, seed=args.seed + i, bank=bank,
                             levels=args.levels)
        sc = S.loads(text, f"trial-{u:g}.toml")
        apply_autopilot_overrides(sc, argparse.Namespace(bank=None, beta=None, switching=None,
                                                         logs=args.logs, log_every=args.log_every))
        folder = out / f"trial-{u:g}"
        if not args.json:
            print(f"speed {u:g} m/s ({i + 1}/{len(speeds)}): {folder}", flush=True)
        metrics = drive.run(sc, folder, drive.RunSetup(
            title=f"Sea trial at {u:g} m/s", progress=not args.no_progress and sys.stderr.isatty()))
        row = {"speed_m_s": u, "folder": folder.name, "sim_time_s": metrics.get("sim_time_s"),
               "wall_time_s": metrics.get("wall_time_s"), **trial_span(folder),
               "interrupted": bool(metrics.get("interrupted"))}
        runs.append(row)
        if metrics.get("interrupted"):
            break
    summary = {"plant": args.plant, "sea_state": sea, "current_kn": current,
               "current_dir_deg": args.current_dir,
               "amplitude_deg": args.amplitude or 1.0, "levels": args.levels, "settle_s": SETTLE_S,
               "trial_max_s": TRIAL_MAX_S,
               "speeds": runs, "wall_time_s": round(time.monotonic() - t0, 1)}
    (out / "trials.json").write_text(json.dumps(summary, indent=2) + "\n", encoding="utf-8")
    if args.json:
        print_json(summary)
    else:
        for r in runs:
            print(f"  {r['speed_m_s']:g} m/s: trial {r['trial_start_s']} .. {r['trial_end_s']} s, then "
                  f"{r['ended_in']}; {r['wall_time_s']} s wall")
        print(f"trials folder: {out} ({summary['wall_time_s']} s wall); next: autopilot identify {out}")
    return 130 if any(r.get("interrupted") for r in runs) else 0
