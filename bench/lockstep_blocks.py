"""A plant node over Zenoh beside its autopilot process, run in blocks of lockstep ticks on command: the
child of `bench_lockstep.py --only interleaved` (issue 17), so that the transport alone and the two node
processes of several trees run in alternating blocks of a few hundred ticks under the same load.

    PYTHONPATH=TREE python bench/lockstep_blocks.py --firmware c|python

The code under test (bus, plant_emulator, firmware) is imported from `PYTHONPATH` (a baseline revision's
tree, or this checkout): this file adds nothing to `sys.path`. It prints `ready` once the autopilot process
has claimed its address and 200 ticks have warmed up; then each line `N` on stdin runs N lockstep ticks and
prints one JSON object (`wall_s`, `cpu_plant_s`, `cpu_autopilot_s`, `missed`); `quit` (or EOF) ends it.
All-NMEA 2000 wiring, container ship, calm sea, as `bench_lockstep.py --only firmware`.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time

from bench_util import boot_until_claimed, free_port, proc_cpu  # bench/ is first on sys.path


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--firmware", choices=("python", "c"), default="c")
    a = ap.parse_args()
    from bus.transports.can_spec import open_can
    from plant_emulator.node import PlantNode
    from plant_emulator.plant import Plant, PlantConfig

    spec = f"zenoh:tcp/127.0.0.1:{free_port()}"
    bus = open_can(spec, batch=True)
    proc = subprocess.Popen(
        [sys.executable, "-m", "firmware.cli", "run", "--can", spec, "--nmea", "none",
         "--firmware", a.firmware, "--heading-from", "n2k", "--speed-from", "n2k", "--clock", "lockstep",
         "--bank", "linearized", "--idle-timeout", "900", "--json"],
        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    node = PlantNode(Plant(PlantConfig(model="container")), bus, None, heading_from="n2k", speed_from="n2k",
                     answer_timeout=1.0)
    try:
        if not boot_until_claimed(node, proc, 120.0):
            print("no autopilot", flush=True)
            return 1
        for _ in range(200):
            node.lockstep_tick()
        print("ready", flush=True)
        for line in sys.stdin:
            cmd = line.strip()
            if cmd in ("", "quit"):
                break
            n = int(cmd)
            missed0 = node.counters["missed_ticks"]
            c0, ac0 = time.process_time(), proc_cpu(proc.pid)
            t0 = time.perf_counter()
            for _ in range(n):
                node.lockstep_tick()
            wall = time.perf_counter() - t0
            print(json.dumps({"wall_s": wall, "cpu_plant_s": time.process_time() - c0,
                              "cpu_autopilot_s": proc_cpu(proc.pid) - ac0,
                              "missed": node.counters["missed_ticks"] - missed0}), flush=True)
    finally:
        proc.terminate()
        try:
            proc.wait(timeout=15)
        except subprocess.TimeoutExpired:
            proc.kill()
        node.close()
        bus.shutdown()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
