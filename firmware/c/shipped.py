"""The shipped vectors (``firmware/c/vectors/``): generate them, and check a port's output against them.

Each ``NAME.apv`` is an input-vector file for ``ap_run`` (default configuration, the C build's
``gen/ap_tables.h``); ``manifest.json`` gives, per file, the ticks and the SHA-256 of the output file the
Python core produces over it (``ap_run``'s output format: state after reset, then outputs and state per tick,
wire form). A port that writes the same bytes is bit-exact with the Python core on those vectors:

    ap_run vectors/closed_loop.apv out.bin && sha256sum out.bin     # compare with manifest.json
    python -m firmware.c.shipped check vectors/closed_loop.apv out.bin   # or let Python say where it differs
    python -m stand.c_vectors write                                    # regenerate (after a core change)

Regenerating needs a stand crossing for ``crossing.apv``: that recorder is a stand tool
(``stand/c_vectors.py``); ``python -m firmware.c.shipped write`` alone keeps crossing.apv's inputs.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import random
import sys
from pathlib import Path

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
    ("trial", "trial", 7000, 157, "default"),  # sea trials (MODE_TRIAL): a whole one, and aborts
    ("nav", "nav", 8000, 13, "default"),  # NAV mode (track control): every NAV alarm, position lost, the end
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


#: a recorded crossing: (configuration in the C record's wire order, boot alarms, inputs per tick)
Recorded = tuple[tuple[int, ...], int, list[tuple[int, ...]]]


def write(core: harness.CCore, crossing: Recorded | None = None,
          crossing_ticks: int = CROSSING_TICKS) -> dict[str, dict[str, object]]:
    """Regenerate the vectors and the manifest. ``crossing``: the inputs a stand crossing brought to the
    core (``python -m stand.c_vectors write`` records them and calls this); None keeps the inputs of the
    ``crossing.apv`` already there (the stand is not imported from firmware/)."""
    VECTORS_DIR.mkdir(exist_ok=True)
    manifest: dict[str, dict[str, object]] = {}
    path = VECTORS_DIR / "crossing.apv"
    if crossing is None:
        if not path.is_file():
            raise FileNotFoundError(f"{path}: record it first (python -m stand.c_vectors write)")
        vec = harness.read_vectors(path, core)
        if vec.config is None:
            raise ValueError(f"{path}: a recorded crossing carries its configuration")
        crossing = (vec.config, vec.boot_alarms, vec.inputs)
    cfg_vals, boot, ins = crossing
    ins = ins[:crossing_ticks]
    harness.write_vectors(path, core, ins, cfg_vals, boot)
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
    sub.add_parser("write", help="regenerate vectors/*.apv and manifest.json (crossing.apv's inputs kept: "
                                 "python -m stand.c_vectors write records them anew)")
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
