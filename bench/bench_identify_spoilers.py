"""What spoils the sea-trial identification in a seaway (issue 15): one trial speed, the seaway's parts
switched off one at a time in the plant, the same seed, identified from the logs alone.

    .venv/bin/python bench/bench_identify_spoilers.py [--speed 5.6] [--out runs/bench-identify-spoilers]
        [--only full,no-wind,...] [--table-only] [--seeds 1] [--json]

Variants (sea state 4 + 1 kn current is `full`): `calm`, `full`, `no-current`, `no-wind` (no mean wind, no
gusts: the waves alone), `no-gusts` (the mean wind, steady, and the waves), `wind-only` (the mean wind alone:
its heading-dependent moment), `no-waves` (wind and gusts), `ideal-sensors` (no noise, bias, quantum).
The plant's sea-state table is patched in this process (a bench may import the plant); the identification
reads only the run folder's candump log, as `autopilot identify` does. K and T are the fit without the
refits under the log's own residual (`spread_check=False`: what spoils the fit); the next column what
`autopilot identify` now says of the same log.
"""

from __future__ import annotations

import argparse
import dataclasses
import functools
import json
import sys
import time
from pathlib import Path
from typing import Any

from firmware import identify as logs
from plant_emulator import sea as plant_sea
from plant_emulator.linearize import linearize
from stand import drive
from stand import scenario as S
from stand import trials as TR

VARIANTS: dict[str, dict[str, Any]] = {
    "calm": {"sea": 0, "current": 0.0},
    "full": {},
    "no-current": {"current": 0.0},
    "no-wind": {"gust_std": 0.0, "wind_speed": 0.0},
    "no-gusts": {"gust_std": 0.0},
    "wind-only": {"gust_std": 0.0, "wave_yaw_std": 0.0},
    "no-waves": {"wave_yaw_std": 0.0},
    "ideal-sensors": {"ideal": True},
}


def run_variant(name: str, speed: float, folder: Path, seed: int) -> None:
    v = VARIANTS[name]
    sea = v.get("sea", 4)
    cur = v.get("current", 1.0)
    row = {k: v[k] for k in ("gust_std", "wave_yaw_std", "wind_speed") if k in v}
    saved = plant_sea.SEA_STATES
    try:
        if row and sea:
            states = list(saved)
            states[sea] = dataclasses.replace(states[sea], **row)
            plant_sea.SEA_STATES = tuple(states)
        sc = S.loads(TR.scenario_text("container", speed, sea=sea, current_kn=cur, seed=seed),
                     f"trial-{speed:g}.toml")
        factory = functools.partial(drive.make_stand, ideal_sensors=True) if v.get("ideal") else None
        setup = drive.RunSetup(progress=False, plots=False)
        if factory is not None:
            setup = dataclasses.replace(setup, stand_factory=factory)
        drive.run(sc, folder, setup)
    finally:
        plant_sea.SEA_STATES = saved


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--speed", type=float, default=5.6)
    ap.add_argument("--out", type=Path, default=Path("runs/bench-identify-spoilers"))
    ap.add_argument("--only", help="comma-separated variants (default all): " + ",".join(VARIANTS))
    ap.add_argument("--seeds", default="1", help="comma-separated seeds (default 1)")
    ap.add_argument("--table-only", action="store_true", help="identify the run folders already there")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    names = args.only.split(",") if args.only else list(VARIANTS)
    unknown = [n for n in names if n not in VARIANTS]
    if unknown:
        print(f"bench_identify_spoilers: error: --only {','.join(unknown)}: no such variant "
              f"({', '.join(VARIANTS)})", file=sys.stderr)
        return 2
    try:
        seeds = [int(s) for s in args.seeds.split(",")]
    except ValueError:
        print(f"bench_identify_spoilers: error: --seeds {args.seeds!r}: comma-separated integers",
              file=sys.stderr)
        return 2
    lin = linearize(args.speed)
    rows = [f"| variant (U = {args.speed:g} m/s) | seed | K [1/s] | K err | T [s] | T err | offset [deg] | "
            "fit RMS [deg] | with the refits | wall [s] |", "|" + "---|" * 10]
    data: dict[str, Any] = {}
    for name in names:
        for seed in seeds:
            folder = args.out / f"{name}-s{seed}"
            t0 = time.perf_counter()
            if not args.table_only:
                run_variant(name, args.speed, folder, seed)
            wall = time.perf_counter() - t0
            try:
                points, errors = logs.identify([folder], spread_check=False)  # the fit as main had it
                verdict = "identified"
                _, new_errors = logs.identify([folder])
            except logs.IdentifyError as exc:  # --table-only on a folder that is not there
                points, errors, new_errors = [], [str(exc)], [str(exc)]
                verdict = "refused"
            if new_errors:
                verdict = "refused: " + new_errors[0].split("excitation: ", 1)[-1].split(" (95")[0]
            if errors:
                rows.append(f"| {name} | {seed} | refused: {errors[0].split(': ', 1)[-1]} | | | | | | "
                            f"{verdict} | {wall:.0f} |")
                data[f"{name}-s{seed}"] = {"refused": errors[0], "new": verdict}
                continue
            b = points[0].best
            ek = 100.0 * (b.K - lin.K) / lin.K
            et = 100.0 * (b.T - lin.T) / lin.T
            rows.append(f"| {name} | {seed} | {b.K:.4f} | {ek:+.1f} % | {b.T:.1f} | {et:+.1f} % | "
                        f"{b.offset * 57.29578:+.2f} | {b.rms_deg:.3f} | {verdict} | {wall:.0f} |")
            data[f"{name}-s{seed}"] = {"K": b.K, "T": b.T, "K_err_pct": ek, "T_err_pct": et, "new": verdict}
            print(rows[-1], file=sys.stderr, flush=True)
    if args.json:  # exactly one JSON object on stdout (the rows went to stderr)
        print(json.dumps(data))
    else:
        print("\n".join(rows))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
