"""The stand's tools for the C port's vectors: record what reached the autopilot core in a stand crossing.

A harness tool that runs the stand, so it lives in the stand (firmware/ never imports the stand): it runs
``stand/scenarios/crossing.toml`` (container ship, linearized bank, sea state 4, current, the Oran -
Barcelona - La Spezia - Tunis route shortened by the duration scale) with a step-function hook
(``StandConfig.core_hook``) that records the configuration, the boot alarms and the inputs of every tick,
as the autopilot node's HAL decoded them off the bus, and writes them as an ``ap_run`` vector file.

    python -m stand.c_vectors record FILE.apv   # a whole crossing (scale 0.001, about 46,000 ticks)
    python -m firmware.c.equivalence --ticks 1000000 --vectors FILE.apv   # the C port over it, tick by tick
    python -m stand.c_vectors write             # regenerate firmware/c/vectors/ (after a core change)
"""

from __future__ import annotations

import argparse
import functools
import sys
import tempfile
from pathlib import Path

from firmware.c import equivalence as eq
from firmware.c import harness, shipped
from firmware.core import io
from firmware.node import StepFn
from stand import drive
from stand import scenario as S

CROSSING = Path(__file__).resolve().parent / "scenarios" / "crossing.toml"


class CoreRecorder:
    """A `StandConfig.core_hook`: the step function it returns records each tick's inputs, then steps."""

    def __init__(self) -> None:
        self.config: io.Config | None = None
        self.boot_alarms = 0
        self.inputs: list[tuple[int, ...]] = []

    def __call__(self, step: StepFn, config: io.Config, boot_alarms: int) -> StepFn:
        self.config, self.boot_alarms = config, boot_alarms
        names, ins = eq.INPUT_NAMES, self.inputs

        def recording_step(cfg: io.Config, st: io.State, inp: io.Inputs, out: io.Outputs) -> None:
            ins.append(tuple(getattr(inp, n) for n in names))
            step(cfg, st, inp, out)

        return recording_step


def record_crossing(scale: float = 0.001, seed: int = 1) -> tuple[io.Config, int, list[tuple[int, ...]]]:
    """The crossing's configuration, boot alarms and the inputs of every tick that reached the core."""
    sc = S.load(CROSSING)
    sc.duration_scale = scale
    sc.seed = seed
    sc.core = "python"  # the closed loop on the reference core: the C port is what the vectors check
    rec = CoreRecorder()
    with tempfile.TemporaryDirectory(prefix="crossing_") as tmp:
        drive.run(sc, Path(tmp), drive.RunSetup(
            progress=False, stand_factory=functools.partial(drive.make_stand, core_hook=rec)))
    if rec.config is None or not rec.inputs:
        raise RuntimeError("record_crossing: the autopilot core stepped no tick")
    return rec.config, rec.boot_alarms, rec.inputs


def recorded(core: harness.CCore, scale: float = 0.001, seed: int = 1) -> shipped.Recorded:
    """`record_crossing` in the C records' wire order (`shipped.write`'s and the vector file's form)."""
    cfg, boot, ins = record_crossing(scale, seed)
    return eq.py_values(core.config, cfg), boot, ins


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m stand.c_vectors", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="cmd", required=True)
    rec = sub.add_parser("record", help="record a stand crossing as an ap_run vector file")
    rec.add_argument("output", type=Path, help="the vector file to write (FILE.apv)")
    rec.add_argument("--scale", type=float, default=0.001, help="route duration scale (default 0.001)")
    rec.add_argument("--seed", type=int, default=1, help="scenario seed (default 1)")
    sub.add_parser("write", help="record the crossing and regenerate firmware/c/vectors/ and the manifest")
    args = parser.parse_args(argv)
    if args.cmd == "record" and not 0 < args.scale <= 1:
        print("c_vectors: error: --scale must be in (0, 1]", file=sys.stderr)
        return 2
    core = harness.load()
    if args.cmd == "record":
        cfg_vals, boot, ins = recorded(core, args.scale, args.seed)
        n = harness.write_vectors(args.output, core, ins, cfg_vals, boot)
        print(f"{args.output}: {n} ticks recorded")
        return 0
    for name, row in shipped.write(core, recorded(core)).items():
        print(f"{name}: {row['ticks']} ticks, expected output sha256 {row['expected_sha256']}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
