"""The shipped vectors (``firmware/c/vectors/``): generate them, and check a port's output against them.

Each ``NAME.apv`` is an input-vector file for ``ap_run`` (default configuration, the C build's
``gen/ap_tables.h``); ``manifest.json`` gives, per file, the ticks and the SHA-256 of the output file the
Python core produces over it (``ap_run``'s output format: state after reset, then outputs and state per tick,
wire form). A port that writes the same bytes is bit-exact with the Python core on those vectors:

    ap_run vectors/closed_loop.apv out.bin && sha256sum out.bin     # compare with manifest.json
    python -m firmware.c.shipped check vectors/closed_loop.apv out.bin   # or let Python say where it differs
    python -m firmware.c.shipped write                                 # regenerate (after a core change)
"""

from __future__ import annotations

import argparse
import hashlib
import json
import random
import sys
import tempfile
from pathlib import Path
from typing import Any

from firmware.core import io

from . import equivalence as eq
from . import harness

VECTORS_DIR = harness.C_DIR / "vectors"
MANIFEST = VECTORS_DIR / "manifest.json"
# (name, source, ticks, seed): small enough to keep in the repository, long enough to switch controllers,
# turn, lose sensors and raise every alarm
CROSSING_TICKS = 6000  # the first 10 minutes: engage, acceleration, controller switches
# config: "default" (the C build's, not carried in the file) or "plain" (the default with the paper's plain
# switching, hysteresis 0, dwell 0, bumpless 0: carried in the file)
SETS = (
    ("closed_loop", "closed_loop", 3000, 101, "default"),
    ("faults", "faults", 2000, 109, "default"),  # a seed whose faults raise every alarm but the boot-only one
    ("random", "random", 1500, 103, "default"),
    ("plain_switching", "closed_loop", 3000, 143, "plain"),  # engaged controller switches, no re-seeding
)


def expected_bytes(core: harness.CCore, vectors: Path) -> bytes:
    """The output file the Python core produces over ``vectors`` (``ap_run``'s format)."""
    import struct

    vec = harness.read_vectors(vectors, core)
    cfg = eq.default_config() if vec.config is None else eq.config_from_values(core, vec.config)
    init, ticks = eq.python_reference(core, cfg, vec.boot_alarms, vec.inputs)
    head = struct.pack("<IIII", len(ticks), core.outputs.wire_size, core.state.wire_size, 0)
    parts = [harness.OUT_MAGIC, head, core.state.pack(init)]
    for o, s in ticks:
        parts.append(core.outputs.pack(o))
        parts.append(core.state.pack(s))
    return b"".join(parts)


def record_crossing(scale: float = 0.001, seed: int = 1) -> tuple[io.Config, int, list[tuple[int, ...]]]:
    """Run the stand's crossing scenario (``stand/scenarios/crossing.toml``: container ship, linearized
    bank, sea state 4, current, the Oran - Barcelona - La Spezia - Tunis route shortened by ``scale``) and
    record what reached the core: its configuration, boot alarms and the inputs of every tick, as the
    autopilot node's HAL decoded them off the bus.

    A harness tool, not firmware: the only place under firmware/ that imports the stand (lazily), to watch
    the Python core at work in a full stand run."""
    import importlib

    import firmware.node as node

    # imported by name: firmware/ does not depend on the stand (nor does mypy follow it there)
    runner: Any = importlib.import_module("stand.drive")
    sc_mod: Any = importlib.import_module("stand.scenario")

    got: dict[str, object] = {}
    ins: list[tuple[int, ...]] = []
    step, reset = node.core_step, node.core_reset

    def rec_step(cfg: io.Config, st: io.State, inp: io.Inputs, out: io.Outputs) -> None:
        got["cfg"] = cfg
        ins.append(tuple(getattr(inp, n) for n in eq.INPUT_NAMES))
        step(cfg, st, inp, out)

    def rec_reset(cfg: io.Config, st: io.State, boot: int) -> None:
        got["boot"] = boot
        reset(cfg, st, boot)

    sc = sc_mod.load(Path(runner.__file__).resolve().parent / "scenarios" / "crossing.toml")
    sc.duration_scale = scale
    sc.seed = seed
    node.core_step, node.core_reset = rec_step, rec_reset  # type: ignore[assignment]
    try:
        with tempfile.TemporaryDirectory(prefix="crossing_") as tmp:
            runner.run(sc, Path(tmp), runner.RunSetup(progress=False))
    finally:
        node.core_step, node.core_reset = step, reset  # type: ignore[assignment]
    if "cfg" not in got:  # the node stepped without going through firmware.node.core_step
        raise RuntimeError("record_crossing: no tick recorded; the autopilot node must look up "
                           "firmware.node.core_step when it is built (AutopilotNode(step_fn=None))")
    cfg = got["cfg"]
    assert isinstance(cfg, io.Config)
    return cfg, int(got.get("boot", 0)), ins  # type: ignore[call-overload]


def write(core: harness.CCore, crossing_ticks: int = CROSSING_TICKS) -> dict[str, dict[str, object]]:
    VECTORS_DIR.mkdir(exist_ok=True)
    manifest: dict[str, dict[str, object]] = {}
    cfg, boot, ins = record_crossing()
    ins = ins[:crossing_ticks]
    path = VECTORS_DIR / "crossing.apv"
    harness.write_vectors(path, core, ins, eq.py_values(core.config, cfg), boot)
    manifest[path.name] = {
        "ticks": len(ins),
        "source": "stand crossing (crossing.toml, duration scale 0.001)",
        "seed": 1,
        "expected_sha256": hashlib.sha256(expected_bytes(core, path)).hexdigest(),
    }
    for name, source, ticks, seed, kind in SETS:
        rng = random.Random(seed)
        cfg = eq.default_config() if kind == "default" else eq.plain_config(eq.default_config())
        ls = eq.Lockstep(core, cfg)
        ins = []
        for vals in eq.SOURCES[source](rng, ticks, ls):
            ls.step(vals)
            ins.append(vals)
        if ls.result.mismatched_ticks:
            raise RuntimeError(f"{name}: the C core differs from the Python core: {ls.result.first[0]}")
        path = VECTORS_DIR / f"{name}.apv"
        harness.write_vectors(path, core, ins, None if kind == "default" else eq.py_values(core.config, cfg))
        manifest[path.name] = {"ticks": ticks, "source": source, "seed": seed, "config": kind,
                               "expected_sha256": hashlib.sha256(expected_bytes(core, path)).hexdigest()}
        if kind == "plain":
            manifest[path.name]["engaged_switches_plain"] = ls.result.coverage.plain_switches
    MANIFEST.write_text(json.dumps(manifest, indent=2) + "\n", encoding="utf-8")
    return manifest


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m firmware.c.shipped", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="cmd", required=True)
    sub.add_parser("write", help="regenerate vectors/*.apv and manifest.json")
    chk = sub.add_parser("check", help="compare a port's ap_run output file with the Python core")
    chk.add_argument("vectors", type=Path)
    chk.add_argument("output", type=Path)
    args = parser.parse_args(argv)
    core = harness.load()
    if args.cmd == "write":
        for name, row in write(core).items():
            print(f"{name}: {row['ticks']} ticks, expected output sha256 {row['expected_sha256']}")
        return 0
    for p in (args.vectors, args.output):
        if not p.is_file():
            print(f"shipped: error: no such file {p}", file=sys.stderr)
            return 2
    try:
        res = eq.compare_output_file(core, args.vectors, args.output)
    except ValueError as exc:
        print(f"shipped: error: {exc}", file=sys.stderr)
        return 2
    for m in res.first:
        print(m)
    print(f"{args.output}: {res.ticks} ticks, {res.mismatched_ticks} mismatches")
    return 0 if res.mismatched_ticks == 0 else 1


if __name__ == "__main__":
    raise SystemExit(main())
