"""Issue 15 (identnl, identsea): the sea trial's PRBS (amplitude, one or two levels) and the identification's
model, side by side in one run.

`stand trials` at each amplitude, speed (0.5-1.5 U_nom) and seed, in calm water and in sea state 4 with a 1 kn
current, with a PRBS of one level (`--levels 1`) or the two-level PRBS (`--levels 2`: each bit at the
amplitude or 3 times it, `stand trials --levels 2`); each log identified twice in the same run: `main` (the
second order with a cubic term where the PRBS is 1.5 deg or more, T1 T2 r'' + (T1 + T2) r' + r + alpha r^3
= K (d + T3 d'), as main ships it) and `identsea` (the same with the weather model: the wind's weathervane
stiffness and the slowly varying yaw disturbance, `firmware.design.identify.fit_weather`); K and T against
`ship-plant linearize` at the same speed; the Cramer-Rao bound of the model kept beside (the best any
unbiased fit could do with that log's rudder and disturbance).

    .venv/bin/python bench/bench_identify_amplitude.py [--out runs/bench-identify-amp] [--amps 1,2,3,5]
        [--levels 1,2] [--seas 0,4] [--seeds 1,2,3] [--check] [--table-only] [--json]

The run folders are `OUT/sea{S}-amp{A}[-L2]-seed{N}/trial-{U}` (seed N + i at the i-th speed, as `stand
trials --seed N`); `--table-only` identifies the folders already there; each speed's trial wall time and
the trial's ship time (its TRIAL span) are printed. Without `--check` the estimates are
printed as the fit gives them (the refits under the log's own residual, which refuse a log whose K moves
by more than 5 % or T by more than 10 %, take minutes a log in a seaway); with it the refusals too. The
wave model is the plant's default (on main the Gauss-Markov wave yaw; the realistic sea of issue 12's
branch `seamodel` where that has landed: run the bench there, or give `--wave-model` where the scenario
has the key).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path
from typing import Any

from firmware import identify as logs
from plant_emulator.linearize import linearize
from stand import drive
from stand import scenario as S
from stand import trials as TR

U_NOM = 7.0
RATIOS = (0.5, 0.8, 1.0, 1.2, 1.5)
VERSIONS = (("main", False), ("identsea", True))  # the weather model off / on (the cubic model in both)


def folder_of(out: Path, sea: int, amp: float, seed: int, levels: int = 1) -> Path:
    return out / f"sea{sea}-amp{amp:g}{'-L2' if levels == 2 else ''}-seed{seed}"


def record(out: Path, sea: int, amp: float, seed: int, wave_model: str | None, levels: int = 1) -> float:
    t0 = time.perf_counter()
    cur = 1.0 if sea else 0.0
    for i, r in enumerate(RATIOS):
        u = round(r * U_NOM, 3)
        folder = folder_of(out, sea, amp, seed, levels) / f"trial-{u:g}"
        if (folder / "metrics.json").exists():
            continue
        t1 = time.perf_counter()
        text = TR.scenario_text("container", u, sea=sea, current_kn=cur, amplitude_deg=amp, seed=seed + i,
                                levels=levels)
        if wave_model and sea:
            text = text.replace("[sea]\n", f'[sea]\nwave_model = "{wave_model}"\n')
        sc = S.loads(text, f"trial-{u:g}.toml")
        drive.run(sc, folder, drive.RunSetup(progress=False))
        span = TR.trial_span(folder)
        ship = (span["trial_end_s"] or 0.0) - (span["trial_start_s"] or 0.0)
        print(f"  {folder}: trial {ship:.0f} s of ship time, ended in {span['ended_in']}; "
              f"{time.perf_counter() - t1:.0f} s wall", file=sys.stderr)
    return time.perf_counter() - t0


def identify(folder: Path, weather: bool, check: bool) -> tuple[list[dict[str, Any]], list[str], float]:
    t0 = time.perf_counter()
    pts, errs = logs.identify([folder], spread_check=check, weather=weather)
    rows = []
    for p in pts:
        lin = linearize(p.speed)
        b = p.best
        rows.append({"speed": p.speed, "K_err_pct": 100.0 * (b.K / lin.K - 1.0),
                     "T_err_pct": 100.0 * (b.T / lin.T - 1.0), "model": p.as_json()["model"],
                     "alpha": b.alpha, "amplitude_deg": p.amplitude_deg, "rms_deg": b.rms_deg,
                     "crb_K_pct": p.bound.K_pct if p.bound else None,
                     "crb_T_pct": p.bound.T_pct if p.bound else None,
                     "ci_K_pct": 50.0 * (b.K_ci[1] - b.K_ci[0]) / b.K,
                     "ci_T_pct": 50.0 * (b.T_ci[1] - b.T_ci[0]) / b.T, "stiffness": b.stiffness})
    return rows, errs, time.perf_counter() - t0


def _speed_of(err: str) -> float | None:
    for r in RATIOS:
        u = round(r * U_NOM, 3)
        if f"trial-{u:g}/" in err or f"trial-{u:g}\\" in err:
            return u
    return None


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", type=Path, default=Path("runs/bench-identify-amp"))
    ap.add_argument("--amps", default="1,2,3,5", help="PRBS amplitudes, deg (default 1,2,3,5)")
    ap.add_argument("--levels", default="1", help="PRBS levels, 1 and / or 2 (default 1)")
    ap.add_argument("--seas", default="0,4", help="sea states (default 0,4; > 0 with a 1 kn current)")
    ap.add_argument("--seeds", default="1,2,3", help="seeds (default 1,2,3)")
    ap.add_argument("--calm-seeds", default="1", help="seeds in calm water (default 1: no randomness there "
                    "but the gyro's noise)")
    ap.add_argument("--wave-model", help="the scenario's [sea] wave_model (where the plant has it)")
    ap.add_argument("--check", action="store_true", help="the refits under the log's own residual too")
    ap.add_argument("--table-only", action="store_true", help="identify the run folders already there")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    try:
        amps = [float(a) for a in args.amps.split(",")]
        levels_list = [int(a) for a in args.levels.split(",")]
        if any(lv not in (1, 2) for lv in levels_list):
            raise ValueError("--levels: 1 or 2")
        seas = [int(a) for a in args.seas.split(",")]
        seeds = [int(a) for a in args.seeds.split(",")]
        calm_seeds = [int(a) for a in args.calm_seeds.split(",")]
    except ValueError as exc:
        print(f"bench_identify_amplitude: error: {exc}", file=sys.stderr)
        return 2
    table = sys.stderr if args.json else sys.stdout
    rows = ["| sea | PRBS [deg] | seed | U [m/s] | main: K err | T err | model | identsea: K err | T err | "
            "model | alpha [s²/rad²] | Cramér-Rao K / T (95 %) |", "|" + "---|" * 12]
    summary = ["| sea | PRBS [deg] | version | logs | identified | within 5 % / 10 % | worst K err | "
               "worst T err | Cramér-Rao K (median) | Cramér-Rao T (median) |", "|" + "---|" * 10]
    combos = [(amp, lv) for amp in amps for lv in levels_list]
    data: dict[str, Any] = {}
    for sea in seas:
        sea_txt = f"{sea}{' + 1 kn' if sea else ''}"
        for amp, lv in combos:
            ptxt = f"{amp:g}" if lv == 1 else f"{amp:g} / {3 * amp:g}"
            per: dict[str, list[dict[str, Any]]] = {v: [] for v, _ in VERSIONS}
            refused: dict[str, list[str]] = {v: [] for v, _ in VERSIONS}
            nlogs = 0
            for seed in (seeds if sea else calm_seeds):
                folder = folder_of(args.out, sea, amp, seed, lv)
                key = folder.name
                wall = 0.0 if args.table_only else record(args.out, sea, amp, seed, args.wave_model, lv)
                res = {}
                for v, nl in VERSIONS:
                    r, e, w = identify(folder, nl, args.check)
                    res[v] = (r, e)
                    per[v] += r
                    refused[v] += e
                    data.setdefault(key, {})[v] = {
                        "points": r, "refused": e, "identify_wall_s": round(w, 1)}
                    print(f"  {key} {v}: " + "; ".join(
                        f"{q['speed']:.2f} K {q['K_err_pct']:+.1f} % T {q['T_err_pct']:+.1f} % {q['model']}"
                        for q in r) + "".join(f"; refused: {x[-90:]}" for x in e) + f" ({w:.0f} s)",
                        file=sys.stderr, flush=True)
                data[key]["trials_wall_s"] = round(wall, 1)
                nlogs += len(RATIOS)
                for rr in RATIOS:
                    u = round(rr * U_NOM, 3)
                    cells = []
                    crb = ""
                    for v, _ in VERSIONS:
                        r, e = res[v]
                        p = next((q for q in r if abs(q["speed"] - u) < 0.05 * u), None)
                        if p is None:
                            why = next((x.split(": ", 1)[1] for x in e if _speed_of(x) == u), "no log")
                            cells.append(f"refused: {why[:60]}… | | ")
                            continue
                        cells.append(f"{p['K_err_pct']:+.1f} % | {p['T_err_pct']:+.1f} % | {p['model']}")
                        if v == "identsea":
                            al = f"{p['alpha']:.3g}" if p["alpha"] is not None else "–"
                            crb = (f"{al} | ±{p['crb_K_pct']:.1f} % / ±{p['crb_T_pct']:.1f} %"
                                   if p["crb_K_pct"] is not None else f"{al} | –")
                    if not crb:
                        crb = "– | –"
                    rows.append(f"| {sea_txt} | {ptxt} | {seed} | {u:.2f} | {cells[0]} | {cells[1]} | "
                                f"{crb} |")
                print(f"sea {sea} PRBS {ptxt} seed {seed}: trials {wall:.0f} s wall, identify "
                      + ", ".join(f"{v} {data[key][v]['identify_wall_s']:.0f} s"
                                  for v, _ in VERSIONS), file=sys.stderr)
            for v, _ in VERSIONS:
                r = per[v]
                ok = sum(1 for p in r if abs(p["K_err_pct"]) <= 5.0 and abs(p["T_err_pct"]) <= 10.0)
                wk = max((abs(p["K_err_pct"]) for p in r), default=float("nan"))
                wt = max((abs(p["T_err_pct"]) for p in r), default=float("nan"))
                ck = sorted(p["crb_K_pct"] for p in r if p["crb_K_pct"] is not None)
                ct = sorted(p["crb_T_pct"] for p in r if p["crb_T_pct"] is not None)
                mk = f"±{ck[len(ck) // 2]:.1f} %" if ck else "–"
                mt = f"±{ct[len(ct) // 2]:.1f} %" if ct else "–"
                summary.append(f"| {sea_txt} | {ptxt} | {v} | {nlogs} | {len(r)} | {ok} | {wk:.1f} % | "
                               f"{wt:.1f} % | {mk} | {mt} |")
    print("\n".join(summary), file=table)
    print(file=table)
    print("\n".join(rows), file=table)
    if args.json:
        print(json.dumps(data, default=float))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
