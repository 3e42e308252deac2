"""Issue 16: a tick with the chart plotter's longest route burst (129285: 48 waypoints, 4 fast packets of
32 frames, the most a route sends, in the batch of a lockstep tick with the sensors' frames) within
20,000 instructions on the Cortex-M4, counted by QEMU -icount (deterministic: the node on the host test
board's HAL, `firmware.hal.c_node.m4_replay`, SysTick counts x 40). Main's node took 59,480 for it
(about 390 instructions a frame: a search of the PGN table, soft-double timeout arithmetic and a byte loop
for each frame, the 223-byte payload copied, the waypoint table searched per waypoint); this one takes the
next frame of a fast packet being assembled on a short path, delivers the payload in place and appends the
plotter's rising waypoint ids without a search. Every frame sent equal to the host build's and to the
Python node's, every counter equal."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest

from firmware.hal import c_node

ROUTE_PGN = 129285

needs_m4 = pytest.mark.skipif(
    any(shutil.which(t) is None for t in ("arm-none-eabi-gcc", "qemu-system-arm", "make")),
    reason="arm-none-eabi-gcc, qemu-system-arm or make missing")


def test_the_burst_is_the_longest_a_route_sends() -> None:
    batches, at = c_node.route_burst_batches()
    burst = [f for f in batches[at] if (f[0] >> 8) & 0x3FFFF == ROUTE_PGN]
    assert len(burst) == 128  # 4 messages of 223 bytes: 32 frames each
    assert [d[1] for _, d in burst if d[0] & 0x1F == 0] == [221, 221, 221, 221]
    assert sum(1 for f in batches[at] if (f[0] >> 8) & 0x3FFFF == 126992) == 1  # the tick's System Time


def test_route_burst_same_frames_and_counters_as_the_python_node(lib: Path) -> None:
    batches, _ = c_node.route_burst_batches()
    c, py = c_node.CNode(), c_node.PyNode()
    try:
        r = c_node.compare(batches, c, py)
    finally:
        c.close()
        py.close()
    assert r.mismatches == [] and r.counter_mismatches() == []
    cc = r.counters_c
    assert cc["accepted.route"] == 4 and cc["route.full"] == 16 and cc["n2k.fp_delivered"] == 4
    assert cc["node.ticks"] == len(batches) - 1


@needs_m4
def test_route_burst_tick_within_20000_instructions_on_the_m4(lib: Path) -> None:
    batches, at = c_node.route_burst_batches()
    m4 = c_node.m4_replay(batches)
    c = c_node.CNode()
    try:
        host = c_node.host_sent(batches, c)
    finally:
        c.close()
    assert m4.sent == host  # every frame, after the boot and after each batch
    assert m4.stats["ticks"] == len(batches) - 1
    # the burst's tick is the costliest poll: the frames, the route stored, the step and its frames out
    assert m4.stats["instr_per_poll_max"] <= 20_000, m4.stats
    without = [list(b) for b in batches]
    without[at] = [f for f in batches[at] if (f[0] >> 8) & 0x3FFFF != ROUTE_PGN]
    quiet = c_node.m4_replay(without)
    assert quiet.stats["instr_per_poll_max"] < m4.stats["instr_per_poll_max"]  # the burst is the maximum
