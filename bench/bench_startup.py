"""A shipped scenario's fixed overhead (start-up and the end of a run: imports, boot, plots, report), today's
path and the new one side by side in one run.

    .venv/bin/python bench/bench_startup.py                  # steps-1 cut to 30 s, 3 alternating runs each
    .venv/bin/python bench/bench_startup.py --scenario fault-gyro-dropout --seconds 60 --repeat 5
    .venv/bin/python bench/bench_startup.py --baseline REV   # today's path = another revision

The scenario is a shipped one with its duration cut to `--seconds` (default 30: "a 30-second scenario takes
10 s today", issue 17), written to a temporary TOML that both paths run (`stand run FILE --json`), each a
child process of this one, alternating. Per path: the whole command's wall and CPU (the child's rusage), the
loop's own wall (metrics.json `wall_time_s`), and the fixed overhead = command wall - loop wall (goal <= 3 s).
Today's path: the tree of `--baseline` (`side_by_side.BASELINE`) run by this virtualenv's Python.
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

import side_by_side as sbs


def short_scenario(name: str, seconds: float, folder: Path) -> Path:
    """The shipped scenario `name` cut to `seconds` (its events from then on left out)."""
    import tomllib

    import tomli_w

    from events.parse import parse_time

    data = tomllib.loads((sbs.ROOT / "stand" / "scenarios" / f"{name}.toml").read_text())
    data.pop("duration_s", None)
    data["duration"] = f"{int(seconds) // 3600:02d}:{int(seconds) % 3600 // 60:02d}:{int(seconds) % 60:02d}"
    data["event"] = [e for e in data.get("event", []) if parse_time(e["t"]) < seconds]
    path = folder / f"{name}-{int(seconds)}s.toml"
    path.write_text(tomli_w.dumps(data))
    return path


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--scenario", default="steps-1", help="a shipped scenario (default steps-1)")
    ap.add_argument("--seconds", type=float, default=30.0, help="its duration, s (default 30)")
    ap.add_argument("--repeat", type=int, default=3, help="alternating runs of each path (medians shown)")
    ap.add_argument("--baseline", default=sbs.BASELINE,
                    help=f"today's path: a revision (default {sbs.BASELINE})")
    args = ap.parse_args()
    if args.repeat < 1 or not 1 <= args.seconds <= 86400:
        ap.error("--repeat >= 1, --seconds in 1..86400")
    work = Path(tempfile.mkdtemp(prefix="bench-startup-"))
    toml = short_scenario(args.scenario, args.seconds, work)
    ways = [sbs.Way("today", sbs.checkout(args.baseline)), sbs.Way("new")]
    print(f"{args.scenario} cut to {args.seconds:g} s, today = {args.baseline}, {args.repeat} alternating "
          f"run(s) each, load {sbs.load_average()}")
    got = sbs.alternate(ways, ["run", str(toml)], args.repeat, work)
    rows = {}
    for w in ways:
        ss = got[w.label]
        wall, cpu = sbs.med([x.wall for x in ss]), sbs.med([x.cpu for x in ss])
        loop = sbs.med([x.loop_wall for x in ss])
        fixed = sbs.med([x.wall - x.loop_wall for x in ss])
        rows[w.label] = (wall, cpu, fixed)
        print(f"  {w.label:6s} command {wall:5.1f} s wall, {cpu:5.1f} s CPU; loop {loop:5.2f} s wall; fixed "
              f"overhead {fixed:5.1f} s (runs: {', '.join(f'{x.wall:.1f}' for x in ss)} s; core "
              f"{ss[0].metrics.get('core_build') or ss[0].metrics.get('core')})")
    (tw, tc, tf), (nw, nc, nf) = rows["today"], rows["new"]
    print(f"  new / today: command wall {nw / tw:.2f}, CPU {nc / tc:.2f}, fixed overhead {nf / tf:.2f} "
          f"({tf:.1f} -> {nf:.1f} s)")
    print(f"  run folders under {work}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
