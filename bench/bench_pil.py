"""Processor-in-the-loop figures (README "Processor in the loop"), each beside its baseline in one run:

1. frames per second through the SLCAN line: the board's stub (echo) on QEMU, a burst of frames sent by
   python-can's slcan interface and echoed back, with the serial port as firmware/pil.py opens it
   (TCP_NODELAY) and with QEMU's default (Nagle: the UART writes a byte at a time, each line then waits
   for the host's delayed acknowledgement);
2. the PIL scenario (hil_tests/pil.toml, 1000 lockstep ticks): the wall time of its replay into the MCU
   beside the stand run with the Python node in process, and the orders compared;
3. the MCU's instructions per tick (QEMU -icount shift=0: busy SysTick counts x 40, the interrupt
   handlers and the SLCAN line's byte-by-byte receive included), the image's flash and RAM.

    .venv/bin/python bench/bench_pil.py [--frames N] [--no-icount]
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import can

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from firmware import pil  # noqa: E402


def echo_rate(image: Path, n: int, nodelay: bool = True, inflight: int = 8) -> float:
    """Frames per second echoed through the SLCAN line (each frame crosses it twice)."""
    with pil.Mcu(image, nodelay=nodelay) as mcu:
        sent = got = 0
        t0 = time.monotonic()
        while got < n and time.monotonic() - t0 < 120:
            while sent < n and sent - got < inflight:
                mcu.bus.send(can.Message(arbitration_id=0x09F11200 | (sent & 0xFF), data=bytes(8)))
                sent += 1
            m = mcu.bus.recv(1.0)
            if m is not None and m.arbitration_id >> 8 == 0x09F112:
                got += 1
        return got / (time.monotonic() - t0)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=1000, help="frames for the echo figure (default 1000)")
    ap.add_argument("--no-icount", action="store_true", help="skip the instruction count (a faster run)")
    args = ap.parse_args()
    subprocess.run(["make", "-s", "-C", str(pil.C_DIR), "pil", "pil-stub"], check=True)
    rate = echo_rate(pil.STUB, args.frames)
    fast = echo_rate(pil.STUB, max(40, args.frames // 5), inflight=1)
    slow = echo_rate(pil.STUB, 40, nodelay=False, inflight=1)
    print(f"SLCAN echo through QEMU: {rate:.0f} frames/s with 8 in flight; one at a time (a lockstep "
          f"answer's path) {1e3 / fast:.1f} ms a round trip with TCP_NODELAY (as firmware/pil.py opens "
          f"the port) vs {1e3 / slow:.1f} ms with QEMU's default (Nagle)")
    tmp_dir = tempfile.TemporaryDirectory(prefix="bench-pil-")
    tmp = Path(tmp_dir.name)
    t0 = time.monotonic()
    subprocess.run([sys.executable, "-m", "stand.cli", "run", str(ROOT / "hil_tests" / "pil.toml"), "--out",
                    str(tmp / "node"), "--no-progress"], check=True, capture_output=True)
    node_total = time.monotonic() - t0
    fig = pil.run_pil(tmp / "node", tmp, icount=False)
    print(f"PIL scenario, lockstep: {fig['ticks']} ticks in {fig['pil_wall_s']} s on the MCU "
          f"({fig['pil_ticks_per_s']} ticks/s, with QEMU's start) vs {fig['node_wall_s']} s for the stand "
          f"run with the Python node in process ({node_total:.2f} s with its start); {fig['orders']} orders, "
          f"{fig['mismatches']} mismatches")
    if not args.no_icount:
        fig = pil.run_pil(tmp / "node", tmp, icount=True)
        print(f"MCU: {fig['instructions_per_tick']} instructions per tick (all of it: the node, the SLCAN "
              f"line, the interrupts), the largest single wake-up {fig['max_wake_instructions']}; "
              f"flash {fig['flash_b']} B, RAM {fig['ram_b']} B (stack included)")
    tmp_dir.cleanup()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
