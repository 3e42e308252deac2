"""Where the plant node's tick goes (issue 17): a per-stage timer and cProfile, in lockstep over Zenoh (the
plant process of `ship-plant run` beside an `autopilot run` process) and in the embedded stand.

    .venv/bin/python bench/profile_plant_tick.py                       # both, 3000 ticks each
    .venv/bin/python bench/profile_plant_tick.py --only zenoh --wiring n0183 --ticks 5000
    .venv/bin/python bench/profile_plant_tick.py --only embedded --cprofile 30
    STAND_PURE_PYTHON=1 .venv/bin/python bench/profile_plant_tick.py --cprofile 30   # the pure path's split

The per-stage timer runs the node's own tick (`PlantNode.publish`, `wait_answer`, `advance`) cut into its
stages, each one timed by this thread's CPU clock (`time.thread_time_ns`: Zenoh's threads and other
processes are not counted; the machine is shared): the answer wait and the autopilot's work are apart from
the plant's own work. Stages: the answer already waiting (`dispatch` before the tick), the sensors'
readings (`Plant.sensor_readings`), each device's frames and sentences (`_pub_gyro`, ...: the NMEA 2000
encoding, fast packet, python-can `Message`, the bus's send, the NMEA 0183 formatting), System Time and
the marker, the held frames' flush (one Zenoh put), the answer (receiving and decoding the autopilot's
frames; `wait_answer`'s CPU), the plant step (`advance`). The compiled build (`bus.native`) cannot be
looked into by cProfile: run it with `STAND_PURE_PYTHON=1` for the split inside the stages.
"""

from __future__ import annotations

import argparse
import cProfile
import io
import os
import pstats
import socket
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from bench_util import boot_until_claimed, free_port  # noqa: E402  (bench/ is first on sys.path)

_ns = time.thread_time_ns


def _timer_cost(n: int = 20000) -> float:
    """What an empty stage measures (ns): the clock's own cost (a system call here, about 3 us in this
    VM), subtracted from every stage."""
    best = float("inf")
    for _ in range(3):
        acc = 0
        for _ in range(n):
            t = _ns()
            acc += _ns() - t
        best = min(best, acc / n)
    return best


class Stages:
    """CPU ns per stage, summed over the ticks, less the clock's own cost per measurement."""

    def __init__(self) -> None:
        self.ns: dict[str, int] = {}
        self.calls: dict[str, int] = {}
        self.ticks = 0
        self.overhead = _timer_cost()

    def add(self, name: str, ns: int) -> None:
        self.ns[name] = self.ns.get(name, 0) + ns
        self.calls[name] = self.calls.get(name, 0) + 1

    def table(self, title: str) -> str:
        net = {k: max(0.0, v - self.calls[k] * self.overhead) for k, v in self.ns.items()}
        total = sum(net.values())
        lines = [f"{title}: CPU of this thread per tick, {self.ticks} ticks "
                 f"({total / max(1, self.ticks) / 1e3:.1f} us in all; the clock's own "
                 f"{self.overhead / 1e3:.2f} us per stage taken off)"]
        for name, ns in sorted(net.items(), key=lambda kv: -kv[1]):
            per = ns / max(1, self.ticks) / 1e3
            lines.append(f"  {name:34s} {per:8.2f} us  {100 * ns / max(1, total):5.1f} %")
        return "\n".join(lines)


def staged_publish(node: Any, st: Stages) -> None:
    """`PlantNode.publish`, stage by stage (the same calls in the same order)."""
    t = _ns()
    if node.lockstep and node.answer_timeout > 0.0:
        node.dispatch(0.0)
        node.answered = False
    t1 = _ns()
    st.add("dispatch before the tick", t1 - t)
    hold = node._hold
    if node._write_lines is not None:
        node._said = []
    if hold is not None:
        hold()
    t = _ns()
    readings = node.plant.sensor_readings()
    t1 = _ns()
    st.add("sensor readings", t1 - t)
    pub = node._pub
    for r in readings:
        t = _ns()
        pub[r.kind](r.values)
        st.add(f"publish {r.kind}", _ns() - t)
    t = _ns()
    node._send_time()
    t1 = _ns()
    st.add("System Time + marker", t1 - t)
    if hold is not None:
        node._flush()
    node._send_said()
    node._said = None
    st.add("flush (CAN held frames, NMEA lines)", _ns() - t1)


def staged_lockstep_tick(node: Any, st: Stages) -> None:
    staged_publish(node, st)
    t = _ns()
    node.wait_answer(node.answer_timeout)
    t1 = _ns()
    st.add("answer: receive + decode", t1 - t)
    node.advance()
    st.add("advance (plant step)", _ns() - t1)
    st.ticks += 1


def zenoh(ticks: int, wiring: str, prof: int, sea: int, firmware: str = "python") -> None:
    """The plant node of `ship-plant run` over Zenoh beside an autopilot process (bench_lockstep's pair)."""
    from bus.transports.can_spec import open_can
    from bus.transports.nmea_ports import open_line_port
    from plant_emulator.node import PlantNode
    from plant_emulator.plant import Plant, PlantConfig

    can_spec = f"zenoh:tcp/127.0.0.1:{free_port()}"
    nmea_spec = f"udp:127.0.0.1:{free_port(socket.SOCK_DGRAM)}"
    bus = open_can(can_spec, batch=True)
    port = open_line_port(nmea_spec) if wiring == "n0183" else None
    ap = subprocess.Popen(
        [sys.executable, "-m", "firmware.cli", "run", "--can", can_spec,
         "--nmea", nmea_spec if firmware == "python" else "none", "--firmware", firmware,
         "--heading-from", wiring, "--speed-from", wiring, "--clock", "lockstep", "--bank", "linearized",
         "--idle-timeout", "3", "--json"], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    node = PlantNode(Plant(PlantConfig(model="container", sea=sea, current_drift=0.5 if sea else 0.0)), bus,
                     port, heading_from=wiring, speed_from=wiring, marker=wiring == "n0183",
                     answer_timeout=1.0)
    try:
        if not boot_until_claimed(node, None, 60.0):
            raise RuntimeError("the autopilot process did not claim an address")
        for _ in range(200):
            node.lockstep_tick()
        _measure(f"lockstep over Zenoh, {wiring} wiring, sea state {sea}, the autopilot process the "
                 f"{'C' if firmware == 'c' else 'Python'} node",
                 lambda st: staged_lockstep_tick(node, st), node.lockstep_tick, ticks, prof)
        print(f"  missed ticks {node.counters['missed_ticks']}")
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


def embedded(ticks: int, prof: int, autopilot: str = "python") -> None:
    """The crossing's rig (bench_tick.py's): the plant node's stages inside `Stand.tick` (`autopilot`: the
    Python node or the C node in process, `--autopilot c`)."""
    from stand.rig import Stand, StandConfig

    with tempfile.TemporaryDirectory() as d:
        s = Stand(StandConfig(plant="container", run_dir=Path(d), speed=7.0, heading=1.5, lat=38.0, lon=5.0,
                              sea=4, autopilot=autopilot))
        s.panel.engage()
        for _ in range(10):
            s.tick()
        s.panel.set_heading(1.7)
        pn = s.plant_node

        def staged(st: Stages) -> None:
            # Stand.tick with the plant node's part cut into its stages (no sync, lockstep, embedded)
            t = _ns()
            s.panel.follow_up()
            st.add("stand: panel follow-up", _ns() - t)
            staged_publish(pn, st)
            t = _ns()
            s.autopilot.service(0.0)
            t1 = _ns()
            st.add("autopilot (the C node)" if autopilot == "c" else "autopilot (HAL + C core)", t1 - t)
            raw_panel = s._raw.get("panel")
            if raw_panel is None or raw_panel.pending() or pn.k % 10 == 0:
                s.panel.service(0.0)
            t = _ns()
            st.add("stand: panel service", t - t1)
            pn.dispatch(0.0)
            t1 = _ns()
            st.add("answer: receive + decode", t1 - t)
            pn.advance()
            t = _ns()
            st.add("advance (plant step)", t - t1)
            s._set_time(pn.sim_t)
            for b in s.buses.values():
                if b.active or b._tx_delayed or b._rx_delayed:
                    b.pump()
            s.snapshot()
            st.add("stand: time, buses, snapshot", _ns() - t)
            st.ticks += 1

        def plain() -> None:
            s.tick()
            s.snapshot()

        who = "the C node" if autopilot == "c" else "the C core"
        _measure(f"embedded stand (the crossing's rig, sea state 4, {who}, gz logs)", staged, plain, ticks,
                 prof)
        s.close()


def _measure(title: str, staged: Callable[[Stages], None], plain: Callable[[], None], ticks: int,
             prof: int) -> None:
    st = Stages()
    c0 = time.process_time()
    for _ in range(ticks):
        staged(st)
    cpu = time.process_time() - c0
    import bus.n2k.pgns as p

    build = "pure Python" if p.__file__.endswith(".py") else "compiled (bus.native)"
    print(st.table(f"{title}, frame path {build}"))
    print(f"  the process's CPU (every thread) per tick: {cpu / ticks * 1e6:.1f} us")
    t0 = time.thread_time()
    for _ in range(ticks):
        plain()
    per = (time.thread_time() - t0) / ticks * 1e6
    print(f"  the same ticks unstaged: {per:.1f} us of this thread per tick")
    if prof:
        pr = cProfile.Profile()
        pr.enable()
        for _ in range(ticks):
            plain()
        pr.disable()
        out = io.StringIO()
        pstats.Stats(pr, stream=out).sort_stats("tottime").print_stats(prof)
        print(out.getvalue())


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--only", choices=("zenoh", "embedded"))
    ap.add_argument("--ticks", type=int, default=3000)
    ap.add_argument("--wiring", choices=("n2k", "n0183"), default="n2k")
    ap.add_argument("--sea", type=int, default=4, help="sea state of the Zenoh pair's plant (default 4)")
    ap.add_argument("--firmware", choices=("python", "c"), default="python",
                    help="the autopilot process: the Python node or the C node (--firmware c)")
    ap.add_argument("--autopilot", choices=("python", "c"), default="python",
                    help="the embedded stand's autopilot: the Python node or the C node in process")
    ap.add_argument("--cprofile", type=int, default=0, metavar="N", help="also cProfile: the N top functions")
    a = ap.parse_args()
    if a.ticks < 10:
        ap.error("--ticks >= 10")
    print(f"load average {' / '.join(f'{x:.1f}' for x in os.getloadavg())}, "
          f"STAND_PURE_PYTHON={os.environ.get('STAND_PURE_PYTHON', '')!r}")
    if a.only in (None, "zenoh"):
        if a.firmware == "c" and a.wiring != "n2k":
            ap.error("--firmware c takes --wiring n2k (the C node reads no NMEA 0183 port here)")
        zenoh(a.ticks, a.wiring, a.cprofile, a.sea, a.firmware)
    if a.only in (None, "embedded"):
        embedded(a.ticks, a.cprofile, a.autopilot)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
