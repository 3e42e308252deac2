"""Processor-in-the-loop figures (README "Processor in the loop"), this tree's image beside a baseline's
(the board and node of `--baseline REF`, default 8a47187: main before issue 16's PIL speed work), in one run:

1. frames per second through the SLCAN line: the board's stub (echo) on QEMU, a burst of frames sent by
   python-can's slcan interface and echoed back, with the serial port as firmware/pil.py opens it
   (TCP_NODELAY) and with QEMU's default (Nagle: the UART writes a byte at a time, each line then waits
   for the host's delayed acknowledgement);
2. the PIL scenario (hil_tests/pil.toml, 1000 lockstep ticks): the wall time of its replay into the MCU
   beside the stand run with the Python node in process, and the orders compared;
3. the MCU's instructions per tick (QEMU -icount shift=0: busy SysTick counts x 40, the interrupt
   handlers and the SLCAN line's receive included), the largest single wake-up, the image's flash and RAM;
4. (`--wirings`) the MCU's instructions per tick on both wirings (all-NMEA 2000: hil_tests/pil.toml; the
   default, NMEA 0183 heading and speed into UART1 with the tick marker wait: hil_tests/pil-n0183.toml),
   this tree's image beside the baseline's, alternating, each run's 127245 orders compared with the Python
   node's (`--wirings-only`: that table alone; `--ticks N`: the first N ticks of each);
5. (`--route-burst`) the tick with the chart plotter's longest route burst (129285, 128 frames,
   `firmware.hal.c_node.route_burst_batches`) on the M4, the node on the host test board's HAL
   (`m4_replay`, -icount), this tree's node beside the baseline's, and both PIL images' flash and RAM
   (`--route-only`: that row alone).

    .venv/bin/python bench/bench_pil.py [--frames N] [--no-icount] [--baseline REF | --no-baseline]
                                        [--route-burst | --route-only] [--wirings | --wirings-only]
"""

from __future__ import annotations

import argparse
import shutil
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

from bus.n2k import ids  # noqa: E402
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


def route_burst(label: str, c_dir: Path) -> dict[str, Any]:
    """The route burst's tick on the M4 (`c_dir`'s node, app_replay.elf) and `c_dir`'s PIL image size."""
    from firmware.hal import c_node

    subprocess.run(["make", "-s", "-C", str(c_dir), "app-replay-m4", "pil"], check=True, capture_output=True)
    elf = c_dir / "build" / "m4" / "app_replay.elf"
    batches, at = c_node.route_burst_batches()
    quiet = [list(b) for b in batches]
    quiet[at] = [f for f in batches[at] if (f[0] >> 8) & 0x3FFFF != 129285]
    burst, rest = c_node.m4_replay(batches, elf=elf), c_node.m4_replay(quiet, elf=elf)
    flash, ram = pil.image_size(c_dir / "build" / "pil" / "autopilot.elf")
    return {"label": label, "burst_tick": burst.stats["instr_per_poll_max"],
            "quiet_max": rest.stats["instr_per_poll_max"], "tick_mean": rest.stats["instr_per_tick_mean"],
            "frames": sum(1 for f in batches[at] if (f[0] >> 8) & 0x3FFFF == 129285), "sent": burst.sent,
            "flash": flash, "ram": ram}


def wiring_icount(image: Path, run: Path, tmp: Path, n0183: bool, ticks: int | None) -> dict[str, Any]:
    """One replay of a recorded lockstep run into `image` under -icount: instructions per tick (mean: busy
    SysTick counts x 40 / ticks; max: the largest wake-up), the orders compared with the Python node's."""
    from bus.devices.panel import PANEL_NAME

    batches, py_sent = pil.run_frames(run)
    lines = pil.run_lines(run, batches) if n0183 else None
    if ticks is not None:  # the first `ticks` System Times
        seen, cut = 0, len(batches)
        for i, b in enumerate(batches):
            seen += any(ids.pgn_of(aid) == pil.SYSTEM_TIME for aid, _ in b)
            if seen >= ticks:
                cut = i + 1
                break
        batches = batches[:cut]
        lines = None if lines is None else lines[:cut]
    nv = tmp / "mcu.eeprom"
    shutil.copy(run / "settings.eeprom", nv)
    args = pil.mcu_args("lockstep", accept_from=[f"name:0x{PANEL_NAME.value:016X}"], nv=nv, n0183=n0183)[2:]
    t0 = time.monotonic()
    rep = pil.replay(batches, image=image, args=args, icount=True, lines=lines, timeout=120.0)
    wall = time.monotonic() - t0
    py_orders = [f for f in py_sent if ids.pgn_of(f[0]) == pil.RUDDER][:len(rep.orders)]
    mism = sum(1 for a, b in zip(rep.orders, py_orders, strict=True) if a != b)
    ipt = rep.instructions_per_tick()
    board = rep.report.get("pil-board") or {}
    app = rep.report.get("pil-app") or {}
    return {"ticks": rep.ticks, "orders": len(rep.orders), "mismatches": mism, "error": rep.error,
            "mean": None if ipt is None else round(ipt),
            "max": board.get("max_wake_counts", 0) * pil.INSTRUCTIONS_PER_COUNT,
            "waits_failed": app.get("time.superseded"), "wall_s": round(wall, 1),
            "qemu_cpu_s": None if rep.qemu_cpu_s is None else round(rep.qemu_cpu_s, 1),
            "host_cpu_s": round(rep.host_cpu_s, 1)}


def wirings(baseline: str | None, ticks: int | None) -> None:
    """The instructions per tick on both wirings, this tree's image beside `baseline`'s, alternating."""
    with tempfile.TemporaryDirectory(prefix="bench-pil-wirings-") as tdir:
        tmp = Path(tdir)
        subprocess.run(["make", "-s", "-C", str(pil.C_DIR), "pil"], check=True, capture_output=True)
        images = [("this tree", pil.IMAGE)]
        if baseline is not None:
            images.insert(0, (f"baseline {baseline}", baseline_images(baseline, tmp / "base")[0]))
        runs = {}
        for name in ("pil", "pil-n0183"):
            runs[name] = tmp / name
            scenario = ROOT / "hil_tests" / f"{name}.toml"
            subprocess.run([sys.executable, "-m", "stand.cli", "run", str(scenario), "--out", str(runs[name]),
                            "--no-progress"], check=True, capture_output=True)
        for name, n0183 in (("pil", False), ("pil-n0183", True)):
            wiring = "default (NMEA 0183 into UART1, marker wait)" if n0183 else "all-NMEA 2000"
            for label, image in images:
                r = wiring_icount(image, runs[name], tmp, n0183, ticks)
                flash, ram = pil.image_size(image)
                print(f"{wiring}, {label}: {r['ticks']} ticks, {r['orders']} orders, {r['mismatches']} "
                      f"mismatches{'; ' + r['error'] if r['error'] else ''}; instructions per tick "
                      f"{r['mean']} mean, {r['max']} max (the largest wake-up); time.superseded "
                      f"{r['waits_failed']}; wall {r['wall_s']} s, CPU QEMU {r['qemu_cpu_s']} s, "
                      f"this process {r['host_cpu_s']} s; "
                      f"flash {flash} B, RAM {ram} B", flush=True)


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
    ap.add_argument("--route-burst", action="store_true", help="also the route burst's tick, both nodes")
    ap.add_argument("--route-only", action="store_true", help="only the route burst's tick and the sizes")
    ap.add_argument("--wirings", action="store_true",
                    help="also the instructions per tick on both wirings (all-NMEA 2000, NMEA 0183), both "
                         "images (--baseline main for main's)")
    ap.add_argument("--wirings-only", action="store_true", help="only that table")
    ap.add_argument("--ticks", type=int, default=None, metavar="N",
                    help="with --wirings: the first N ticks of each run (default all 1000)")
    args = ap.parse_args()
    if args.ticks is not None and args.ticks < 1:
        ap.error("--ticks: at least 1")
    if args.wirings or args.wirings_only:
        wirings(None if args.no_baseline else args.baseline, args.ticks)
        if args.wirings_only:
            return 0
    if args.route_burst or args.route_only:
        with tempfile.TemporaryDirectory(prefix="bench-pil-route-") as rtmp:
            rows = []
            if not args.no_baseline:
                tar = subprocess.run(["git", "-C", str(ROOT), "archive", args.baseline, "firmware/c"],
                                     capture_output=True, check=True).stdout
                with tarfile.open(fileobj=BytesIO(tar)) as tf:
                    tf.extractall(rtmp, filter="data")
                rows.append(route_burst(f"baseline {args.baseline}", Path(rtmp) / "firmware" / "c"))
            rows.append(route_burst("this tree", pil.C_DIR))
            for r in rows:
                print(f"{r['label']}: a tick with a route burst of {r['frames']} frames: {r['burst_tick']} "
                      f"instructions (without the burst: at most {r['quiet_max']} a poll, {r['tick_mean']} a "
                      f"tick on the mean); PIL image flash {r['flash']} B, RAM {r['ram']} B")
            if len(rows) == 2:
                print(f"frames sent equal: {rows[0]['sent'] == rows[1]['sent']}")
        if args.route_only:
            return 0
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
