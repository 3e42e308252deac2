"""Track control side by side (issue 19): each track scenario (stand/scenarios/track-*.toml) and the quick
crossing in track mode, run twice in one run of this script: steered by the navigator's headings (heading
mode: the old behaviour; the chart plotter in the rig measures the cross-track error all the same) and by the
plotter's track in NAV mode (when the firmware has it, `stand.track.has_nav`); then one table: scenario,
steering, per leg the cross-track error on the straight parts (RMS, max; goals 10 m, 30 m), the largest
over the leg, the track's length against the route's (goal within 1 %), and the turns' radius error (goal
10 %) and overshoot of the new track (goal 20 m).

    .venv/bin/python bench/bench_track.py [--out runs/bench-track] [--only track-radius,crossing] [--json]
                                          [--crossing-scale 0.02] [--no-crossing]

Runs are lockstep, embedded, sequential (the machine is shared): about 1-2 min of wall time per run.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

from stand import drive
from stand import scenario as S
from stand import track as T


def scenario_names() -> list[str]:
    return [p.stem for p in S.shipped() if p.stem.startswith("track-")]


def _crossing(scale: float) -> S.Scenario:
    """The crossing at `scale` in track mode, as `stand crossing --duration-scale F --mode track` sets it."""
    from stand import cli, crossing

    argv = ["crossing", "--duration-scale", str(scale), "--mode", "track"]
    return crossing.scenario_for(cli.build_parser(argv).parse_args(argv))


def run_one(sc: S.Scenario, steering: str, folder: Path) -> dict[str, Any]:
    """`steering`: heading (the navigator's headings, NAV not pressed) or track (NAV, if the firmware has
    it)."""
    real = T.has_nav
    if steering == "heading":
        T.has_nav = lambda: False  # type: ignore[assignment]
    try:
        return drive.run(sc, folder, drive.RunSetup(progress=False, plots=False))
    finally:
        T.has_nav = real  # type: ignore[assignment]


def rows_of(name: str, steering: str, m: dict[str, Any]) -> list[dict[str, Any]]:
    out = []
    tr = m.get("track", {})
    for i, lg in enumerate(m["legs"]):
        out.append({
            "scenario": name, "steering": steering, "nav_mode": tr.get("nav_mode"), "leg": i + 1,
            "xte_straight_rms_m": lg.get("xte_straight_rms_m"),
            "xte_straight_max_m": lg.get("xte_straight_max_m"),
            "xte_max_m": lg.get("xte_max_m"), "track_length_error_pct": lg.get("track_length_error_pct"),
            "track_vs_arcs_pct": lg.get("track_vs_arcs_pct"),
            "turn_radius_error_max_pct": tr.get("turn_radius_error_max_pct") if i == 0 else None,
            "turn_overshoot_max_m": tr.get("turn_overshoot_max_m") if i == 0 else None,
        })
    return out


def _f(v: Any, nd: int = 1) -> str:
    return "-" if v is None else f"{v:.{nd}f}"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=Path("runs/bench-track"))
    ap.add_argument("--only", default="", help="comma-separated track scenarios (crossing: the crossing)")
    ap.add_argument("--crossing-scale", type=float, default=0.02)
    ap.add_argument("--no-crossing", action="store_true")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args(argv)
    only = [n for n in args.only.split(",") if n]
    names = [n for n in only if n != "crossing"] if only else scenario_names()
    if not 0.0 < args.crossing_scale <= 1.0:  # nan too
        print(f"bench_track: error: --crossing-scale must be in (0, 1], got {args.crossing_scale:g}",
              file=sys.stderr)
        return 2
    try:
        jobs: list[tuple[str, S.Scenario]] = [(n, S.load(S.resolve(n))) for n in names]
    except S.ScenarioError as exc:
        print(f"bench_track: error: --only: {exc}", file=sys.stderr)
        return 2
    if not args.no_crossing and (not only or "crossing" in only):
        jobs.append((f"crossing x{args.crossing_scale:g}", _crossing(args.crossing_scale)))
    rows: list[dict[str, Any]] = []
    for name, sc in jobs:
        for steering in ("heading", "track"):
            folder = args.out / f"{name.replace(' ', '-')}-{steering}"
            print(f"bench_track: {name} ({steering}) -> {folder}", file=sys.stderr, flush=True)
            rows += rows_of(name, steering, run_one(sc, steering, folder))
    if args.json:
        print(json.dumps({"rows": rows, "nav_mode": T.has_nav()}))
        return 0
    print(f"NAV mode in this firmware: {'yes' if T.has_nav() else 'no (both arms steer by heading)'}")
    print("| scenario | steering | leg | xte straight RMS m | xte straight max m | xte max m "
          "| track vs route % | track vs route's arcs % | turn radius err % | overshoot m |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        print(f"| {r['scenario']} | {r['steering']} | {r['leg']} | {_f(r['xte_straight_rms_m'])} | "
              f"{_f(r['xte_straight_max_m'])} | {_f(r['xte_max_m'])} | "
              f"{_f(r['track_length_error_pct'], 2)} | {_f(r.get('track_vs_arcs_pct'), 2)} | "
              f"{_f(r['turn_radius_error_max_pct'])} | "
              f"{_f(r['turn_overshoot_max_m'])} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
