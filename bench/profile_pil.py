"""Where the MCU's instructions go in a PIL tick: the PIL scenario's lockstep replay (firmware.pil.replay)
on QEMU with every instruction traced (`-singlestep -d exec,nochain`, read from a FIFO as it runs), each
program counter mapped to its function and source file, and the run cut into wake-ups (the main loop's
`wfi`). Prints instructions per tick by source file and by function, the wake-ups per tick and the
largest one. A profile, not a figure of the README (the figure is bench/bench_pil.py's -icount count).

    .venv/bin/python bench/profile_pil.py [--ticks N] [--image ELF] [--top K] [--json] [--n0183]

`--n0183`: the default wiring (hil_tests/pil-n0183.toml: heading and speed as NMEA 0183 into UART1, the
tick marker wait), as tests/firmware/test_pil_n0183.py replays it.
"""

from __future__ import annotations

import argparse
import bisect
import json
import os
import shutil
import subprocess
import sys
import tempfile
import threading
from collections import Counter
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from firmware import pil  # noqa: E402

C = pil.C_DIR
#: the image's sources (Makefile MPS2_SRC + PIL_APP): a function's file is found by compiling each alone
SOURCES = ["board/mps2_an386/board.c", "board/slcan.c", "app/ap_app.c", "app/ap_n2k.c", "app/ap_hal_in.c",
           "app/ap_settings.c", "app/ap_route.c", "app/ap_n0183.c", "ap_core.c", "ap_angle.c", "ap_pid.c",
           "ap_planned.c", "ap_track.c",
           "ap_trial.c", "ap_config.c", "ap_fixed.c"]
FLAGS = ["-std=c99", "-mcpu=cortex-m4", "-mthumb", "-Os", "-ffunction-sections", "-fdata-sections", "-Igen",
         "-I.", "-Iboard", "-Iapp", "-DAP_TARGET_M4", "-fno-reorder-blocks",  # + the Makefile's M4_SIZE_FLAGS
         "-DAP_N0183=1"]  # the image's PIL_N0183


def symbols(elf: Path) -> tuple[list[int], list[str], dict[str, int]]:
    """Function start addresses (sorted), their names, and each name's address."""
    out = subprocess.run(["arm-none-eabi-nm", "-n", "--defined-only", str(elf)], capture_output=True,
                         text=True, check=True).stdout
    starts: list[int] = []
    names: list[str] = []
    for line in out.splitlines():
        p = line.split()
        if len(p) == 3 and p[1] in "tTwW":
            starts.append(int(p[0], 16) & ~1)
            names.append(p[2])
    return starts, names, dict(zip(names, starts, strict=True))


def file_of_symbols() -> dict[str, str]:
    """function name -> the source file that defines it (libgcc/libc for the rest)."""
    where: dict[str, str] = {}
    with tempfile.TemporaryDirectory() as tmp:
        for src in SOURCES:
            obj = Path(tmp) / (Path(src).stem + ".o")
            subprocess.run(["arm-none-eabi-gcc", *FLAGS, "-c", src, "-o", str(obj)], cwd=C, check=True)
            out = subprocess.run(["arm-none-eabi-nm", "--defined-only", str(obj)], capture_output=True,
                                 text=True, check=True).stdout
            for line in out.splitlines():
                p = line.split()
                if len(p) == 3 and p[1] in "tTwW":
                    where.setdefault(p[2], src)
    return where


def wfi_address(elf: Path) -> list[int]:
    out = subprocess.run(["arm-none-eabi-objdump", "-d", str(elf)], capture_output=True, text=True,
                         check=True).stdout
    return [int(line.split(":")[0], 16) for line in out.splitlines() if "\twfi" in line]


class Trace:
    """Reads QEMU's exec log (one line per instruction under -singlestep) from a FIFO and counts."""

    def __init__(self, fifo: Path, starts: list[int], start_pc: int, stop_pc: int, step_pc: int,
                 wfi: list[int]) -> None:
        self.fifo = fifo
        self.starts = starts
        self.start_pc, self.stop_pc, self.step_pc = start_pc, stop_pc, step_pc
        self.wfi = set(wfi)
        self.pcs: Counter[int] = Counter()
        self.wakes: list[int] = []
        self.largest: Counter[int] = Counter()  # the largest wake-up's program counters (after the first)
        self.largest_at = 0  # its index among the wake-ups
        self.steps = 0
        self.total = 0
        self.thread = threading.Thread(target=self._run, daemon=True)
        self.thread.start()

    def _run(self) -> None:
        counting = False
        pcs = self.pcs
        wake = 0
        cur: Counter[int] = Counter()
        with open(self.fifo, "rb") as fh:
            for raw in fh:
                if not raw.startswith(b"Trace"):
                    continue
                lb = raw.index(b"[")
                pc = int(raw[lb + 1:].split(b"/", 2)[1], 16)
                if not counting:
                    if pc == self.start_pc:
                        counting = True
                    else:
                        continue
                if pc == self.stop_pc:
                    counting = False
                    self.start_pc = -1
                    continue
                pcs[pc] += 1
                cur[pc] += 1
                wake += 1
                if pc == self.step_pc:
                    self.steps += 1
                if pc in self.wfi:
                    self.wakes.append(wake)
                    if len(self.wakes) > 1 and wake > sum(self.largest.values()):
                        self.largest, self.largest_at = cur, len(self.wakes) - 1
                    cur = Counter()
                    wake = 0
        self.total = sum(pcs.values())


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--ticks", type=int, default=100, help="lockstep ticks replayed (default 100)")
    ap.add_argument("--image", type=Path, default=pil.IMAGE, help="the image (default: make pil's)")
    ap.add_argument("--run", type=Path, help="a run folder of hil_tests/pil.toml (default: made now)")
    ap.add_argument("--top", type=int, default=25, help="functions listed (default 25)")
    ap.add_argument("--json", action="store_true", help="one JSON object")
    ap.add_argument("--n0183", action="store_true",
                    help="the default wiring: hil_tests/pil-n0183.toml, its sentences into UART1")
    args = ap.parse_args()
    if args.image == pil.IMAGE:
        pil.build(pil.IMAGE)
    starts, names, addr = symbols(args.image)
    where = file_of_symbols()
    tmp_dir = tempfile.TemporaryDirectory(prefix="profile-pil-")
    tmp = Path(tmp_dir.name)
    run = args.run
    if run is None:
        run = tmp / "node"
        scenario = str(ROOT / "hil_tests" / ("pil-n0183.toml" if args.n0183 else "pil.toml"))
        subprocess.run([sys.executable, "-m", "stand.cli", "run", scenario, "--out", str(run),
                        "--no-progress"],
                       check=True, capture_output=True)
    batches, _ = pil.run_frames(run)
    # the batches up to the N-th System Time
    cut, ticks = 0, 0
    for cut, batch in enumerate(batches):  # noqa: B007
        if any(pil.ids.pgn_of(aid) == pil.SYSTEM_TIME for aid, _ in batch):
            ticks += 1
            if ticks == args.ticks:
                break
    batches = batches[:cut + 1]
    lines = pil.run_lines(run, batches) if args.n0183 else None
    fifo = tmp / "exec.fifo"
    os.mkfifo(fifo)
    # the core's step (ap_step; with -flto inlined into the node's step)
    step = addr["ap_step"] if "ap_step" in addr else addr["step"]
    trace = Trace(fifo, starts, step, addr["slcan_on_close"], step,
                  wfi_address(args.image))
    from bus.devices.panel import PANEL_NAME

    nv = tmp / "mcu.eeprom"
    shutil.copy(run / "settings.eeprom", nv)
    margs = pil.mcu_args("lockstep", accept_from=[f"name:0x{PANEL_NAME.value:016X}"], nv=nv,
                         n0183=args.n0183)[2:]
    rep = pil.replay(batches, image=args.image, args=margs, icount=True, timeout=600.0, lines=lines,
                     qemu_extra=["-singlestep", "-d", "exec,nochain", "-D", str(fifo)])
    trace.thread.join(600)
    by_fn: Counter[str] = Counter()
    for pc, n in trace.pcs.items():
        i = bisect.bisect_right(starts, pc) - 1
        by_fn[names[i] if i >= 0 else "?"] += n
    by_file: Counter[str] = Counter()
    for fn, n in by_fn.items():
        by_file[where.get(fn, "libgcc/libc")] += n
    steps = max(1, trace.steps)
    # the wake-ups after the first step (the first is counted from ap_step's entry)
    wakes = trace.wakes[1:]
    big: Counter[str] = Counter()
    for pc, n in trace.largest.items():
        i = bisect.bisect_right(starts, pc) - 1
        big[names[i] if i >= 0 else "?"] += n
    out: dict[str, Any] = {
        "ticks": trace.steps, "replayed_ticks": rep.ticks, "instructions": trace.total,
        "instructions_per_tick": round(trace.total / steps),
        "board_instructions_per_tick": (round(rep.instructions_per_tick() or 0)),
        "wakes_per_tick": round(len(wakes) / steps, 1),
        "max_wake": max(wakes) if wakes else 0,
        "mean_wake": round(sum(wakes) / len(wakes)) if wakes else 0,
        "by_file": {k: round(v / steps) for k, v in by_file.most_common()},
        "by_function": {k: round(v / steps) for k, v in by_fn.most_common(args.top)},
        "largest_wake_at": trace.largest_at, "largest_wake_by_function": dict(big.most_common(8)),
    }
    tmp_dir.cleanup()
    if args.json:
        print(json.dumps(out))
        return 0
    print(f"{out['ticks']} ticks traced: {out['instructions_per_tick']} instructions per tick "
          f"(the board's -icount count: {out['board_instructions_per_tick']}); "
          f"{out['wakes_per_tick']} wake-ups per tick, mean {out['mean_wake']}, largest {out['max_wake']}")
    print("by source file (instructions per tick):")
    for k, v in out["by_file"].items():
        print(f"  {v:8d}  {k}")
    print("by function:")
    for k, v in out["by_function"].items():
        print(f"  {v:8d}  {k}  ({where.get(k, 'libgcc/libc')})")
    print(f"the largest wake-up (number {out['largest_wake_at']} of {len(wakes) + 1}) by function:")
    for k, v in out["largest_wake_by_function"].items():
        print(f"  {v:8d}  {k}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
