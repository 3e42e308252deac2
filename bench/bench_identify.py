"""Commissioning from sea trials (issue 15), side by side with the plant's own linearisation, in one run:

1. `stand trials` at 0.5, 0.8, 1.0, 1.2 and 1.5 U_nom in calm water and in sea state 4 with a current, then
   `autopilot identify` on the logs, twice in the same run: `old` (without the refits under the log's own
   residual, as main had it before) and `new`: the identified K and T (or the refusal) beside
   `ship-plant linearize` at the same speeds (the error in %), the trial's wall time;
2. the closed loop with the identified bank (calm water's) beside the `linearized` bank on shipped
   scenarios (course-change overshoot and heading RMS on straight legs, the difference in %).

    .venv/bin/python bench/bench_identify.py [--out runs/bench-identify] [--only-identify]
        [--scenarios steps-1,steps-3,zigzag,threshold,crossing] [--table-only] [--json]

`crossing` is the quick crossing (`stand crossing --quick`). The README's issue-15 tables are its output.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path
from typing import Any

from firmware import identify as logs
from firmware.design import identify as ident
from plant_emulator.linearize import linearize
from stand import drive
from stand import scenario as S
from stand import trials as TR
from stand.crossing import QUICK_ROT_DEG_S, QUICK_SCALE

U_NOM = 7.0
RATIOS = (0.5, 0.8, 1.0, 1.2, 1.5)
BANK_RATIOS = (0.5, 0.8, 1.2, 1.5)  # the `linearized` bank's working points
SEAS = ((0, 0.0), (4, 1.0))  # (sea state, current kn)
SCENARIOS = ("steps-1", "steps-3", "zigzag", "threshold", "crossing")


def run_trials(out: Path, sea: int, current: float, table_only: bool) -> tuple[Path, float]:
    folder = out / f"trials-sea{sea}"
    t0 = time.perf_counter()
    if not table_only:
        for i, r in enumerate(RATIOS):
            u = round(r * U_NOM, 3)
            sc = S.loads(TR.scenario_text("container", u, sea=sea, current_kn=current, seed=1 + i),
                         f"trial-{u:g}.toml")
            drive.run(sc, folder / f"trial-{u:g}", drive.RunSetup(progress=False))
    return folder, time.perf_counter() - t0


def _cells(p: Any, lin: Any) -> tuple[str, str, float, float]:
    b = p.best
    ek = 100.0 * (b.K - lin.K) / lin.K
    et = 100.0 * (b.T - lin.T) / lin.T
    return (f"{b.K:.4f} ({b.K_ci[0]:.4f}–{b.K_ci[1]:.4f}) | {ek:+.1f} %",
            f"{b.T:.1f} ({b.T_ci[0]:.1f}–{b.T_ci[1]:.1f}) | {et:+.1f} %", ek, et)


def _refusal(errors: list[str], speed: float) -> str | None:
    for e in errors:
        if f"trial-{speed:g}/" in e or f"trial-{speed:g}\\" in e:
            return e.split(": ", 1)[1] if ": " in e else e
    return None


def identify_table(out: Path, table_only: bool) -> tuple[list[str], dict[str, Any], dict[int, Path]]:
    """Each log identified twice in one run: `old` (main before the refits under the log's own residual:
    `spread_check=False`) and `new`."""
    rows = ["| sea | U [m/s] | version | K identified [1/s] (95 %) | K err | T identified [s] (95 %) | "
            "T err | model | offset [deg] | fit RMS [deg] | K at 10° (relay) |",
            "|" + "---|" * 11]
    bounds = ["| sea | U [m/s] | Cramér-Rao K (95 %) | Cramér-Rao T (95 %) | PRBS [s] | "
              "PRBS for 5 % / 10 % [min] | wind instrument in the log |", "|" + "---|" * 7]
    data: dict[str, Any] = {}
    banks: dict[int, Path] = {}
    for sea, cur in SEAS:
        folder, wall = run_trials(out, sea, cur, table_only)
        res = {}
        walls = {}
        for label, chk in (("old", False), ("new", True)):
            t0 = time.perf_counter()
            res[label] = logs.identify([folder], spread_check=chk)
            walls[label] = time.perf_counter() - t0
        points, errors = res["new"]
        if errors:
            print("\n".join(errors), file=sys.stderr)
        bank = out / f"identified-sea{sea}.toml"
        # the closed loop's bank: the working points of the `linearized` bank (0.5, 0.8, 1.2, 1.5 U_nom), so
        # that the two banks switch at the same speeds and differ only in their K and T
        same = [p for p in points if any(abs(p.speed - r * U_NOM) < 0.05 for r in BANK_RATIOS)]
        if same:
            bank.write_text(ident.bank_toml(same, U_NOM, f"identified-sea{sea}"), encoding="utf-8")
            banks[sea] = bank
        key = f"sea{sea}"
        data[key] = {"trials_wall_s": round(wall, 1), "identify_wall_s": {k: round(v, 1) for k, v in
                                                                           walls.items()},
                     "old": {"points": [], "refused": res["old"][1]},
                     "new": {"points": [], "refused": errors}}
        sea_txt = f"{sea}{' + ' + format(cur, 'g') + ' kn' if cur else ''}"
        # the Cramer-Rao bound of each log that fits at all (the fit without the refits: its residual is the
        # disturbance the bound is for)
        for q in sorted(res["old"][0], key=lambda q: q.speed):
            bd = q.bound
            if bd is not None:
                bounds.append(f"| {sea_txt} | {q.speed:.2f} | ±{bd.K_pct:.1f} % | ±{bd.T_pct:.1f} % | "
                              f"{bd.window_s:.0f} | {bd.need_s / 60.0:.0f} | {'yes' if q.wind else 'no'} |")
                data[key].setdefault("bound", []).append(
                    {"speed": q.speed, "K_pct": bd.K_pct, "T_pct": bd.T_pct, "window_s": bd.window_s,
                     "need_s": bd.need_s, "wind": q.wind})
        for r in RATIOS:
            u = round(r * U_NOM, 3)
            lin = linearize(u)
            for label in ("old", "new"):
                pts, errs = res[label]
                p = next((q for q in pts if abs(q.speed - u) < 0.05 * u), None)
                if p is None:
                    why = _refusal(errs, u) or "no point"
                    rows.append(f"| {sea_txt} | {u:.2f} | {label} | refused: \"{why}\" | | | | | | | |")
                    continue
                kc, tc, ek, et = _cells(p, lin)
                b = p.best
                data[key][label]["points"].append({**p.as_json(), "K_lin": lin.K, "T_lin": lin.T,
                                                   "K_err_pct": ek, "T_err_pct": et, "K_turn": p.K_turn,
                                                   "order": b.order})
                kt = f"{p.K_turn:.4f}" if p.K_turn is not None else "–"
                model = "2nd" if b.order == 2 else "1st"
                rows.append(f"| {sea_txt} | {p.speed:.2f} | {label} | {kc} | {tc} | {model} | "
                            f"{b.offset * 57.29578:+.2f} | {b.rms_deg:.3f} | {kt} |")
        print(f"sea {sea}: trials {wall:.0f} s wall, identify old {walls['old']:.0f} s, "
              f"new {walls['new']:.0f} s", file=sys.stderr)
    return rows + [""] + bounds, data, banks


def _scenario(name: str) -> S.Scenario:
    if name == "crossing":
        sc = S.load(S.resolve("crossing"))
        sc.duration_scale = QUICK_SCALE
        sc.rot_deg_s = sc.rot_deg_s or QUICK_ROT_DEG_S
        sc.name = f"crossing-x{QUICK_SCALE:g}"
        return sc
    return S.load(S.resolve(name))


def _metrics(m: dict[str, Any]) -> tuple[float | None, float | None]:
    over = [c["overshoot_deg"] for c in m.get("course_changes", [])]
    return (max(over) if over else None), m.get("heading_rms_deg")


def closed_loop_table(out: Path, bank: Path | None, names: list[str], table_only: bool,
                      keep: tuple[str, ...] = ()) -> tuple[list[str], dict[str, Any]]:
    rows = ["| scenario | max overshoot linearized [deg] | identified | diff | heading RMS linearized "
            "[deg] | identified | diff |", "|" + "---|" * 7]
    data: dict[str, Any] = {}
    for name in names:
        res = {}
        for label, b in (("linearized", "linearized"), ("identified", str(bank) if bank else None)):
            if b is None:
                continue
            folder = out / "closed-loop" / f"{name}-{label}"
            if not table_only and not (label in keep and folder.is_dir()):
                sc = _scenario(name)
                sc.bank = S.resolve_bank(b)
                drive.run(sc, folder, drive.RunSetup(progress=False))
            mp = folder / "metrics.json"
            if mp.exists():
                res[label] = _metrics(json.loads(mp.read_text()))
        if len(res) < 2:
            continue
        (o1, h1), (o2, h2) = res["linearized"], res["identified"]

        def f(v: float | None, fmt: str = "{:.2f}") -> str:
            return "–" if v is None else fmt.format(v)

        def d(a: float | None, b: float | None) -> str:
            return "–" if a is None or b is None or a == 0 else f"{100.0 * (b - a) / a:+.1f} %"

        rows.append(f"| {name} | {f(o1)} | {f(o2)} | {d(o1, o2)} | {f(h1, '{:.3f}')} | {f(h2, '{:.3f}')} | "
                    f"{d(h1, h2)} |")
        data[name] = {"overshoot_deg": [o1, o2], "heading_rms_deg": [h1, h2]}
        print(f"{name}: done", file=sys.stderr)
    return rows, data


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", type=Path, default=Path("runs/bench-identify"))
    ap.add_argument("--only-identify", action="store_true", help="the trials and the identification only")
    ap.add_argument("--scenarios", help=f"comma-separated (default {','.join(SCENARIOS)})")
    ap.add_argument("--table-only", action="store_true", help="rebuild the tables from the run folders there")
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--keep", default="", metavar="LABELS",
                    help="reuse these banks' closed-loop run folders already there (linearized,identified)")
    ap.add_argument("--keep-trials", action="store_true", help="reuse the trials' run folders already there")
    args = ap.parse_args()
    for name in (args.scenarios.split(",") if args.scenarios else []):
        try:
            S.resolve(name)
        except S.ScenarioError as exc:
            print(f"bench_identify: error: --scenarios: {exc}", file=sys.stderr)
            return 2
    rows, data, banks = identify_table(args.out, args.table_only or args.keep_trials)
    out: dict[str, Any] = {"identify": data}
    table = sys.stderr if args.json else sys.stdout  # --json: exactly one JSON object on stdout
    print("\n".join(rows), file=table)
    if not args.only_identify:
        names = args.scenarios.split(",") if args.scenarios else list(SCENARIOS)
        cl_rows, cl = closed_loop_table(args.out, banks.get(0), names, args.table_only,
                                        tuple(k for k in args.keep.split(",") if k))
        out["closed_loop"] = cl
        print(file=table)
        print("\n".join(cl_rows), file=table)
    if args.json:
        print(json.dumps(out, default=float))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
