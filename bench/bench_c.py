"""Figures of the C port of the firmware core: flash and RAM (arm-none-eabi-size), instructions per control
step on the Cortex-M4 (QEMU mps2-an386, -icount shift=0, SysTick), nanoseconds per step on the host, beside
the Python core on the same inputs (the baseline).

    .venv/bin/python bench/bench_c.py [--weather auto] [--json]

`--weather auto`: the shipped vectors' inputs re-run on their configurations with `weather = 8` (the sea law's
detector and helm observer, which run only with the automatic weather setting), checked bit-exact as well.

Goals (issue 7): flash <= 4 KiB, RAM state <= 256 bytes, <= 2,000 instructions per step.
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

from firmware.c import equivalence as eq
from firmware.c import harness
from firmware.core import autopilot, io

C = harness.C_DIR
CFLAGS = [
    "-std=c99",
    "-mcpu=cortex-m4",
    "-mthumb",
    "-ffunction-sections",
    "-fdata-sections",
    f"-I{C / 'gen'}",
    f"-I{C}",
]
# the Makefile's M4_SIZE_FLAGS on its M4_SIZE_SRC units: added to -Os as the build does (M4_CORE_FLAGS)
SIZE_FLAGS = ["-fno-reorder-blocks"]
SIZE_SRC = ("ap_core.c", "ap_pid.c", "ap_planned.c")


def core_sources(c_dir: Path = C) -> list[str]:
    """The control core's units: the Makefile's CORE_SRC."""
    for ln in (c_dir / "Makefile").read_text().splitlines():
        if ln.startswith("CORE_SRC"):
            return ln.split(":=", 1)[1].split()
    raise SystemExit(f"{c_dir / 'Makefile'}: no CORE_SRC")


def arm_core_figures(opt: str, tmp: Path) -> dict[str, int]:
    """Flash (text+data), static RAM (data+bss), const table and stack frames of the core's units at
    ``opt``."""
    text = data = bss = 0
    frames: dict[str, int] = {}
    table = 0
    for src in core_sources():
        obj = tmp / f"{Path(src).stem}{opt}.o"
        subprocess.run(
            ["arm-none-eabi-gcc", *CFLAGS, opt, *(SIZE_FLAGS if opt == "-Os" and src in SIZE_SRC else []),
             "-fstack-usage", "-c", str(C / src), "-o", str(obj)],
            check=True,
            cwd=tmp,
        )
        size = subprocess.run(["arm-none-eabi-size", str(obj)], capture_output=True, text=True,
                              check=True).stdout
        t, d, b = (int(x) for x in size.splitlines()[1].split()[:3])
        text, data, bss = text + t, data + d, bss + b
        nm = subprocess.run(
            ["arm-none-eabi-nm", "-S", str(obj)], capture_output=True, text=True, check=True
        ).stdout
        table += sum(int(ln.split()[1], 16) for ln in nm.splitlines()
                     if ln.endswith("ap_config_default_table"))
        for ln in obj.with_suffix(".su").read_text().splitlines():
            m = re.match(r".*:(\w+)\t(\d+)\t", ln)
            if m:
                frames[m.group(1)] = int(m.group(2))
    callees = max(
        (v for k, v in frames.items() if k not in ("ap_step", "ap_reset", "ap_config_default")), default=0
    )
    return {
        "flash_bytes": text + data,
        "code_bytes": text - table,
        "config_table_bytes": table,
        "static_ram_bytes": data + bss,
        "stack_step_bytes": frames.get("ap_step", 0) + callees,
    }


def m4_insns(core: harness.CCore, vector_files: list[Path], opt: str) -> dict[str, float]:
    """Instructions per step of the M4 runner with the core at ``opt``; its outputs are checked against the
    Python core on the way (a build that is not bit-exact has no figures)."""
    subprocess.run(
        ["rm", "-f", *(str(C / "build" / "m4" / f"{Path(u).stem}.o") for u in core_sources()),
         str(C / "build" / "m4" / "ap_run.elf")],
        check=True,
    )
    harness.make("m4", f"M4_CORE_OPT={opt}")
    steps = 0
    total = 0.0
    worst = 0
    state = 0
    mismatches = 0
    for p in vector_files:
        res, s = eq.check_runner(core, "cortex-m4", p, repeat=3)
        mismatches += res.mismatched_ticks
        steps += s["steps_timed"]
        total += s["steps_timed"] * float(s["insns_per_step"])
        worst = max(worst, int(s["insns_per_step_max"]))
        state = int(s["state_bytes"])
    subprocess.run(
        ["rm", "-f", *(str(C / "build" / "m4" / f"{Path(u).stem}.o") for u in core_sources()),
         str(C / "build" / "m4" / "ap_run.elf")],
        check=True,
    )
    if mismatches:
        raise SystemExit(f"cortex-m4 {opt}: {mismatches} ticks differ from the Python core")
    return {
        "insns_per_step": round(total / steps, 1),
        "insns_per_step_max": worst,
        "state_bytes_m4": state,
        "steps": steps,
    }


def host_ns(vector_files: list[Path], repeat: int = 50, rounds: int = 5) -> float:
    """C core on the host: the fastest of ``rounds`` runs of ``repeat`` passes, ns per step."""
    best = []
    with tempfile.TemporaryDirectory() as tmp:
        for p in vector_files:
            runs = [
                float(eq.run_runner("host", p, Path(tmp) / "o.bin", repeat=repeat)["ns_per_step"])
                for _ in range(rounds)
            ]
            best.append(min(runs))
    return round(sum(best) / len(best), 1)


def python_ns(core: harness.CCore, vector_files: list[Path]) -> float:
    """The Python core's step on the same inputs, ns per step (fastest of 3)."""
    results = []
    for p in vector_files:
        vec = harness.read_vectors(p, core)
        cfg = eq.default_config() if vec.config is None else eq.config_from_values(core, vec.config)
        ins = []
        for vals in vec.inputs:
            inp = io.Inputs()
            for name, v in zip(eq.INPUT_NAMES, vals, strict=True):
                setattr(inp, name, v)
            ins.append(inp)
        runs = []
        for _ in range(3):
            st, out = io.State(), io.Outputs()
            autopilot.reset(cfg, st, 0)
            t0 = time.perf_counter_ns()
            for inp in ins:
                autopilot.step(cfg, st, inp, out)
            runs.append((time.perf_counter_ns() - t0) / len(ins))
        results.append(min(runs))
    return round(sum(results) / len(results), 1)


def with_weather(core: harness.CCore, vecs: list[Path], weather: int, tmp: Path) -> list[Path]:
    """The vector files rewritten with ``weather`` in their configuration (the default one when they have
    none), the same inputs and boot alarms."""
    out = []
    for p in vecs:
        vec = harness.read_vectors(p, core)
        cfg = eq.default_config() if vec.config is None else eq.config_from_values(core, vec.config)
        cfg.weather = weather
        q = tmp / p.name
        eq.write_segment_vectors(core, q, cfg, vec.inputs, vec.boot_alarms)
        out.append(q)
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--weather", choices=("auto",), help="re-run the vectors with weather = auto (8)")
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    args = parser.parse_args(argv)
    harness.make("all")
    core = harness.load(build=False)
    vecs = sorted((C / "vectors").glob("*.apv"))
    wtmp = tempfile.TemporaryDirectory()
    if args.weather == "auto":
        vecs = with_weather(core, vecs, io.WEATHER_AUTO, Path(wtmp.name))
    fig: dict[str, object] = {
        "weather": args.weather or "as shipped",
        "vectors": [p.name for p in vecs],
        "ticks": sum(len(harness.read_vectors(p, core).inputs) for p in vecs),
    }
    with tempfile.TemporaryDirectory() as tmp:
        for opt in ("-Os", "-O2"):
            f = arm_core_figures(opt, Path(tmp))
            f.update(m4_insns(core, vecs, opt))
            fig[f"cortex-m4 {opt}"] = f
    harness.make("m4")  # back to the default build
    fig["state_bytes"] = core.state.struct_size
    fig["host_c_ns_per_step"] = host_ns(vecs)
    fig["host_python_ns_per_step"] = python_ns(core, vecs)
    if args.json:
        print(json.dumps(fig))
        return 0
    print(f"vectors: {', '.join(fig['vectors'])} ({fig['ticks']} ticks; crossing.apv on the stand's bank)")  # type: ignore[arg-type]
    print(
        "| build | flash (code + const table) | static RAM | state | stack of a step | instructions per step "
        "(mean / max) |"
    )
    print("|---|---|---|---|---|---|")
    for opt in ("-Os", "-O2"):
        f = fig[f"cortex-m4 {opt}"]
        assert isinstance(f, dict)
        print(
            f"| arm-none-eabi-gcc {opt} "
            f"| {f['flash_bytes']} B ({f['code_bytes']} + {f['config_table_bytes']}) "
            f"| {f['static_ram_bytes']} B | {f['state_bytes_m4']} B | {f['stack_step_bytes']} B "
            f"| {f['insns_per_step']} / {f['insns_per_step_max']} |"
        )
    print("both Cortex-M4 builds: outputs and state bit-exact with the Python core on every tick")
    print(
        f"host, C core (gcc -O2): {fig['host_c_ns_per_step']} ns per step; "
        f"Python core (baseline): {fig['host_python_ns_per_step']} ns per step; "
        f"ratio {float(fig['host_python_ns_per_step']) / float(fig['host_c_ns_per_step']):.0f}x"
    )  # type: ignore[arg-type]
    return 0


if __name__ == "__main__":
    sys.exit(main())
