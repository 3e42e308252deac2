"""CPU per stand tick, today's path and this checkout side by side in one run (issue 17 item 1).

    .venv/bin/python bench/bench_tick.py                    # main as today's path, 4 rounds of 3000 ticks
    .venv/bin/python bench/bench_tick.py --baseline REV --rounds 6 --ticks 5000
    .venv/bin/python bench/bench_tick.py --pure             # also this checkout's pure-Python path
    .venv/bin/python bench/bench_tick.py --c-node           # also the C node (baseline's, this one's)

Each path is a child process (the tree of `--baseline`, with its compiled frame path built as
`scripts/setup` builds it, run by this virtualenv's Python; then this checkout), alternating, `--rounds`
times. In each: the crossing's rig (container ship, NMEA 0183 heading and speed, sea state 4, the C core,
the run folder's gz logs) engaged and turning; the CPU per tick (`stand.tick()` + `snapshot()`) as the best
of five chunks (the machine is shared: the least disturbed chunk is the closest to the code's own cost).
A whole crossing's CPU varies by a third from run to run on a loaded machine (`bench_crossing.py`); this
is the steadier figure for a change of the tick's cost. `--c-node` adds the same rig on the all-NMEA 2000
wiring with the Python node (n2k-py), with the baseline's C node (today-c) and with this checkout's
(n2k-c; `StandConfig.autopilot = "c"`: firmware/c/app in process through ctypes), and the C node on the
default wiring (NMEA 0183 heading and speed): the baseline's (today-c0) and this checkout's (c).
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
from pathlib import Path

import side_by_side as sbs

CHILD = r"""
import json, math, sys, tempfile, time
from stand.rig import Stand, StandConfig
n = int(sys.argv[1])
extra = json.loads(sys.argv[2]) if len(sys.argv) > 2 else {}
with tempfile.TemporaryDirectory() as d:
    s = Stand(StandConfig(plant="container", run_dir=d, speed=7.0, heading=1.5, lat=38.0, lon=5.0, sea=4,
                          **extra))
    s.panel.engage()
    for _ in range(10):
        s.tick()
    s.panel.set_heading(1.7)
    best = math.inf
    chunk = max(1, n // 5)
    for _ in range(5):
        c0 = time.process_time()
        for _ in range(chunk):
            s.tick()
            s.snapshot()
        best = min(best, (time.process_time() - c0) / chunk)
    s.close()
import bus.n2k.pgns as p
print(json.dumps({"us": best * 1e6, "compiled": not p.__file__.endswith(".py")}))
"""


def child(tree: Path | None, ticks: int, pure: bool, extra: dict[str, str] | None = None) -> dict[str, float]:
    env = dict(os.environ)
    env.pop("STAND_PURE_PYTHON", None)
    if pure:
        env["STAND_PURE_PYTHON"] = "1"
    if tree is not None:
        env["PYTHONPATH"] = str(tree)
    cwd = str(tree or sbs.ROOT)
    argv = [sys.executable, "-c", CHILD, str(ticks)] + ([json.dumps(extra)] if extra else [])
    out = subprocess.run(argv, cwd=cwd, env=env, capture_output=True, text=True, check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])  # type: ignore[no-any-return]


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--baseline", default="main", help="today's path: a revision (default main)")
    ap.add_argument("--rounds", type=int, default=4)
    ap.add_argument("--ticks", type=int, default=3000)
    ap.add_argument("--pure", action="store_true", help="also this checkout's pure-Python path")
    ap.add_argument("--c-node", action="store_true",
                    help="also this checkout on the all-NMEA 2000 wiring with the Python node and the C node")
    args = ap.parse_args()
    if args.rounds < 1 or args.ticks < 50:
        ap.error("--rounds >= 1, --ticks >= 50")
    tree = sbs.checkout(args.baseline)
    ways: list[tuple[str, Path | None, bool, dict[str, str]]] = [("today", tree, False, {}),
                                                                 ("new", None, False, {})]
    if args.pure:
        ways.append(("new-pure", None, True, {}))
    if args.c_node:
        ways += [("n2k-py", None, False, {"wiring": "n2k"}),
                 ("today-c", tree, False, {"wiring": "n2k", "autopilot": "c"}),
                 ("n2k-c", None, False, {"wiring": "n2k", "autopilot": "c"}),
                 ("today-c0", tree, False, {"autopilot": "c"}),
                 ("c", None, False, {"autopilot": "c"})]
    print(f"CPU per stand tick, today = {args.baseline}, {args.rounds} alternating rounds of {args.ticks} "
          f"ticks, load {sbs.load_average()}")
    got: dict[str, list[float]] = {w[0]: [] for w in ways}
    for _ in range(args.rounds):
        for label, t, pure, extra in ways:
            got[label].append(child(t, args.ticks, pure, extra)["us"])
    today = statistics.median(got["today"])
    for label, xs in got.items():
        med = statistics.median(xs)
        print(f"  {label:9s} {med:7.1f} us per tick (median; rounds {', '.join(f'{x:.0f}' for x in xs)})"
              + ("" if label == "today" else f" = {med / today:.2f} of today"))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
