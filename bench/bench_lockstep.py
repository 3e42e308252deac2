"""Lockstep ticks per second of the steering stand, in process and between two processes over Zenoh, and
the NMEA 2000 bus load of the default wiring at real time.

    .venv/bin/python bench/bench_lockstep.py [--ticks 5000] [--zenoh-ticks 3000] [--pairs 3] [--realtime 20]
                                             [--json]
    .venv/bin/python bench/bench_lockstep.py --only inprocess|zenoh|busload
    .venv/bin/python bench/bench_lockstep.py --only paths [--pairs 3]   # issue 17: old path vs new
    .venv/bin/python bench/bench_lockstep.py --only firmware [--pairs 3]   # the Python node vs the C node
    .venv/bin/python bench/bench_lockstep.py --only firmware --baseline main   # main's tree, this one
    .venv/bin/python bench/bench_lockstep.py --only interleaved --baseline main --pairs 10
    .venv/bin/python bench/bench_lockstep.py --only paths --baseline main   # a revision's tree vs this one

1. In process (`Stand`, lockstep, container ship, every frame and sentence encoded and decoded, candump
   and NMEA taps off): the lean in-process bus (`inproc`, default) side by side with python-can's
   `virtual` bus, default wiring (heading and speed as NMEA 0183) and all-NMEA 2000 wiring.
2. Two processes over Zenoh on loopback: this process runs the plant node (the time master), the other
   `autopilot run --clock lockstep`; all-NMEA 2000 wiring (CAN over Zenoh only), and the default wiring
   (NMEA 0183 over UDP with the $PSSTK tick marker). Goal: >= 2000 ticks/s. Each is run `--pairs` times,
   alternating with the baseline, the same nodes with one Zenoh sample per CAN frame (`STAND_ZENOH_BATCH=0`,
   as before a tick's frames left as one sample): median and range of each, so that the comparison does
   not depend on how busy the machine happened to be during one of them. Beside them, in the same run, the
   transport's own lockstep exchange (`bench/bench_zenoh.py`'s one frame each way, python-can over
   ZenohBus, no node), and the CPU time per tick of each side (the plant: this process; the autopilot:
   its /proc/PID/stat, 10 ms resolution).
4. `--only paths` (issue 17): item 2 on the old hot path (`STAND_PURE_PYTHON=1`, `STAND_PLANT_KERNEL=python`
   in both processes) and on the new one (the compiled frame path `bus.native` and the compiled plant
   step), alternating, each run a child process; ticks/s as a share of the transport alone measured in
   the same child.
5. `--only firmware` (issue 17): item 2 (all-NMEA 2000) with the autopilot process as the Python node and
   as the C node (`autopilot run --firmware c`: firmware/c/app on the host board through ctypes), with the
   transport alone, in rounds of the three; each share against the transport of its round. With
   `--baseline REV`: REV's tree and this checkout in alternating rounds (each round a child process of its
   tree measuring the transport alone and the nodes), the transport's ticks/s of every round printed.
6. `--only interleaved` (issue 17): the transport alone and the node pairs (`--nodes`, of `--baseline REV`'s
   tree and of this checkout) in alternating blocks of `--block` ticks, `--pairs` rounds, all alive at
   once: the same load for each (one after the other, runs of a few seconds compare different machines
   here); each share against the transport alone over the same rounds.
3. Bus load: an in-process real-time run (`--realtime` s of wall time) with the candump tap, measured by
   `bus.busload` (exact frame lengths, bit stuffing included) against 250 kbit/s.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import socket
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from bench_util import boot_until_claimed, free_port, proc_cpu  # noqa: E402  (bench/ is first on sys.path)

from bus.busload import NMEA2000_BITRATE, bus_load  # noqa: E402
from stand.rig import Stand, StandConfig  # noqa: E402


def inprocess(ticks: int, can: str, wiring: str) -> dict[str, float]:
    """Wall and CPU ticks/s (one thread: the CPU figure does not depend on what else the machine runs)."""
    s = Stand(StandConfig(plant="container", can=can, wiring=wiring))
    s.run(1.0)
    s.panel.engage()
    s.panel.set_heading(math.radians(20))
    s.run(10.0)
    t0 = time.perf_counter()
    c0 = time.process_time()
    for _ in range(ticks):
        s.tick()
    dt = time.perf_counter() - t0
    dc = time.process_time() - c0
    assert s.counters()["plant"]["missed_ticks"] == 0
    s.close()
    return {"wall": ticks / dt, "cpu": ticks / dc}


def transport_baseline(ticks: int) -> dict[str, float]:
    """The transport alone: bench_zenoh's lockstep exchange (one frame each way) and its round trip."""
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    import bench_zenoh

    try:
        r = bench_zenoh.measure_bus(500, ticks, express=False)
    except bench_zenoh.ChildExited as exc:  # seen twice on this loaded machine: measure once more
        print(f"note: the transport alone measured again ({exc})", file=sys.stderr)
        r = bench_zenoh.measure_bus(500, ticks, express=False)
    return {"ticks_per_s": r["lockstep"]["ticks_per_second"], "rtt_us_median": r["rtt"]["median_us"],
            "rtt_us_p99": r["rtt"]["p99_us"]}


def zenoh_two_process(ticks: int, wiring: str, batch: bool = True, firmware: str = "python",
                      profile: str | None = None) -> dict[str, float]:
    from bus.transports.can_spec import open_can
    from bus.transports.nmea_ports import open_line_port
    from bus.transports.zenoh_bus import BATCH_ENV
    from plant_emulator.node import PlantNode
    from plant_emulator.plant import Plant, PlantConfig

    zport = free_port()
    can_spec = f"zenoh:tcp/127.0.0.1:{zport}"
    nmea_spec = f"udp:127.0.0.1:{free_port(socket.SOCK_DGRAM)}"
    bus = open_can(can_spec, batch=batch)
    port = open_line_port(nmea_spec) if wiring == "n0183" else None
    ap = subprocess.Popen(
        [sys.executable, "-m", "firmware.cli", "run", "--can", can_spec,
         "--nmea", nmea_spec if firmware == "python" else "none", "--firmware", firmware,
         "--heading-from", wiring, "--speed-from", wiring, "--clock", "lockstep", "--bank", "linearized",
         "--idle-timeout", "3",
         "--json"], stdout=subprocess.PIPE, stderr=subprocess.DEVNULL,
        env={**os.environ, BATCH_ENV: "1" if batch else "0"})
    node = PlantNode(Plant(PlantConfig(model="container")), bus, port, heading_from=wiring, speed_from=wiring,
                     marker=wiring == "n0183", answer_timeout=1.0)
    try:
        if not boot_until_claimed(node, None, 60.0):
            raise RuntimeError("the autopilot process did not claim an address")
        for _ in range(200):  # warm-up
            node.lockstep_tick()
        missed0 = node.counters["missed_ticks"]
        rtt = []
        prof = None
        if profile:
            import cProfile

            prof = cProfile.Profile()
            prof.enable()
        c0, ac0 = time.process_time(), proc_cpu(ap.pid)
        t0 = time.perf_counter()
        for _ in range(ticks):
            a = time.perf_counter()
            node.lockstep_tick()
            rtt.append(time.perf_counter() - a)
        dt = time.perf_counter() - t0
        if prof is not None and profile:
            prof.disable()
            prof.dump_stats(profile)
        cpu_plant, cpu_ap = time.process_time() - c0, proc_cpu(ap.pid) - ac0
        missed = node.counters["missed_ticks"] - missed0
    finally:
        ap.terminate()
        try:
            ap.communicate(timeout=15)
        except subprocess.TimeoutExpired:
            ap.kill()
        node.close()
        if port is not None:
            port.close()
        bus.shutdown()
    rtt.sort()
    return {"ticks_per_s": ticks / dt, "tick_us_median": rtt[len(rtt) // 2] * 1e6,
            "tick_us_p99": rtt[int(0.99 * (len(rtt) - 1))] * 1e6, "missed_ticks": missed,
            "cpu_us_per_tick_plant": cpu_plant / ticks * 1e6,
            "cpu_us_per_tick_autopilot": cpu_ap / ticks * 1e6}


def _summary(rs: list[dict[str, float]]) -> dict[str, float]:
    """The medians of several runs (ticks/s also its range), missed ticks summed."""
    out = {k: statistics.median(r[k] for r in rs) for k in rs[0] if k != "missed_ticks"}
    out.update(runs=len(rs), missed_ticks=sum(r["missed_ticks"] for r in rs),
               ticks_per_s_min=min(r["ticks_per_s"] for r in rs),
               ticks_per_s_max=max(r["ticks_per_s"] for r in rs))
    return out


def busload_realtime(seconds: float) -> dict[str, float | int]:
    from bus.logfiles import read_can_log

    with tempfile.TemporaryDirectory() as d:
        s = Stand(StandConfig(plant="container", clock="realtime", run_dir=d))
        s.panel.engage()
        s.panel.set_heading(math.radians(20))
        t0 = s.sim_time
        s.run(seconds)
        t1 = s.sim_time
        s.close()
        msgs = list(read_can_log(os.path.join(d, "candump.log")))
    # the steady part: from the engage on, over the simulated (= wall) time of the run
    msgs = [m for m in msgs if m.timestamp >= msgs[0].timestamp + 1.0 + t0]
    load = bus_load(msgs, NMEA2000_BITRATE, duration=t1 - t0 - 1.0)
    return load.as_dict()


#: the old hot path (issue 17): the pure-Python frame path and the plant's Python objects, in both processes
OLD_PATH = {"STAND_PURE_PYTHON": "1", "STAND_PLANT_KERNEL": "python"}
NEW_PATH = {"STAND_PURE_PYTHON": "0", "STAND_PLANT_KERNEL": "compiled"}


def paths(ticks: int, pairs: int, as_json: bool, baseline: str | None = None) -> int:
    """Issue 17: the two processes over Zenoh on the old hot path and on the new one (compiled frame path and
    plant step), alternating `pairs` times, each run a child process of this script (the path is chosen at
    import), with the transport alone measured in each child beside them. With `baseline` (a revision), the
    old path is that revision's tree as its users run it (its compiled frame path built, `side_by_side`),
    both of its processes, beside this checkout's."""
    ways: list[tuple[str, dict[str, str], Path | None]] = [("old", OLD_PATH, None), ("new", NEW_PATH, None)]
    if baseline is not None:
        sys.path.insert(0, str(Path(__file__).resolve().parent))
        import side_by_side

        tree = side_by_side.checkout(baseline)
        ways = [("old", {**NEW_PATH, "PYTHONPATH": str(tree)}, tree), ("new", NEW_PATH, None)]
    runs: dict[str, list[dict[str, Any]]] = {"old": [], "new": []}
    for _ in range(max(1, pairs)):
        for name, env, tree in ways:
            script = str(tree / "bench" / "bench_lockstep.py") if tree is not None else __file__
            out = subprocess.run(
                [sys.executable, script, "--only", "zenoh", "--pairs", "1", "--batched-only",
                 "--zenoh-ticks", str(ticks), "--json"], cwd=str(tree) if tree is not None else None,
                env={**os.environ, **env}, capture_output=True, text=True, check=True, timeout=1800)
            runs[name].append(json.loads(out.stdout.strip().splitlines()[-1]))
    summary: dict[str, dict[str, dict[str, float]]] = {}
    for name, rs in runs.items():
        for w in ("n2k", "n0183"):
            ticks_s = [r["zenoh_two_process"][f"{w}/batched"]["ticks_per_s"] for r in rs]
            base = [r["zenoh_transport_baseline"]["ticks_per_s"] for r in rs]
            cpu_p = [r["zenoh_two_process"][f"{w}/batched"]["cpu_us_per_tick_plant"] for r in rs]
            cpu_a = [r["zenoh_two_process"][f"{w}/batched"]["cpu_us_per_tick_autopilot"] for r in rs]
            summary.setdefault(name, {})[w] = {
                "ticks_per_s": statistics.median(ticks_s), "min": min(ticks_s), "max": max(ticks_s),
                "transport_ticks_per_s": statistics.median(base),
                "of_transport": statistics.median(t / b for t, b in zip(ticks_s, base, strict=True)),
                "cpu_us_per_tick_plant": statistics.median(cpu_p),
                "cpu_us_per_tick_autopilot": statistics.median(cpu_a)}
    if as_json:
        print(json.dumps({"paths": summary, "runs": len(runs["old"]), "baseline": baseline}))
        return 0
    what = (f"old path = {baseline} (its compiled frame path and plant step)" if baseline is not None else
            "old path (pure frame path + Python plant objects)")
    print(f"issue 17: two processes over Zenoh, {what} against the new (compiled, this checkout), "
          f"{len(runs['old'])} alternating runs each, {ticks} ticks per run, load {os.getloadavg()[0]:.1f}")
    for w in ("n2k", "n0183"):
        for name in ("old", "new"):
            r = summary[name][w]
            print(f"  {w:5s} wiring, {name} path: {r['ticks_per_s']:6.0f} ticks/s median ({r['min']:.0f}-"
                  f"{r['max']:.0f}) = {100 * r['of_transport']:.0f} % of the transport alone "
                  f"({r['transport_ticks_per_s']:.0f} ticks/s in the same runs); CPU per tick: plant "
                  f"{r['cpu_us_per_tick_plant']:.0f} us, autopilot {r['cpu_us_per_tick_autopilot']:.0f} us")
    print("(issue 17 goal: >= 70 % of the transport alone)")
    return 0


def firmwares(ticks: int, pairs: int, as_json: bool, profile: str | None = None,
              nodes: tuple[str, ...] = ("python", "c")) -> int:
    """The autopilot process as the Python node and as the C node (`autopilot run --firmware c`), all-NMEA
    2000 wiring, beside the transport alone: `pairs` rounds of (transport, Python, C), each share taken
    against the transport of its own round."""
    rows: dict[str, list[dict[str, float]]] = {"transport": [], **{fw: [] for fw in nodes}}
    for k in range(max(1, pairs)):
        rows["transport"].append(transport_baseline(ticks))
        for fw in nodes:
            prof = f"{profile}.{fw}.{k}" if profile else None
            rows[fw].append(zenoh_two_process(ticks, "n2k", True, fw, prof))
    base = [r["ticks_per_s"] for r in rows["transport"]]
    summary: dict[str, dict[str, float]] = {
        "transport": {"ticks_per_s": statistics.median(base), "min": min(base), "max": max(base)}}
    for fw in nodes:
        t = [r["ticks_per_s"] for r in rows[fw]]
        summary[fw] = {
            "ticks_per_s": statistics.median(t), "min": min(t), "max": max(t),
            "of_transport": statistics.median(a / b for a, b in zip(t, base, strict=True)),
            "cpu_us_per_tick_plant": statistics.median(r["cpu_us_per_tick_plant"] for r in rows[fw]),
            "cpu_us_per_tick_autopilot": statistics.median(r["cpu_us_per_tick_autopilot"] for r in rows[fw]),
            "tick_us_median": statistics.median(r["tick_us_median"] for r in rows[fw]),
            "missed_ticks": sum(r["missed_ticks"] for r in rows[fw])}
    if as_json:
        print(json.dumps({"firmware": summary, "rounds": max(1, pairs), "ticks": ticks,
                          "loadavg_1min": os.getloadavg()[0]}))
        return 0
    tr = summary["transport"]
    print(f"two processes over Zenoh, all-NMEA 2000, {max(1, pairs)} rounds of {ticks} ticks (the transport "
          f"alone, the Python node, the C node in each round); load average {os.getloadavg()[0]:.1f}")
    print(f"  the transport alone: {tr['ticks_per_s']:6.0f} ticks/s median ({tr['min']:.0f}-{tr['max']:.0f})")
    for fw, label in (("python", "autopilot = Python node"), ("c", "autopilot = C node (--firmware c)")):
        if fw not in summary:
            continue
        r = summary[fw]
        print(f"  {label:34s}: {r['ticks_per_s']:6.0f} ticks/s median ({r['min']:.0f}-{r['max']:.0f}) = "
              f"{100 * r['of_transport']:.0f} % of the transport alone; tick median "
              f"{r['tick_us_median']:.0f} us; "
              f"CPU per tick: plant {r['cpu_us_per_tick_plant']:.0f} us, autopilot "
              f"{r['cpu_us_per_tick_autopilot']:.0f} us; missed {r['missed_ticks']:.0f}")
    print("(issue 17 goal: >= 70 % of the transport alone)")
    return 0


def firmwares_beside(baseline: str, ticks: int, pairs: int, as_json: bool,
                     nodes: tuple[str, ...] = ("python", "c")) -> int:
    """`--only firmware` on a baseline revision's tree (its compiled frame path built: `side_by_side`) and
    on this checkout, alternating round by round, each round a child process of its tree that measures the
    transport alone and then the nodes (both of its processes that tree's code); every share is taken
    against the transport of its own round, and the transport's ticks/s of each round are printed."""
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    import side_by_side

    tree = side_by_side.checkout(baseline)
    ways: list[tuple[str, Path | None]] = [(baseline, tree), ("this", None)]
    rounds: list[dict[str, Any]] = []
    for k in range(max(1, pairs)):
        for name, way in ways:
            root = way if way is not None else Path(__file__).resolve().parents[1]
            env = {**os.environ, **NEW_PATH}
            if way is not None:
                env["PYTHONPATH"] = str(way)
            args = [sys.executable, str(root / "bench" / "bench_lockstep.py"), "--only", "firmware",
                    "--pairs", "1", "--zenoh-ticks", str(ticks), "--json"]
            if way is None:
                args += ["--nodes", ",".join(nodes)]
            for attempt in (1, 2):  # a round of the baseline's bench can hang on an echo child that died
                try:
                    out = subprocess.run(args, cwd=str(root), env=env, capture_output=True, text=True,
                                         check=True, timeout=120 + ticks * 0.2)
                    break
                except subprocess.TimeoutExpired:
                    print(f"note: round {k + 1} of {name} timed out (attempt {attempt})", file=sys.stderr)
                    if attempt == 2:
                        raise
            got = json.loads(out.stdout.strip().splitlines()[-1])["firmware"]
            row: dict[str, Any] = {"round": k + 1, "way": name, "load": os.getloadavg()[0],
                                   "transport": got["transport"]["ticks_per_s"]}
            for fw in nodes:
                r = got[fw]
                row[fw] = {key: r[key] for key in ("ticks_per_s", "of_transport", "cpu_us_per_tick_plant",
                                                   "cpu_us_per_tick_autopilot", "tick_us_median",
                                                   "missed_ticks")}
            rounds.append(row)
            if not as_json:
                parts = "; ".join(
                    f"{fw} node {row[fw]['ticks_per_s']:.0f} ticks/s = {100 * row[fw]['of_transport']:.0f} % "
                    f"(CPU per tick plant {row[fw]['cpu_us_per_tick_plant']:.0f} us, autopilot "
                    f"{row[fw]['cpu_us_per_tick_autopilot']:.0f} us)" for fw in nodes)
                print(f"round {k + 1} {name:>8s} (load {row['load']:.1f}): the transport alone "
                      f"{row['transport']:.0f} ticks/s; {parts}", flush=True)
    summary: dict[str, dict[str, Any]] = {}
    for name, _ in ways:
        rs = [r for r in rounds if r["way"] == name]
        summary[name] = {"transport": statistics.median(r["transport"] for r in rs)}
        for fw in nodes:
            summary[name][fw] = {key: statistics.median(r[fw][key] for r in rs)
                                 for key in ("ticks_per_s", "of_transport", "cpu_us_per_tick_plant",
                                             "cpu_us_per_tick_autopilot")}
            summary[name][fw]["of_transport_min"] = min(r[fw]["of_transport"] for r in rs)
            summary[name][fw]["of_transport_max"] = max(r[fw]["of_transport"] for r in rs)
    if as_json:
        print(json.dumps({"firmware_beside": summary, "rounds": rounds, "baseline": baseline,
                          "ticks": ticks}))
        return 0
    print(f"medians of {max(1, pairs)} alternating rounds of {ticks} ticks, {baseline} against this "
          "checkout:")
    for name, _ in ways:
        r = summary[name]
        parts = "; ".join(
            f"{fw} node {r[fw]['ticks_per_s']:.0f} ticks/s = {100 * r[fw]['of_transport']:.0f} % "
            f"({100 * r[fw]['of_transport_min']:.0f}-{100 * r[fw]['of_transport_max']:.0f} %), CPU per tick "
            f"plant {r[fw]['cpu_us_per_tick_plant']:.0f} us, "
            f"autopilot {r[fw]['cpu_us_per_tick_autopilot']:.0f} us"
            for fw in nodes)
        print(f"  {name:>8s}: the transport alone {r['transport']:.0f} ticks/s; {parts}")
    print("(issue 17 goal: >= 70 % of the transport alone)")
    return 0


def interleaved(baseline: str | None, block: int, rounds: int, as_json: bool,
                nodes: tuple[str, ...] = ("c",)) -> int:
    """The transport alone and the node pairs in alternating blocks of `block` ticks, `rounds` times, all
    of them alive at once (this machine's load moves by a factor of two within seconds: runs one after the
    other compare different machines). The transport alone is `bench_zenoh`'s lockstep exchange (one frame
    each way, python-can over ZenohBus, a child process echoing), here, in this process; each node pair is a
    child `bench/lockstep_blocks.py` (the plant node) with its `autopilot run`, importing the code under test
    from its tree: `baseline`'s (`side_by_side`, its compiled frame path built) and this checkout's."""
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    import bench_zenoh
    import can

    from bus.transports.zenoh_bus import ZenohBus

    here = Path(__file__).resolve().parents[1]
    trees: list[tuple[str, Path]] = []
    if baseline is not None:
        import side_by_side

        trees.append((baseline, side_by_side.checkout(baseline)))
    trees.append(("this", here))
    kids: dict[str, subprocess.Popen[str]] = {}
    wall: dict[str, float] = {"transport": 0.0}
    cpu_p: dict[str, float] = {}
    cpu_a: dict[str, float] = {}
    missed: dict[str, int] = {}
    per_round: list[dict[str, float]] = []
    tbus: ZenohBus | None = None
    echo: subprocess.Popen[str] | None = None
    try:
        for name, tree in trees:
            for fw in nodes:
                key = f"{name}/{fw}"
                kid = subprocess.Popen(
                    [sys.executable, str(here / "bench" / "lockstep_blocks.py"), "--firmware", fw],
                    cwd=str(tree), env={**os.environ, **NEW_PATH, "PYTHONPATH": str(tree)}, text=True,
                    stdin=subprocess.PIPE, stdout=subprocess.PIPE)
                assert kid.stdout is not None
                line = kid.stdout.readline().strip()
                if line != "ready":
                    raise RuntimeError(f"{key}: the plant node's child did not start ({line!r})")
                kids[key] = kid
                wall[key], cpu_p[key], cpu_a[key], missed[key] = 0.0, 0.0, 0.0, 0
        # the echo child after the node pairs have booted (it stops after 10 s without a frame)
        ep = f"tcp/127.0.0.1:{bench_zenoh.free_port()}"
        tbus = ZenohBus(bench_zenoh.CHANNEL, listen=ep)
        echo = bench_zenoh.spawn("--role", "bus", "--endpoint", ep)
        if not tbus.wait_for_receivers(10.0):
            raise RuntimeError("the transport's echo child never subscribed")
        k = 0
        for r in range(max(1, rounds)):
            row: dict[str, float] = {"round": r + 1, "load": os.getloadavg()[0]}
            t0 = time.perf_counter()
            for _ in range(block):
                tick = k.to_bytes(4, "little")
                k += 1
                tbus.send(can.Message(arbitration_id=bench_zenoh.SYSTIME_ID, data=tick + b"\xff\xff\xff\x00"))
                m = tbus.recv(bench_zenoh.RECV_TIMEOUT)
                while m is not None and bytes(m.data[:4]) != tick:  # a late echo of an earlier tick
                    m = tbus.recv(bench_zenoh.RECV_TIMEOUT)
                if m is None:
                    raise RuntimeError("the transport's echo child did not answer")
            dt = time.perf_counter() - t0
            wall["transport"] += dt
            row["transport"] = block / dt
            order = list(kids.items())
            if r % 2:  # every other round the other way round: no pair always runs right after another
                order.reverse()
            for key, kid in order:
                assert kid.stdin is not None and kid.stdout is not None
                kid.stdin.write(f"{block}\n")
                kid.stdin.flush()
                got = json.loads(kid.stdout.readline())
                wall[key] += got["wall_s"]
                cpu_p[key] += got["cpu_plant_s"]
                cpu_a[key] += got["cpu_autopilot_s"]
                missed[key] += got["missed"]
                row[key] = block / got["wall_s"]
            per_round.append(row)
            if not as_json:
                parts = "; ".join(f"{key} {row[key]:.0f} = {100 * row[key] / row['transport']:.0f} %"
                                  for key in kids)
                print(f"round {r + 1:2d} (load {row['load']:.1f}): the transport alone "
                      f"{row['transport']:.0f} ticks/s; {parts}", flush=True)
        tbus.send(can.Message(arbitration_id=bench_zenoh.STOP_ID, data=b""))
    finally:
        for kid in kids.values():
            try:
                if kid.stdin is not None:
                    kid.stdin.write("quit\n")
                    kid.stdin.flush()
                kid.wait(timeout=20)
            except (OSError, subprocess.TimeoutExpired):
                kid.kill()
        if echo is not None:
            bench_zenoh.finish(echo)
        if tbus is not None:
            tbus.shutdown()
    n = block * max(1, rounds)
    tr = n / wall["transport"]
    summary: dict[str, dict[str, float]] = {"transport": {"ticks_per_s": tr}}
    for key in kids:
        t = n / wall[key]
        shares = [row[key] / row["transport"] for row in per_round]
        summary[key] = {"ticks_per_s": t, "of_transport": t / tr, "of_transport_round_median":
                        statistics.median(shares), "of_transport_min": min(shares),
                        "of_transport_max": max(shares), "cpu_us_per_tick_plant": cpu_p[key] / n * 1e6,
                        "cpu_us_per_tick_autopilot": cpu_a[key] / n * 1e6, "missed_ticks": missed[key]}
    if as_json:
        print(json.dumps({"interleaved": summary, "rounds": per_round, "block": block,
                          "baseline": baseline}))
        return 0
    print(f"all {max(1, rounds)} rounds of {block} ticks each (every kind in every round, one after the "
          f"other), all-NMEA 2000: the transport alone {tr:.0f} ticks/s")
    for key in kids:
        r = summary[key]
        print(f"  {key:>16s}: {r['ticks_per_s']:6.0f} ticks/s = {100 * r['of_transport']:.0f} % of the "
              f"transport alone (rounds {100 * r['of_transport_min']:.0f}-{100 * r['of_transport_max']:.0f} "
              f"%, median {100 * r['of_transport_round_median']:.0f} %); CPU per tick plant "
              f"{r['cpu_us_per_tick_plant']:.0f} us, autopilot {r['cpu_us_per_tick_autopilot']:.0f} us; "
              f"missed {r['missed_ticks']:.0f}")
    print("(issue 17 goal: >= 70 % of the transport alone)")
    return 0


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--ticks", type=int, default=5000)
    ap.add_argument("--zenoh-ticks", type=int, default=3000)
    ap.add_argument("--pairs", type=int, default=3, help="two-process runs of each kind, alternating")
    ap.add_argument("--realtime", type=float, default=20.0)
    ap.add_argument("--block", type=int, default=250, help="with --only interleaved: ticks per block")
    ap.add_argument("--only", choices=("inprocess", "zenoh", "busload", "paths", "firmware", "interleaved"),
                    help="firmware: the autopilot process as the Python node and as the C node (`autopilot "
                         "run --firmware c`), all-NMEA 2000, beside the transport alone, --pairs rounds")
    ap.add_argument("--profile", metavar="PREFIX", help=argparse.SUPPRESS)  # cProfile of the plant side
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--baseline", metavar="REV",
                    help="with --only paths: the old path is this revision's tree; with --only firmware: "
                         "this revision's tree and this checkout in alternating rounds")
    ap.add_argument("--nodes", default="python,c",
                    help="with --only firmware: the autopilot processes to run (python,c; default both)")
    ap.add_argument("--batched-only", action="store_true", help=argparse.SUPPRESS)  # a child of --only paths
    a = ap.parse_args()
    res: dict[str, object] = {"cpus": os.cpu_count(), "loadavg_1min": os.getloadavg()[0]}
    if a.only == "paths":
        return paths(a.zenoh_ticks, a.pairs, a.json, a.baseline)
    if a.only in ("firmware", "interleaved"):
        nodes = tuple(n for n in a.nodes.split(",") if n)
        if not nodes or any(n not in ("python", "c") for n in nodes):
            ap.error("--nodes: python, c or python,c")
        if a.only == "interleaved":
            if a.block < 10:
                ap.error("--block >= 10")
            return interleaved(a.baseline, a.block, a.pairs, a.json, nodes)
        if a.baseline is not None:
            return firmwares_beside(a.baseline, a.zenoh_ticks, a.pairs, a.json, nodes)
        return firmwares(a.zenoh_ticks, a.pairs, a.json, a.profile, nodes)
    if a.only in (None, "inprocess"):
        rows = {}
        for can, wiring in (("inproc", "n0183"), ("virtual", "n0183"), ("inproc", "n2k"), ("virtual", "n2k")):
            r = rows[f"{can}/{wiring}"] = inprocess(a.ticks, can, wiring)
            if not a.json:
                print(f"in process, {can:7s} bus, {wiring:5s} wiring: {r['wall']:6.0f} ticks/s wall, "
                      f"{r['cpu']:6.0f} ticks/s of CPU ({1e6 / r['cpu']:.0f} us CPU per tick)")
        res["inprocess_ticks_per_s"] = rows
        crossing = 56 * 3600 * 10
        res["crossing_estimate_s"] = crossing / rows["inproc/n0183"]["cpu"]
        if not a.json:
            est = res["crossing_estimate_s"]
            print(f"  -> a 56 h crossing at 10 Hz ({crossing} ticks) would take {est:.0f} s of CPU")
    if a.only in (None, "zenoh"):
        base = transport_baseline(a.zenoh_ticks)
        res["zenoh_transport_baseline"] = base
        runs: dict[str, list[dict[str, float]]] = {}
        for _ in range(max(1, a.pairs)):
            for w in ("n2k", "n0183"):
                for batch in ((True,) if a.batched_only else (True, False)):
                    runs.setdefault(f"{w}/{'batched' if batch else 'per-frame'}", []).append(
                        zenoh_two_process(a.zenoh_ticks, w, batch))
        z = {k: _summary(v) for k, v in runs.items()}
        res["zenoh_two_process"] = z
        res["loadavg_1min_after"] = os.getloadavg()[0]
        if not a.json:
            print(f"baseline, the transport alone (one frame each way, no node): "
                  f"{base['ticks_per_s']:7.0f} ticks/s, round trip median {base['rtt_us_median']:.0f} us, "
                  f"p99 {base['rtt_us_p99']:.0f} us")
            for k, r in z.items():
                print(f"two processes over Zenoh, {k:17s}: {r['ticks_per_s']:6.0f} ticks/s median of "
                      f"{r['runs']} ({r['ticks_per_s_min']:.0f}-{r['ticks_per_s_max']:.0f}), "
                      f"tick median {r['tick_us_median']:.0f} us, p99 {r['tick_us_p99']:.0f} us, "
                      f"missed {r['missed_ticks']}, CPU per tick: plant {r['cpu_us_per_tick_plant']:.0f} us, "
                      f"autopilot {r['cpu_us_per_tick_autopilot']:.0f} us")
            print("(goal >= 2000 ticks/s; per-frame = the baseline: one Zenoh sample per CAN frame)")
            print(f"load average (1 min) before / after: {res['loadavg_1min']:.2f} / "
                  f"{res['loadavg_1min_after']:.2f}")
    if a.only in (None, "busload"):
        bl = busload_realtime(a.realtime)
        res["busload_default_wiring"] = bl
        if not a.json:
            print(f"bus load, default wiring, real time ({a.realtime:.0f} s): "
                  f"{bl['frames_per_second']:.1f} frames/s, {bl['bits_per_second']:.0f} bit/s incl. stuffing "
                  f"= {bl['load_percent']:.2f} % of 250 kbit/s")
    if a.json:
        print(json.dumps(res))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
