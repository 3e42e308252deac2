"""``firmware/c/run-equivalence``: build both targets, check both against the Python core, print the counts.

1. ``make all``: the host runner and shared library (gcc -std=c99 -Wall -Wextra -Werror -O2), the sanitizer
   build (-fsanitize=undefined,address), the Cortex-M4 runner (arm-none-eabi-gcc, mps2-an386).
2. host: the C core in lockstep with the Python core through ctypes (random, fault and closed-loop input
   sequences, default and random configurations), outputs and state compared at every tick; then the
   recorded sequences through the sanitizer build of ``ap_run``.
3. cortex-m4: the shipped vectors (``vectors/``) and the recorded sequences through ``ap_run.elf`` under
   ``qemu-system-arm -M mps2-an386`` (semihosting), its output file compared byte for byte with the Python
   core's outputs and state.

Last line: ``host: N ticks, 0 mismatches; cortex-m4: N ticks, 0 mismatches``; exit 0 only when both
targets have no mismatch (1 on a mismatch, 2 on a build or run failure).
"""

from __future__ import annotations

import argparse
import shutil
import sys
import tempfile
import time
from pathlib import Path

from firmware.core import io

from . import equivalence as eq
from . import harness

VECTORS_DIR = harness.C_DIR / "vectors"


def shipped_vectors() -> list[Path]:
    return sorted(VECTORS_DIR.glob("*.apv"))


def _report(label: str, res: eq.Result, extra: str = "") -> None:
    print(f"{label}: {res.ticks} ticks, {res.mismatched_ticks} mismatches{extra}")
    for m in res.first:
        print(f"    {m}")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="run-equivalence", description=__doc__.splitlines()[0])
    parser.add_argument("--ticks", type=int, default=200_000,
                        help="host lockstep ticks (default 200,000; the fuzz script runs 1,000,000)")
    parser.add_argument("--m4-ticks", type=int, default=60_000,
                        help="recorded ticks also run on the Cortex-M4 and the sanitizer build "
                        "(default 60,000)")
    parser.add_argument("--seed", type=int, default=7, help="random seed (default 7)")
    args = parser.parse_args(argv)
    if args.ticks <= 0 or args.m4_ticks < 0:
        print("run-equivalence: error: tick counts must be positive", file=sys.stderr)
        return 2
    t0 = time.monotonic()
    missing = [t for t in ("gcc", "make", "arm-none-eabi-gcc", "qemu-system-arm") if shutil.which(t) is None]
    if missing:
        print(f"run-equivalence: error: missing {', '.join(missing)} (scripts/setup installs them)",
              file=sys.stderr)
        return 2
    try:
        harness.make("all")
    except harness.BuildError as exc:
        print(f"run-equivalence: error: {exc}", file=sys.stderr)
        return 2
    core = harness.load(build=False)
    eq.check_layout(core)
    print(f"built: host, host+sanitizers, cortex-m4 ({time.monotonic() - t0:.0f} s)")
    stale = eq.stale_tables(core)
    if stale:
        print("gen/ap_tables.h differs from the design's default configuration ("
              + ", ".join(f"{k}: design {p} header {c}" for k, (p, c) in list(stale.items())[:6])
              + "): re-export with `autopilot export-c firmware/c/gen`; the default-configuration vectors "
              "below will differ")

    # host: ctypes lockstep over every source; record the first m4_ticks for the runners
    segments = eq.plan(args.ticks, args.seed)
    recorded: list[tuple[io.Config | None, list[tuple[int, ...]]]] = []
    rec_budget = args.m4_ticks
    host = eq.Result()
    for seg in segments:
        rec: list[tuple[io.Config | None, list[tuple[int, ...]]]] = []
        host.merge(eq.run_lockstep(core, [seg], record=rec if rec_budget > 0 else None))
        if rec_budget > 0:
            recorded.extend(rec)
            rec_budget -= seg.ticks
    _report("host (ctypes lockstep, python core vs C core)", host, f" ({time.monotonic() - t0:.0f} s)")
    print(f"    covered: {host.coverage.summary()}")

    san = eq.Result()
    m4 = eq.Result()
    insns: list[tuple[int, float, int]] = []
    try:
        with tempfile.TemporaryDirectory(prefix="run_equiv_") as tmp:
            files: list[Path] = []
            for k, (cfg, ins) in enumerate(recorded):
                p = Path(tmp) / f"recorded_{k:03d}.apv"
                eq.write_segment_vectors(core, p, cfg, ins)
                files.append(p)
            for p in shipped_vectors() + files:  # one Python reference per file, for both runners
                ref = eq.reference_for(core, p)
                if p in files:
                    res, _ = eq.check_runner(core, "san", p, reference=ref)
                    san.merge(res)
                res, summary = eq.check_runner(core, "cortex-m4", p, reference=ref)
                m4.merge(res)
                insns.append((summary["steps_timed"], float(summary["insns_per_step"]),
                              int(summary["insns_per_step_max"])))
            _report("host (ap_run, -fsanitize=undefined,address)", san)
    except (RuntimeError, ValueError, OSError) as exc:
        print(f"run-equivalence: error: {exc}", file=sys.stderr)
        return 2
    steps = sum(n for n, _, _ in insns)
    mean = sum(n * x for n, x, _ in insns) / steps if steps else 0.0
    _report("cortex-m4 (QEMU mps2-an386, semihosting)", m4,
            f" ({len(insns)} vector files; {mean:.0f} instructions per step, max {max(i[2] for i in insns)})"
            if insns else "")
    host_total = eq.Result()
    host_total.merge(host)
    host_total.merge(san)
    print(f"done in {time.monotonic() - t0:.0f} s")
    print(f"host: {host_total.ticks} ticks, {host_total.mismatched_ticks} mismatches; "
          f"cortex-m4: {m4.ticks} ticks, {m4.mismatched_ticks} mismatches")
    ok = host_total.mismatched_ticks == 0 and m4.mismatched_ticks == 0 and m4.ticks > 0
    return 0 if ok else 1


if __name__ == "__main__":
    raise SystemExit(main())
