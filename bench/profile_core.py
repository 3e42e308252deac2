"""Where the instructions of one control step go on the Cortex-M4: the step of tick K of a vector file traced
instruction by instruction under QEMU (``-singlestep -d exec,nochain``, the trace limited to the core's
code with ``-dfilter``), counted per function.

    .venv/bin/python bench/profile_core.py nav.apv 3600 [--weather auto] [--top 25]

Runs the M4 runner (``make m4``) on the file's first K + 1 ticks (with ``--weather auto`` the configuration
rewritten with weather = 8 first) and keeps the trace of the last call of ``ap_step``. Counts are exact
(one line per instruction), unlike the runner's SysTick figure (40-instruction resolution).
"""

from __future__ import annotations

import argparse
import collections
import subprocess
import sys
import tempfile
from bisect import bisect_right
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from firmware.c import equivalence as eq  # noqa: E402
from firmware.c import harness  # noqa: E402
from firmware.core import io  # noqa: E402

CORE_UNITS = ("ap_core", "ap_angle", "ap_pid", "ap_planned", "ap_track", "ap_trial", "ap_config", "ap_fixed")


def core_functions(elf: Path) -> tuple[list[int], list[str], int, int]:
    """The core's function start addresses and names (from the units' objects), and its address range."""
    names: set[str] = set()
    for u in CORE_UNITS:
        out = subprocess.run(["arm-none-eabi-nm", "--defined-only", str(harness.BUILD / "m4" / f"{u}.o")],
                             capture_output=True, text=True, check=True).stdout
        names |= {p[2] for p in (ln.split() for ln in out.splitlines()) if len(p) == 3 and p[1] in "tT"}
    out = subprocess.run(["arm-none-eabi-nm", "-n", "-S", "--defined-only", str(elf)], capture_output=True,
                         text=True, check=True).stdout
    starts, labels, lo, hi = [], [], 1 << 32, 0
    for ln in out.splitlines():
        p = ln.split()
        if len(p) == 4 and p[3] in names and p[2] in "tT":
            a, n = int(p[0], 16) & ~1, int(p[1], 16)
            starts.append(a)
            labels.append(p[3])
            lo, hi = min(lo, a), max(hi, a + n)
    return starts, labels, lo, hi


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("vectors", help="a file of firmware/c/vectors (or a path)")
    ap.add_argument("tick", type=int, help="the tick whose step is traced (0-based)")
    ap.add_argument("--weather", choices=("auto",), help="the configuration with weather = auto (8)")
    ap.add_argument("--top", type=int, default=30, help="functions shown (default 30)")
    args = ap.parse_args(argv)
    path = Path(args.vectors)
    if not path.exists():
        path = harness.C_DIR / "vectors" / args.vectors
    harness.make("m4", "lib")
    core = harness.load(build=False)
    vec = harness.read_vectors(path, core)
    if not 0 <= args.tick < len(vec.inputs):
        print(f"profile_core: error: tick {args.tick} not in 0..{len(vec.inputs) - 1}", file=sys.stderr)
        return 2
    cfg = eq.default_config() if vec.config is None else eq.config_from_values(core, vec.config)
    if args.weather == "auto":
        cfg.weather = io.WEATHER_AUTO
    starts, labels, lo, hi = core_functions(harness.M4_RUNNER)
    step_addr = starts[labels.index("ap_step")]
    with tempfile.TemporaryDirectory() as tmp:
        cut = Path(tmp) / "cut.apv"
        eq.write_segment_vectors(core, cut, cfg, vec.inputs[: args.tick + 1], vec.boot_alarms)
        cmd = harness.qemu_command(cut, Path("/dev/null"))
        cmd[1:1] = ["-singlestep", "-d", "exec,nochain", "-dfilter", f"{lo:#x}..{hi - 1:#x}",
                    "-D", "/dev/stdout"]
        proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, text=True)
        assert proc.stdout is not None
        last: list[int] = []
        for ln in proc.stdout:
            if not ln.startswith("Trace"):
                continue
            pc = int(ln.split("[", 1)[1].split("/")[1], 16)  # [cs_base/pc/flags/cflags]
            if pc == step_addr:
                last = []
            last.append(pc)
        proc.wait()
    per = collections.Counter(labels[bisect_right(starts, pc) - 1] for pc in last)
    entry = dict(zip(starts, labels, strict=True))
    calls = collections.Counter(entry[pc] for pc in last if pc in entry)
    auto = " weather = auto" if args.weather else ""
    print(f"{path.name} tick {args.tick}{auto}: {len(last)} instructions in the core "
          "(ap_step and what it calls)")
    for name, n in per.most_common(args.top):
        print(f"{n:6d}  {name} ({calls.get(name, 0)} calls)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
