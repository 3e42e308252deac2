"""Microseconds per control step: the fixed-point core vs the float twin, side by side, in CPython.

    .venv/bin/python bench/bench_firmware.py [--batches 40] [--batch 1000] [--json]

Both controllers are engaged (AUTO, paper bank, point 3, Ts = 0.1 s) and fed the same pre-computed
heading / speed / rudder sequence (a course change in progress plus wave yaw), so every step runs the full
path: input ages, scheduling, setpoint path, PID, supervision, outputs. Each figure is the median over
``batches`` batches of ``batch`` steps (per step), with the 10th and 90th percentiles.
"""

from __future__ import annotations

import argparse
import json
import math
import platform
import statistics
import sys
import time

from firmware.core import Inputs, Outputs, State, io, reset, step
from firmware.design.config import design_for
from firmware.twin import Twin


def _inputs(n: int) -> list[tuple[int, int, int]]:
    seq = []
    for k in range(n):
        psi = 1.0 + 0.0005 * k + math.radians(0.5) * math.sin(0.6 * k * 0.1)
        rudder = int(200 * math.sin(0.01 * k))
        seq.append((int(round(psi / 1e-4)) % io.HEADING_FULL, 1530 + (k % 7) - 3, rudder))
    return seq


def bench_core(seq: list[tuple[int, int, int]], batches: int) -> list[float]:
    d = design_for("paper")
    cfg, st, inp, out = d.config, State(), Inputs(), Outputs()
    reset(cfg, st, 0)
    inp.heading_fresh = inp.stw_fresh = inp.rudder_fresh = inp.rot_fresh = 1
    inp.heading, inp.stw = seq[0][0], seq[0][1]
    step(cfg, st, inp, out)
    inp.cmd = io.CMD_ENGAGE
    step(cfg, st, inp, out)
    inp.cmd = io.CMD_CHANGE_HEADING
    inp.cmd_arg = 5236
    step(cfg, st, inp, out)
    inp.cmd = 0
    per: list[float] = []
    for _ in range(batches):
        t0 = time.perf_counter_ns()
        for h, v, r in seq:
            inp.heading = h
            inp.stw = v
            inp.rudder = r
            step(cfg, st, inp, out)
        per.append((time.perf_counter_ns() - t0) / 1000.0 / len(seq))
    assert out.mode in (io.MODE_AUTO, io.MODE_TURN)
    return per


def bench_twin(seq: list[tuple[int, int, int]], batches: int) -> list[float]:
    d = design_for("paper")
    t = Twin(d)
    fseq = [(h * 1e-4, v * 0.01, r * 1e-4) for h, v, r in seq]
    t.tick(fseq[0][0], fseq[0][1], 0.0)
    t.tick(fseq[0][0], fseq[0][1], 0.0, io.CMD_ENGAGE)
    t.tick(fseq[0][0], fseq[0][1], 0.0, io.CMD_CHANGE_HEADING, 5236)
    tick = t.tick
    per: list[float] = []
    for _ in range(batches):
        t0 = time.perf_counter_ns()
        for h, v, r in fseq:
            tick(h, v, r)
        per.append((time.perf_counter_ns() - t0) / 1000.0 / len(fseq))
    return per


def _summary(xs: list[float]) -> dict[str, float]:
    q = statistics.quantiles(xs, n=10)
    return {"median_us": statistics.median(xs), "p10_us": q[0], "p90_us": q[-1]}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--batches", type=int, default=40)
    ap.add_argument("--batch", type=int, default=1000)
    ap.add_argument("--json", action="store_true")
    a = ap.parse_args(argv)
    seq = _inputs(a.batch)
    res = {}
    # interleave so that load changes on a shared machine hit both alike
    core: list[float] = []
    twin: list[float] = []
    for _ in range(4):
        core += bench_core(seq, a.batches // 4 or 1)
        twin += bench_twin(seq, a.batches // 4 or 1)
    res = {"fixed_point_core": _summary(core), "float_twin": _summary(twin),
           "python": platform.python_version(), "machine": platform.machine(),
           "steps_per_batch": a.batch, "batches": len(core), "goal_core_median_us": 20.0}
    if a.json:
        print(json.dumps(res))
    else:
        print(f"CPython {res['python']} on {res['machine']}: {len(core)} batches x {a.batch} steps")
        print(f"{'controller':<22}{'median us/step':>15}{'p10':>9}{'p90':>9}")
        for name in ("fixed_point_core", "float_twin"):
            s = res[name]
            print(f"{name:<22}{s['median_us']:>15.2f}{s['p10_us']:>9.2f}{s['p90_us']:>9.2f}")
        met = res["fixed_point_core"]["median_us"] <= 20.0
        print(f"goal for the core: <= 20 us median: {'met' if met else 'NOT met'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
