"""Processor-in-the-loop figures (README "Processor in the loop"), this tree's image beside a baseline's
(the board and node of `--baseline REF`, default 8a47187: main before issue 16's PIL speed work), in one run:

1. frames per second through the SLCAN line: the board's stub (echo) on QEMU, a burst of frames sent by
   python-can's slcan interface and echoed back, with the serial port as firmware/pil.py opens it
   (TCP_NODELAY) and with QEMU's default (Nagle: the UART writes a byte at a time, each line then waits
   for the host's delayed acknowledgement);
2. the PIL scenario (hil_tests/pil.toml, 1000 lockstep ticks): the wall time of its replay into the MCU
   beside the stand run with the Python node in process, and the orders compared;
3. the MCU's instructions per tick (QEMU -icount shift=0: busy SysTick counts x 40, the interrupt
   handlers and the SLCAN line's receive included), the largest single wake-up, the image's flash and RAM.

    .venv/bin/python bench/bench_pil.py [--frames N] [--no-icount] [--baseline REF | --no-baseline]
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tarfile
import tempfile
import time
from io import BytesIO
from pathlib import Path
from typing import Any

import can

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from firmware import pil  # noqa: E402

BASELINE = "8a47187"


def echo_rate(image: Path, n: int, nodelay: bool = True, inflight: int = 8, **path: bool) -> float:
    """Frames per second echoed through the SLCAN line (each frame crosses it twice)."""
    with pil.Mcu(image, nodelay=nodelay, **path) as mcu:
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


#: the host's path to the line: 8a47187's (a write a frame, Nagle on the host's socket, multi-threaded TCG)
#: and this tree's (firmware/pil.py: the tick's frames in one write, TCP_NODELAY, one TCG thread)
OLD_PATH = {"batch": False, "host_nodelay": False, "single_thread": False}
NEW_PATH = {"batch": True, "host_nodelay": True, "single_thread": True}


def baseline_images(ref: str, into: Path) -> tuple[Path, Path]:
    """The node image and the stub of `ref`'s firmware/c, built in `into` (git archive + make pil)."""
    tar = subprocess.run(["git", "-C", str(ROOT), "archive", ref, "firmware/c"], capture_output=True,
                         check=True).stdout
    with tarfile.open(fileobj=BytesIO(tar)) as tf:
        tf.extractall(into, filter="data")
    c_dir = into / "firmware" / "c"
    subprocess.run(["make", "-s", "-C", str(c_dir), "pil", "pil-stub"], check=True, capture_output=True)
    return c_dir / "build" / "pil" / "autopilot.elf", c_dir / "build" / "pil" / "stub.elf"


def figures(label: str, image: Path, stub: Path, node: Path, tmp: Path, frames: int, icount: bool,
            path: dict[str, bool], repeat: int) -> dict[str, Any]:
    out: dict[str, Any] = {"label": label}
    mcu_path = {k: v for k, v in path.items() if k != "batch"}
    out["echo_fps"] = echo_rate(stub, frames, **mcu_path)
    out["rtt_ms"] = 1e3 / echo_rate(stub, max(40, frames // 5), inflight=1, **mcu_path)
    best: dict[str, Any] | None = None
    for _ in range(repeat):  # the best of `repeat`: the machine is shared, the wall time noisy
        fig = pil.run_pil(node, tmp, icount=False, image=image, **path)
        if best is None or (fig["loop_ticks_per_s"] or 0) > (best["loop_ticks_per_s"] or 0):
            best = fig
    assert best is not None
    out.update(ticks=best["ticks"], orders=best["orders"], mismatches=best["mismatches"],
               wall=best["pil_wall_s"], tps=best["pil_ticks_per_s"], loop_tps=best["loop_ticks_per_s"],
               qemu_ms=best["qemu_cpu_ms_per_tick"], host_ms=best["host_cpu_ms_per_tick"],
               node_wall=best["node_wall_s"], flash=best["flash_b"], ram=best["ram_b"])
    if icount:
        fig = pil.run_pil(node, tmp, icount=True, image=image, **path)
        out.update(ipt=fig["instructions_per_tick"], max_wake=fig["max_wake_instructions"],
                   icount_mismatches=fig["mismatches"])
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=1000, help="frames for the echo figure (default 1000)")
    ap.add_argument("--no-icount", action="store_true", help="skip the instruction count (a faster run)")
    ap.add_argument("--baseline", default=BASELINE, metavar="REF",
                    help=f"the git ref whose image runs beside this tree's (default {BASELINE})")
    ap.add_argument("--no-baseline", action="store_true", help="this tree's image only")
    ap.add_argument("--repeat", type=int, default=2, help="replays timed per row, the best kept (default 2)")
    args = ap.parse_args()
    subprocess.run(["make", "-s", "-C", str(pil.C_DIR), "pil", "pil-stub"], check=True, capture_output=True)
    tmp_dir = tempfile.TemporaryDirectory(prefix="bench-pil-")
    tmp = Path(tmp_dir.name)
    t0 = time.monotonic()
    subprocess.run([sys.executable, "-m", "stand.cli", "run", str(ROOT / "hil_tests" / "pil.toml"), "--out",
                    str(tmp / "node"), "--no-progress"], check=True, capture_output=True)
    node_total = time.monotonic() - t0
    runs = []
    if not args.no_baseline:
        image, stub = baseline_images(args.baseline, tmp / "base")
        runs.append((f"baseline {args.baseline}, its host path", image, stub, OLD_PATH, True))
        runs.append(("this tree's image, the baseline's host path", pil.IMAGE, pil.STUB, OLD_PATH, False))
    runs.append(("this tree (image and host path)", pil.IMAGE, pil.STUB, NEW_PATH, True))
    rows = [figures(label, image, stub, tmp / "node", tmp, args.frames, icount and not args.no_icount, path,
                    args.repeat)
            for label, image, stub, path, icount in runs]
    print(f"the stand run with the Python node in process: {rows[-1]['node_wall']} s "
          f"({node_total:.2f} s with its start)")
    for r in rows:
        print(f"{r['label']}: PIL scenario {r['ticks']} ticks, {r['loop_tps']} ticks/s lockstep "
              f"({r['wall']} s with QEMU's start: {r['tps']} ticks/s; CPU a tick: QEMU {r['qemu_ms']} ms, "
              f"this process {r['host_ms']} ms), {r['orders']} orders, {r['mismatches']} mismatches; "
              f"SLCAN echo {r['echo_fps']:.0f} frames/s with 8 in flight, {r['rtt_ms']:.1f} ms a round trip; "
              + (f"{r['ipt']} instructions per tick (-icount; the largest wake-up {r['max_wake']}, "
                 f"{r['icount_mismatches']} mismatches); " if "ipt" in r else "")
              + f"flash {r['flash']} B, RAM {r['ram']} B")
    slow = echo_rate(pil.STUB, 40, nodelay=False, inflight=1)
    print(f"a round trip with QEMU's default (Nagle) instead of TCP_NODELAY, this tree's stub: "
          f"{1e3 / slow:.1f} ms")
    tmp_dir.cleanup()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
