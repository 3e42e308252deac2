"""The crossing with the autopilot on the MCU beside the Python node (issue 16): `stand crossing --paper
--quick --autopilot pil` (the firmware image on QEMU's Cortex-M4, its SLCAN line bridged onto the stand's
Zenoh bus) and the same crossing with the Python firmware node on the same all-NMEA 2000 wiring and the
paper bank, one after the other; then the two run folders' candump logs compared: every 127245 rudder
order the autopilot sent, byte for byte and in order (the loop is closed: one order off and the ship's
track, and every later frame, differ).

    .venv/bin/python bench/bench_pil_crossing.py [--duration-scale F | --quick] [--leg N] [--out DIR] [--json]
                                                 [--wiring n2k|n0183]

`--wiring n0183`: both on the stand's default wiring instead (heading, rate of turn and speed as NMEA 0183:
the sensor line into the MCU's UART1 through `autopilot pil --nmea`, the tick marker wait).

Last line: `pil crossing: N orders, M mismatches; MCU wall W s (T ticks/s), Python node wall V s`.
Exit 0 with no mismatch, 1 otherwise, 2 on a usage error.
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from bus.logfiles import parse_candump, read_log_text  # noqa: E402
from bus.n2k import ids  # noqa: E402

RUDDER = 127245


def orders(run_dir: Path) -> list[tuple[int, bytes]]:
    """The 127245 frames of the autopilot (source address 20, the firmware's; the plant sends its rudder
    feedback on 127245 from its own address), in the log's order."""
    log = run_dir / "candump.log.gz"
    text = read_log_text(log if log.exists() else run_dir / "candump.log")
    frames = []
    for line in text.splitlines():
        msg = parse_candump(line)
        if msg is not None and msg.is_extended_id and ids.pgn_of(msg.arbitration_id) == RUDDER:
            frames.append((msg.arbitration_id, bytes(msg.data)))
    by_src: dict[int, list[tuple[int, bytes]]] = {}
    for f in frames:
        by_src.setdefault(f[0] & 0xFF, []).append(f)
    return by_src.get(20, [])


def run_crossing(argv: list[str], out: Path, wiring_n2k: bool = True) -> dict[str, Any]:
    from stand import crossing, drive

    p = argparse.ArgumentParser()
    sub = p.add_subparsers()
    crossing.add_parser(sub)
    args = p.parse_args(["crossing", *argv, "--out", str(out), "--no-progress"])
    sc = crossing.scenario_for(args)
    if wiring_n2k:
        sc.wiring = "n2k"  # heading, rate of turn and speed as 127250, 127251, 128259: the MCU's wiring
    setup = drive.RunSetup(title="the crossing, PIL comparison", paper_table=True, notes=[], progress=False)
    return drive.run(sc, out, setup)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration-scale", type=float, metavar="F", help="every segment at F of its length")
    ap.add_argument("--quick", action="store_true", help="the quick crossing (--quick; the default)")
    ap.add_argument("--leg", type=int, choices=(1, 2, 3), help="one leg only")
    ap.add_argument("--out", type=Path, help="keep the two run folders here (python/, pil/)")
    ap.add_argument("--json", action="store_true", help="one JSON object")
    ap.add_argument("--wiring", choices=("n2k", "n0183"), default="n2k",
                    help="n2k: all-NMEA 2000 (default); n0183: the stand's default wiring, NMEA 0183 sensors")
    args = ap.parse_args()
    if args.duration_scale is not None and not 0.0 < args.duration_scale <= 1.0:
        print("bench_pil_crossing: --duration-scale must be in (0, 1]", file=sys.stderr)
        return 2
    argv = ["--paper"]
    argv += ["--duration-scale", str(args.duration_scale)] if args.duration_scale is not None else ["--quick"]
    if args.leg:
        argv += ["--leg", str(args.leg)]
    tmp = tempfile.TemporaryDirectory(prefix="pil-crossing-")
    base = args.out or Path(tmp.name)
    n2k = args.wiring == "n2k"
    py_m = run_crossing(argv, base / "python", wiring_n2k=n2k)
    mcu_m = run_crossing([*argv, "--autopilot", "pil"], base / "pil", wiring_n2k=n2k)
    py_o, mcu_o = orders(base / "python"), orders(base / "pil")
    mism = sum(1 for a, b in zip(py_o, mcu_o, strict=False) if a != b) + abs(len(py_o) - len(mcu_o))
    first = next((i for i, (a, b) in enumerate(zip(py_o, mcu_o, strict=False)) if a != b), None)
    ticks = int(round(float(mcu_m.get("sim_time_s", 0.0)) / 0.1))
    mcu_wall = float(mcu_m["wall_time_s"])
    out = {"orders": len(py_o), "mcu_orders": len(mcu_o), "mismatches": mism, "first_mismatch": first,
           "python_wall_s": round(float(py_m["wall_time_s"]), 1), "mcu_wall_s": round(mcu_wall, 1),
           "sim_time_s": mcu_m.get("sim_time_s"), "ticks": ticks,
           "mcu_ticks_per_s": round(ticks / mcu_wall, 1) if mcu_wall > 0 else None, "args": argv,
           "wiring": args.wiring}
    if args.json:
        print(json.dumps(out))
    else:
        print(f"pil crossing ({' '.join(argv)}, wiring {args.wiring}): {out['orders']} orders, "
              f"{mism} mismatches"
              + (f" (the first at order {first})" if first is not None else "")
              + f"; MCU wall {out['mcu_wall_s']} s ({out['mcu_ticks_per_s']} ticks/s), Python node wall "
              f"{out['python_wall_s']} s")
    tmp.cleanup()
    return 0 if mism == 0 and py_o else 1


if __name__ == "__main__":
    raise SystemExit(main())
