"""The control laws side by side on issue 12's scenarios (stand/scenarios/law-*.toml): runs each scenario
with the paper's law and, when the stand offers it (`stand run --law`), the planned one, in one run of this
script, then prints one table (scenario, law, largest overshoot, the low-frequency heading's in a sea with
wave-frequency yaw (the wave yaw left out: docs/stand.md), off-heading alarms, heading RMS on straight
legs, rudder travel per hour, the largest rudder order rate from tick to tick, slowest change to within
1 deg for good, changes not in the ordered direction) and writes `stand compare` of each pair (compare.md
and overlaid plots) beside the run folders.

    .venv/bin/python bench/bench_laws.py [--out runs/bench-laws] [--only law-presses,law-turns-100]
                                         [--laws paper,planned] [--weather auto] [--seeds 16,17,18]
                                         [--wave-models resonator,gauss-markov] [--table-only] [--json]

`--laws` defaults to every law `stand run --law` accepts (only `paper` before the planned law lands).
`--weather` sets the planned law's weather setting (`stand run --weather`; the paper's law has none); a
comma-separated list (`off,auto`) runs the planned law once per setting (folders `LAW-weather-W`);
`--wave-models` runs each scenario in each of the plant's wave models (`stand run --wave-model`: resonator,
the default, and gauss-markov, the sea before issue 12's sea model; folders `NAME/MODEL/...`), side by side;
`--seeds` runs each scenario with each seed (`stand run --seed`; folders `NAME/LAW/seed-N`, a row per seed).
`--table-only` rebuilds the table from run folders already there. Runs are lockstep, embedded, sequential
(the machine is shared): about 10-40 s of wall time per run.
"""

from __future__ import annotations

import argparse
import contextlib
import io
import json
import math
import re
import sys
import time
from pathlib import Path
from typing import Any

from stand import cli as stand_cli
from stand import scenario as S

PREFIX = "law-"
ALL_LAWS = ("paper", "planned")


def available_laws() -> tuple[tuple[str, ...], bool]:
    """The laws `stand run --law` accepts and whether the option exists (("paper",), False before it does)."""
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf), contextlib.suppress(SystemExit):
        stand_cli.main(["run", "--help"])
    text = buf.getvalue()
    if "--law" not in text:
        return ("paper",), False
    m = re.search(r"--law \{([a-z,]+)\}", text)
    return (tuple(m.group(1).split(",")) if m else ALL_LAWS), True


def scenario_names() -> list[str]:
    return [p.stem for p in S.shipped() if p.stem.startswith(PREFIX)]


def run_one(name: str, law: str, folder: Path, with_law_option: bool, weather: str | None = None,
            seed: int | None = None, wave_model: str | None = None) -> dict[str, Any]:
    argv = ["run", name, "--out", str(folder), "--json", "--no-progress"]
    if with_law_option:
        argv += ["--law", law]
    if weather is not None and law != "paper":
        argv += ["--weather", weather]
    if seed is not None:
        argv += ["--seed", str(seed)]
    if wave_model is not None:
        argv += ["--wave-model", wave_model]
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        rc = stand_cli.main(argv)
    if rc != 0:
        raise RuntimeError(f"stand {' '.join(argv)}: exit {rc}")
    return json.loads(buf.getvalue())


def compare(a: Path, b: Path, la: str, lb: str) -> None:
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        stand_cli.main(["compare", str(a), str(b), "--label-a", la, "--label-b", lb, "--out",
                        str(b.parent / f"compare-{b.parent.name}")])


def figures(m: dict[str, Any]) -> dict[str, Any]:
    """The table's figures of one run (from metrics.json; older folders: computed from what is there)."""
    ch = m.get("course_changes", [])
    raised = [a for a in m.get("alarms", []) if a.get("state", "raised") == "raised"]
    within = [c.get("within_1deg_s") for c in ch]
    sim = m.get("sim_time_s") or 0.0
    travel_h = m.get("rudder_travel_deg_h")
    if travel_h is None and sim > 0 and m.get("rudder_travel_deg") is not None:
        travel_h = m["rudder_travel_deg"] * 3600.0 / sim
    return {
        "changes": len(ch),
        "max_overshoot_deg": max((c["overshoot_deg"] for c in ch), default=None),
        # the low-frequency heading's (the wave yaw left out), in a sea with wave-frequency yaw
        "max_overshoot_lf_deg": max((c["overshoot_lf_deg"] for c in ch if "overshoot_lf_deg" in c),
                                    default=None),
        "off_heading_alarms": m.get(
            "off_heading_alarms", sum(1 for a in raised if a.get("alarm") == "off_heading")
        ),
        "heading_rms_deg": m.get("heading_rms_deg"),
        "rudder_travel_deg_h": travel_h,
        "within_1deg_max_s": max((w for w in within if w is not None), default=None),
        "never_within_1deg": sum(1 for w in within if w is None),
        "not_as_ordered": sum(1 for c in ch if c.get("as_ordered") is False),
        "max_order_rate_deg_s": m.get("max_rudder_order_rate_deg_s"),
        "alarms": sorted({a["alarm"] for a in raised}),
    }


def _f(v: Any, fmt: str) -> str:
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return "–"
    return fmt.format(v)


HEADER = (
    "| scenario | law | changes | max overshoot [deg] | LF overshoot [deg] | off-heading alarms | "
    "heading RMS straight [deg] | rudder travel [deg/h] | max order rate [deg/s] | "
    "slowest to within 1° for good [min] | never within 1° | not the ordered way | alarms |\n|" + "---|" * 13
)


def row(name: str, law: str, f: dict[str, Any]) -> str:
    within = f["within_1deg_max_s"]
    return (
        f"| {name} | {law} | {f['changes']} | {_f(f['max_overshoot_deg'], '{:.2f}')} | "
        f"{_f(f.get('max_overshoot_lf_deg'), '{:.2f}')} | "
        f"{f['off_heading_alarms']} | {_f(f['heading_rms_deg'], '{:.3f}')} | "
        f"{_f(f['rudder_travel_deg_h'], '{:.0f}')} | {_f(f['max_order_rate_deg_s'], '{:.1f}')} | "
        f"{_f(within / 60.0 if within is not None else None, '{:.1f}')} | "
        f"{f['never_within_1deg']} | {f['not_as_ordered']} | {', '.join(f['alarms']) or 'none'} |"
    )


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", type=Path, default=Path("runs/bench-laws"), help="where the run folders go")
    ap.add_argument("--only", help="comma-separated scenario names (default: every law-* scenario)")
    ap.add_argument("--laws", help="comma-separated laws (default: every law `stand run --law` accepts)")
    ap.add_argument("--weather", help="the planned law's weather: off | 1..7 | auto (default: scenario's)")
    ap.add_argument("--seeds", help="comma-separated seeds, a run of each scenario and law per seed")
    ap.add_argument("--wave-models", help="comma-separated plant wave models: resonator, gauss-markov "
                    "(default: the scenario's)")
    ap.add_argument("--table-only", action="store_true", help="rebuild the table from the run folders there")
    ap.add_argument("--json", action="store_true", help="print one JSON object instead of the table")
    args = ap.parse_args(argv)
    names = scenario_names()
    if args.only:
        wanted = args.only.split(",")
        unknown = [n for n in wanted if n not in names]
        if unknown:
            print(f"bench_laws: unknown scenario {', '.join(unknown)} (known: {', '.join(names)})",
                  file=sys.stderr)
            return 2
        names = [n for n in names if n in wanted]
    offered, law_option = available_laws()
    laws = tuple(args.laws.split(",")) if args.laws else offered
    missing = [law for law in laws if law not in offered and not args.table_only]
    if missing:
        print(f"bench_laws: stand run does not offer law {', '.join(missing)} "
              f"(offered: {', '.join(offered)})", file=sys.stderr)
        return 2
    seeds: list[int | None] = [None]
    if args.seeds:
        try:
            seeds = [int(x) for x in args.seeds.split(",")]
        except ValueError:
            print(f"bench_laws: --seeds {args.seeds!r}: comma-separated integers expected", file=sys.stderr)
            return 2
    weathers: list[str | None] = [None] if args.weather is None else list(args.weather.split(","))
    bad = [w for w in weathers if w is not None and w not in ("off", "auto", *map(str, range(1, 8)))]
    if bad:
        print(f"bench_laws: --weather {args.weather!r}: off, 1..7 or auto expected", file=sys.stderr)
        return 2
    models: list[str | None] = [None] if not args.wave_models else list(args.wave_models.split(","))
    bad = [m for m in models if m is not None and m not in S.WAVE_MODELS]
    if bad:
        print(f"bench_laws: --wave-models {args.wave_models!r}: {', '.join(S.WAVE_MODELS)} expected",
              file=sys.stderr)
        return 2
    variants = [(law, w) for law in laws for w in ([None] if law == "paper" else weathers)]
    results: dict[str, dict[str, Any]] = {}
    rows = []
    for name in names:
        for model in models:
            base = args.out / name if model is None else args.out / name / model
            for seed in seeds:
                key = name if seed is None else f"{name} seed {seed}"
                if model is not None:
                    key += f" ({model} sea)"
                results[key] = {}
                for law, weather in variants:
                    tag = law if weather is None or len(weathers) == 1 else f"{law}-weather-{weather}"
                    folder = base / tag if seed is None else base / tag / f"seed-{seed}"
                    label = law if weather is None else f"{law}, weather {weather}"
                    if not args.table_only:
                        t0 = time.perf_counter()
                        run_one(name, law, folder, law_option, weather, seed, model)
                        print(f"{key} ({label}): {time.perf_counter() - t0:.1f} s wall", file=sys.stderr)
                    mp = folder / "metrics.json"
                    if not mp.exists():
                        continue
                    f = figures(json.loads(mp.read_text(encoding="utf-8")))
                    results[key][tag] = f
                    rows.append(row(key, label, f))
                done = [t for t in results[key]]
                if len(done) >= 2 and not args.table_only and seed is None:
                    a, b = done[0], done[1]
                    compare(base / a, base / b, a, b)
    if args.json:
        print(json.dumps({"laws": list(laws), "scenarios": results}))
    else:
        print(HEADER)
        print("\n".join(rows))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
