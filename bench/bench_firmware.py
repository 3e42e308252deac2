"""Microseconds per control step: the fixed-point core vs the float twin, side by side, in CPython.

Three rows: the fixed-point core (``firmware.core.autopilot.step``), the float twin (``Twin.tick``, SI in),
and ``TwinCore.step`` (the float twin behind the core's interface: integer inputs and outputs in wire units,
what ``autopilot run --core twin`` steps).

    .venv/bin/python bench/bench_firmware.py [--batches 40] [--batch 1000] [--json]

Both controllers are engaged (AUTO, paper bank, point 3, Ts = 0.1 s) and fed the same pre-computed
heading / speed / rudder sequence (a course change in progress plus wave yaw), so every step runs the full
path: input ages, scheduling, setpoint path, PID, supervision, outputs. Each figure is the median over
``batches`` batches of ``batch`` steps (per step), with the 10th and 90th percentiles, in wall-clock time
(``perf_counter``) and in CPU time of this process (``process_time``: on a shared, oversubscribed machine
it leaves out the time the process waited for a core). The two controllers' batches are interleaved so that
load changes hit both alike.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import statistics
import sys
import time

from firmware.core import Inputs, Outputs, State, io, reset
from firmware.core import step as core_step
from firmware.design.config import design_for
from firmware.twin import Twin
from firmware.twin_core import TwinCore


def _inputs(n: int) -> list[tuple[int, int, int]]:
    seq = []
    for k in range(n):
        psi = 1.0 + 0.0005 * k + math.radians(0.5) * math.sin(0.6 * k * 0.1)
        rudder = int(200 * math.sin(0.01 * k))
        seq.append((int(round(psi / 1e-4)) % io.HEADING_FULL, 1530 + (k % 7) - 3, rudder))
    return seq


def bench_core(seq: list[tuple[int, int, int]], batches: int,
               twin_core: bool = False) -> list[tuple[float, float]]:
    d = design_for("paper")
    cfg, st, inp, out = d.config, State(), Inputs(), Outputs()
    reset(cfg, st, 0)
    step = TwinCore(d).step if twin_core else core_step
    inp.heading_fresh = inp.stw_fresh = inp.rudder_fresh = inp.rot_fresh = 1
    inp.heading, inp.stw = seq[0][0], seq[0][1]
    step(cfg, st, inp, out)
    inp.cmd = io.CMD_ENGAGE
    step(cfg, st, inp, out)
    inp.cmd = io.CMD_CHANGE_HEADING
    inp.cmd_arg = 5236
    step(cfg, st, inp, out)
    inp.cmd = 0
    per: list[tuple[float, float]] = []
    for _ in range(batches):
        c0 = time.process_time_ns()
        t0 = time.perf_counter_ns()
        for h, v, r in seq:
            inp.heading = h
            inp.stw = v
            inp.rudder = r
            step(cfg, st, inp, out)
        t1 = time.perf_counter_ns()
        c1 = time.process_time_ns()
        per.append(((t1 - t0) / 1000.0 / len(seq), (c1 - c0) / 1000.0 / len(seq)))
    assert out.mode in (io.MODE_AUTO, io.MODE_TURN)
    return per


def bench_twin(seq: list[tuple[int, int, int]], batches: int) -> list[tuple[float, float]]:
    d = design_for("paper")
    t = Twin(d)
    fseq = [(h * 1e-4, v * 0.01, r * 1e-4) for h, v, r in seq]
    t.tick(fseq[0][0], fseq[0][1], 0.0)
    t.tick(fseq[0][0], fseq[0][1], 0.0, io.CMD_ENGAGE)
    t.tick(fseq[0][0], fseq[0][1], 0.0, io.CMD_CHANGE_HEADING, 5236)
    tick = t.tick
    per: list[tuple[float, float]] = []
    for _ in range(batches):
        c0 = time.process_time_ns()
        t0 = time.perf_counter_ns()
        for h, v, r in fseq:
            tick(h, v, r)
        t1 = time.perf_counter_ns()
        c1 = time.process_time_ns()
        per.append(((t1 - t0) / 1000.0 / len(fseq), (c1 - c0) / 1000.0 / len(fseq)))
    return per


def _summary(pairs: list[tuple[float, float]]) -> dict[str, float]:
    wall = [w for w, _ in pairs]
    cpu = [c for _, c in pairs]
    q = statistics.quantiles(wall, n=10)
    qc = statistics.quantiles(cpu, n=10)
    return {"median_us": statistics.median(wall), "p10_us": q[0], "p90_us": q[-1],
            "cpu_median_us": statistics.median(cpu), "cpu_p10_us": qc[0], "cpu_p90_us": qc[-1]}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--batches", type=int, default=40)
    ap.add_argument("--batch", type=int, default=1000)
    ap.add_argument("--json", action="store_true")
    a = ap.parse_args(argv)
    seq = _inputs(a.batch)
    res = {}
    # interleave so that load changes on a shared machine hit both alike
    core: list[tuple[float, float]] = []
    twin: list[tuple[float, float]] = []
    tcore: list[tuple[float, float]] = []
    for _ in range(4):
        core += bench_core(seq, a.batches // 4 or 1)
        twin += bench_twin(seq, a.batches // 4 or 1)
        tcore += bench_core(seq, a.batches // 4 or 1, twin_core=True)
    res = {"fixed_point_core": _summary(core), "float_twin": _summary(twin), "twin_core": _summary(tcore),
           "python": platform.python_version(), "machine": platform.machine(),
           "steps_per_batch": a.batch, "batches": len(core), "goal_core_median_us": 20.0,
           "load_average": list(os.getloadavg()), "cpus": os.cpu_count()}
    if a.json:
        print(json.dumps(res))
    else:
        la = ", ".join(f"{x:.1f}" for x in res["load_average"])
        print(f"CPython {res['python']} on {res['machine']} ({res['cpus']} cpus, load average {la}): "
              f"{len(core)} batches x {a.batch} steps")
        print(f"{'controller':<20}{'wall median':>12}{'p10':>8}{'p90':>8}"
              f"{'cpu median':>12}{'p10':>8}{'p90':>8}   (us/step)")
        for name in ("fixed_point_core", "float_twin", "twin_core"):
            s = res[name]
            print(f"{name:<20}{s['median_us']:>12.2f}{s['p10_us']:>8.2f}{s['p90_us']:>8.2f}"
                  f"{s['cpu_median_us']:>12.2f}{s['cpu_p10_us']:>8.2f}{s['cpu_p90_us']:>8.2f}")
        print(f"ratio core / twin (wall median): "
              f"{res['fixed_point_core']['median_us'] / res['float_twin']['median_us']:.1f}")
        c = res["fixed_point_core"]
        wall_ok = "met" if c["median_us"] <= 20.0 else "NOT met"
        cpu_ok = "met" if c["cpu_median_us"] <= 20.0 else "NOT met"
        print(f"goal for the core, <= 20 us median: wall clock {wall_ok}, cpu time {cpu_ok}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
