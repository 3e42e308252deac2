"""Control quality from the shipped scenarios: runs each one (lockstep, embedded default) and prints the
table of docs/stand.md (overshoot of course changes, heading RMS on straight legs, rudder use, alarms,
the IMO 20/20 first-overshoot limit where it applies).

    .venv/bin/python bench/bench_scenarios.py [--out runs/bench] [--only steps-1,zigzag] [--table-only]

`--table-only` rebuilds the table from run folders already there.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

from stand import drive
from stand import scenario as S

IMO_20_20_FIRST_OVERSHOOT_DEG = 25.0  # MSC.137(76) 5.3: 20/20 zig-zag, first overshoot <= 25 deg


def row(name: str, m: dict) -> str:
    ch = m.get("course_changes", [])
    over = [c["overshoot_deg"] for c in ch]
    settle = [c["settle_s"] for c in ch if c.get("settle_s") is not None]
    alarms = sorted({a["alarm"] for a in m.get("alarms", []) if a.get("state") == "raised"})
    imo = ""
    if name == "zigzag" and over:
        imo = f"{'pass' if over[0] <= IMO_20_20_FIRST_OVERSHOOT_DEG else 'FAIL'} ({over[0]:.1f} <= 25)"

    def f(v, fmt="{:.2f}"):
        return "–" if v is None else fmt.format(v)

    speed = m["legs"][0].get("mean_stw_m_s") if m.get("legs") else None
    return (
        f"| {name} | {m.get('sea_state')} | {f(speed)} | "
        f"{','.join(map(str, m.get('controllers_used', [])))} | "
        f"{len(ch)} | {f(max(over) if over else None)} | {f(sum(over) / len(over) if over else None)} | "
        f"{f(sum(settle) / len(settle) if settle else None, '{:.0f}')} | "
        f"{f(m.get('heading_rms_deg'), '{:.3f}')} | "
        f"{f(m.get('heading_max_deg'))} | {f(m.get('rudder_mean_abs_deg'))} | "
        f"{f(m.get('rudder_travel_deg'), '{:.0f}')} | {f(m.get('max_rudder_rate_deg_s'))} | "
        f"{', '.join(alarms) or 'none'} | {imo} |"
    )


HEADER = (
    "| scenario | sea state | mean STW [m/s] | controllers | course changes | max overshoot [deg] | "
    "mean overshoot [deg] | mean settling (±2°, 60 s) [s] | heading RMS straight [deg] | heading max "
    "straight [deg] | mean abs rudder [deg] | rudder travel [deg] | max rudder rate [deg/s] | alarms | "
    "IMO 20/20 1st overshoot |\n|" + "---|" * 15
)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", type=Path, default=Path("runs/bench"))
    ap.add_argument("--only", help="comma-separated scenario names")
    ap.add_argument("--table-only", action="store_true")
    args = ap.parse_args()
    # the crossings have their bench (bench_crossing.py), issue 12's law-* scenarios theirs (bench_laws.py)
    names = [p.stem for p in S.shipped() if not p.stem.startswith(("crossing", "law-"))]
    if args.only:
        names = [n for n in names if n in args.only.split(",")]
    rows = []
    for name in names:
        folder = args.out / name
        if not args.table_only:
            sc = S.load(S.resolve(name))
            t0 = time.perf_counter()
            drive.run(sc, folder, drive.RunSetup(progress=False))
            print(f"{name}: {time.perf_counter() - t0:.1f} s wall", file=sys.stderr)
        mp = folder / "metrics.json"
        if mp.exists():
            rows.append(row(name, json.loads(mp.read_text())))
    print(HEADER)
    print("\n".join(rows))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
