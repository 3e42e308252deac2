"""Figures of the whole autopilot node in C (firmware/c/app/) beside the Python node (firmware/node.py),
on the same recorded stand run (tests/firmware/data/pil-app.toml, all NMEA 2000 wiring, lockstep):
frames compared byte for byte, host time per tick of each node (the same frames in, one after the other
in one run), the image's flash and RAM on the Cortex-M4 (`make -C firmware/c app-size`: core, node and a
board of stubs), the largest stack frames (-fstack-usage).

    .venv/bin/python bench/bench_c_node.py [--json]

Goals (issue 16): image <= 32 KiB flash and <= 8 KiB RAM with the stack; every frame equal.
"""

from __future__ import annotations

import argparse
import json
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from bus.devices.panel import PANEL_NAME
from bus.logfiles import read_log_text
from firmware.hal import c_node

ROOT = Path(__file__).resolve().parent.parent
SCENARIO = ROOT / "tests" / "firmware" / "data" / "pil-app.toml"


def record(out: Path) -> str:
    from stand import drive, scenario

    drive.run(scenario.load(SCENARIO), out, drive.RunSetup(progress=False, plots=False))
    return read_log_text(out / "candump.log")


def timed(node: object, batches: list[list[c_node.Frame]]) -> tuple[float, float, int]:
    """Wall and CPU seconds of feeding every batch (push + poll, the frames sent taken), ticks stepped."""
    n = node  # CNode or PyNode
    n.boot()  # type: ignore[attr-defined]
    n.take_tx()  # type: ignore[attr-defined]
    ticks = 0
    w0, c0 = time.perf_counter(), time.process_time()
    for b in batches:
        n.push(b)  # type: ignore[attr-defined]
        ticks += n.poll()  # type: ignore[attr-defined]
        n.take_tx()  # type: ignore[attr-defined]
    return time.perf_counter() - w0, time.process_time() - c0, ticks


def m4_size() -> dict[str, int]:
    r = subprocess.run(["make", "-s", "-C", str(c_node.C_DIR), "app-size"], capture_output=True, text=True,
                       check=True)
    lines = [ln.split() for ln in r.stdout.splitlines() if ln.strip() and ln.split()[0].isdigit()]
    image = next(ln for ln in lines if ln[-1].endswith("app_image.elf"))
    core_units = [ln for ln in lines if "/app/" not in ln[-1] and ln[-1].endswith(".o")]  # the core's units
    text, data, bss = (int(x) for x in image[:3])
    su = []
    for f in (c_node.C_DIR / "build" / "m4" / "app").glob("*.su"):
        for ln in f.read_text().splitlines():
            m = re.match(r"\S+:(\w+)\s+(\d+)", ln)
            if m:
                su.append((int(m.group(2)), m.group(1)))
    su.sort(reverse=True)
    core_flash = sum(int(u[0]) + int(u[1]) for u in core_units)
    return {"flash": text + data, "ram_static": data + bss, "core_flash": core_flash,
            "largest_frame": su[0][0] if su else 0}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args(argv)
    c_node.build()
    with tempfile.TemporaryDirectory() as tmp:
        text = record(Path(tmp) / "run")
    batches = c_node.candump_batches(text)
    names = [PANEL_NAME.value]
    c, py = c_node.CNode(names=names), c_node.PyNode(names=names)
    try:
        cmp = c_node.compare(batches, c, py)
    finally:
        c.close()
        py.close()
    c, py = c_node.CNode(names=names), c_node.PyNode(names=names)
    try:
        pw, pc, pt = timed(py, batches)
        cw, cc, ct = timed(c, batches)
    finally:
        c.close()
        py.close()
    size = m4_size()
    res = {
        "ticks": cmp.ticks, "frames": cmp.frames, "orders": cmp.orders,
        "mismatches": len(cmp.mismatches) + len(cmp.counter_mismatches()),
        "python_us_per_tick": round(pc / max(1, pt) * 1e6, 1),
        "c_us_per_tick": round(cc / max(1, ct) * 1e6, 2),
        "python_wall_s": round(pw, 3), "c_wall_s": round(cw, 3), **size,
    }
    if args.json:
        print(json.dumps(res))
        return 0
    print(f"recorded run: {res['ticks']} ticks, {res['frames']} frames from the node, {res['orders']} rudder "
          f"orders, {res['mismatches']} mismatches (C node vs Python node)")
    print(f"host CPU per tick (frames in, tick, frames out): Python node {res['python_us_per_tick']} us, "
          f"C node {res['c_us_per_tick']} us (through ctypes)")
    print(f"M4 image (core + node + stub board): flash {res['flash']} B (core {res['core_flash']} B), "
          f"static RAM {res['ram_static']} B, largest stack frame {res['largest_frame']} B")
    return 0 if res["mismatches"] == 0 else 1


if __name__ == "__main__":
    sys.exit(main())
