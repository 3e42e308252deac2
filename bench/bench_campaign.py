#!/usr/bin/env python3
"""The campaign engine's goals (issue 18), measured side by side in one run of this script:

* smoke: the shipped `smoke` campaign on a local cluster of 1 worker and of 2 workers (wall time from the
  first task to the last row, and the whole command with the engine's start); goal: 2 workers >= 1.8 times
  faster on this 2-core machine.
* overhead: N tiny runs (a few seconds of sim time) one by one in this process, then the same runs as tasks
  on a 1-worker local cluster: the overhead per run on the engine is the difference per run; goal <= 0.5 s.
* legs: `stand crossing --quick` with `--legs serial` (one voyage) and `--legs parallel` (each leg its own
  voyage from its port, side by side on the engine's local workers): the whole command's wall time.
* stress: a campaign of at least 200 short runs (`seaways` cut to --stress-duration s) on a cluster of real
  processes (`dask scheduler` + 2 `dask worker`, stand/campaign/procs.py) while a worker is killed
  (SIGKILL) every --kill-every s and a new one started: no run lost, none done twice (rows in the journal
  per run), the retries counted from the scheduler's event log.

    .venv/bin/python bench/bench_campaign.py [--only smoke,overhead,stress,legs] [--out runs/bench-campaign]
                                             [--tiny 20] [--stress-duration 60] [--kill-every 8]
                                             [--legs-scale 0.02] [--json]
"""

from __future__ import annotations

import argparse
import json
import random
import shutil
import sys
import threading
import time
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from stand import drive  # noqa: E402
from stand.campaign import engine as E  # noqa: E402
from stand.campaign import spec as C  # noqa: E402
from stand.campaign.procs import ProcessCluster  # noqa: E402


def fresh(p: Path) -> Path:
    shutil.rmtree(p, ignore_errors=True)
    p.mkdir(parents=True)
    return p


def bench_smoke(out: Path) -> dict[str, Any]:
    camp = C.load(C.resolve("smoke"))
    res: dict[str, Any] = {"runs": len(camp.runs)}
    for n in (1, 2):
        t0 = time.perf_counter()
        r = E.run_campaign(camp, fresh(out / f"smoke-{n}"), workers=n)
        total = time.perf_counter() - t0
        assert r.failed == 0 and r.ran == len(camp.runs), r
        res[f"workers_{n}"] = {"wall_time_s": round(r.wall_time_s, 2), "command_s": round(total, 2),
                               "engine_start_s": round(r.engine_start_s, 2)}
    res["speedup"] = round(res["workers_1"]["wall_time_s"] / res["workers_2"]["wall_time_s"], 2)
    res["speedup_command"] = round(res["workers_1"]["command_s"] / res["workers_2"]["command_s"], 2)
    return res


def bench_overhead(out: Path, n: int) -> dict[str, Any]:
    seeds = list(range(1, n + 1))
    text = f'name = "tiny"\nscenarios = ["steps-1"]\nduration_s = 5\n[matrix]\nseed = {seeds}\n'
    camp = C.loads(text, str(out / "tiny.toml"))
    # one by one, in this process (warm: one run first)
    drive.run(camp.runs[0].scenario, fresh(out / "warm"), drive.RunSetup(progress=False, plots=False))
    t0 = time.perf_counter()
    for r in camp.runs:
        drive.run(r.scenario, out / "single" / r.id, drive.RunSetup(progress=False, plots=False))
    single = time.perf_counter() - t0
    res = E.run_campaign(camp, fresh(out / "tiny-engine"), workers=1)
    assert res.failed == 0 and res.ran == n
    return {"runs": n, "one_by_one_s": round(single, 2), "engine_s": round(res.wall_time_s, 2),
            "per_run_one_by_one_s": round(single / n, 3), "per_run_engine_s": round(res.wall_time_s / n, 3),
            "overhead_per_run_s": round((res.wall_time_s - single) / n, 3)}


def bench_stress(out: Path, duration: float, kill_every: float) -> dict[str, Any]:
    camp = C.load(C.resolve("seaways"), duration)
    assert len(camp.runs) >= 200
    folder = fresh(out / "stress")
    kills = 0
    stop = threading.Event()
    with ProcessCluster(folder / "dask", workers=2) as cl:
        from distributed import Client

        with Client(cl.address, timeout="60s") as c:
            c.wait_for_workers(2, timeout=120)
        rng = random.Random(1)

        def killer() -> None:
            nonlocal kills
            while not stop.wait(kill_every):
                name = rng.choice(sorted(cl.workers))
                cl.kill_worker(name)
                kills += 1
                cl.start_worker()

        t = threading.Thread(target=killer, daemon=True)
        t.start()
        try:
            res = E.run_campaign(camp, folder / "camp", scheduler=cl.address, workers=2)
        finally:
            stop.set()
            t.join(timeout=60)
    lines = [json.loads(x) for x in (folder / "camp" / E.JOURNAL).read_text().splitlines()]
    ids = [x["id"] for x in lines]
    wanted = {r.id for r in camp.runs}
    return {"runs": len(camp.runs), "duration_s": duration, "kills": kills, "rows": len(lines),
            "lost": len(wanted - set(ids)), "done_twice": len(ids) - len(set(ids)), "failed": res.failed,
            "retried": res.retried, "starts": res.starts, "wall_time_s": round(res.wall_time_s, 1)}


def bench_legs(out: Path, scale: str) -> dict[str, Any]:
    """`stand crossing --duration-scale SCALE` with --legs serial, then parallel: the whole command's wall
    time (start-up, engine, merge and plots included) and the voyage's figures of each."""
    import subprocess

    res: dict[str, Any] = {"scale": scale}
    for mode in ("serial", "parallel"):
        folder = fresh(out / f"crossing-{mode}")
        t0 = time.perf_counter()
        argv = ["crossing", "--duration-scale", scale, "--legs", mode, "--out", str(folder), "--json",
                "--no-progress"]
        p = subprocess.run([sys.executable, "-m", "stand.cli", *argv], capture_output=True, text=True,
                           check=True)
        wall = time.perf_counter() - t0
        m = json.loads(p.stdout)
        res[mode] = {"command_s": round(wall, 1), "run_wall_s": m["wall_time_s"], "sim_h":
                     round(m["sim_time_s"] / 3600, 2), "heading_rms_deg": m["heading_rms_deg"],
                     "max_overshoot_deg": m["max_overshoot_deg"],
                     "legs_km": [lg["distance_km"] for lg in m["legs"]]}
    res["speedup"] = round(res["serial"]["command_s"] / res["parallel"]["command_s"], 2)
    return res


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--only", default="smoke,overhead,stress,legs")
    ap.add_argument("--legs-scale", default="0.02", help="the crossing's --duration-scale (0.02: --quick)")
    ap.add_argument("--out", type=Path, default=Path("runs/bench-campaign"))
    ap.add_argument("--tiny", type=int, default=20, help="runs of the overhead measurement")
    ap.add_argument("--stress-duration", type=float, default=60.0, help="sim time of each stress run, s")
    ap.add_argument("--kill-every", type=float, default=8.0, help="kill a worker every S s of the stress run")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    only = set(args.only.split(","))
    out = args.out.resolve()
    out.mkdir(parents=True, exist_ok=True)
    res: dict[str, Any] = {}
    if "smoke" in only:
        res["smoke"] = bench_smoke(out)
        s = res["smoke"]
        print(f"smoke ({s['runs']} runs): 1 worker {s['workers_1']['wall_time_s']} s, 2 workers "
              f"{s['workers_2']['wall_time_s']} s: x{s['speedup']} (goal >= 1.8); with the engine's start "
              f"{s['workers_1']['command_s']} s / {s['workers_2']['command_s']} s: x{s['speedup_command']}",
              flush=True)
    if "overhead" in only:
        res["overhead"] = o = bench_overhead(out, args.tiny)
        print(f"overhead ({o['runs']} tiny runs): one by one {o['per_run_one_by_one_s']} s/run, on the "
              f"engine (1 worker) {o['per_run_engine_s']} s/run: {o['overhead_per_run_s']} s per run "
              "(goal <= 0.5)",
              flush=True)
    if "stress" in only:
        res["stress"] = st = bench_stress(out, args.stress_duration, args.kill_every)
        print(f"stress ({st['runs']} runs of {st['duration_s']:g} s, {st['kills']} workers killed and "
              f"restarted): {st['lost']} lost, {st['done_twice']} done twice, {st['failed']} failed, "
              f"{st['retried']} retried ({st['starts']} starts) in {st['wall_time_s']} s", flush=True)
    if "legs" in only:
        res["legs"] = lg = bench_legs(out, args.legs_scale)
        for mode in ("serial", "parallel"):
            x = lg[mode]
            print(f"crossing x{lg['scale']} --legs {mode}: {x['command_s']} s (the run {x['run_wall_s']} s), "
                  f"sim {x['sim_h']} h, heading RMS {x['heading_rms_deg']} deg, largest overshoot "
                  f"{x['max_overshoot_deg']} deg, legs {x['legs_km']} km", flush=True)
        print(f"  parallel / serial: x{lg['speedup']}", flush=True)
    if args.json:
        print(json.dumps(res))
    ok = True
    if "stress" in res:
        ok = res["stress"]["lost"] == 0 and res["stress"]["done_twice"] == 0 and res["stress"]["failed"] == 0
    return 0 if ok else 1


if __name__ == "__main__":
    raise SystemExit(main())
