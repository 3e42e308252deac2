"""The run folder's size and write cost: `--logs plain` against `--logs gz` in one run, and the gzip level.

    .venv/bin/python bench/bench_run_folder.py                        # a crossing at --duration-scale 0.02
    .venv/bin/python bench/bench_run_folder.py --duration-scale 0.01  # shorter
    .venv/bin/python bench/bench_run_folder.py --levels-only          # the zlib levels on a plain log only

Runs `stand crossing --duration-scale S --logs plain` and `--logs gz` one after the other (same seed, so the
same frames), prints for each the wall time, the CPU time of the process, the size of candump.log[.gz],
nmea0183.log[.gz] and of the whole folder, and the whole folder extrapolated to the default crossing (the
bytes per simulated second times the default crossing's 102.8 h; the goal is <= 400 MB). `--repeat N` runs
the pair N times, alternating, and keeps the fastest of each (the machine's load varies). Then compresses
the plain logs with zlib at levels 1, 3, 6 and 9 (gzip wrapper, 1 MB chunks as the writer thread does):
seconds of CPU and the size at each level, the figures that chose `bus.logfiles.GZIP_LEVEL`.
"""

from __future__ import annotations

import argparse
import json
import resource
import subprocess
import sys
import tempfile
import time
import zlib
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
STAND = str(ROOT / ".venv" / "bin" / "stand")
MB = 1e6
GOAL_MB = 400.0
#: the default crossing's simulated time (102.8 h, docs/stand.md "Speed"); a shortened crossing's turns and
#: speed changes do not shrink with the route, so the run's bytes per simulated second are extrapolated
FULL_SIM_S = 102.8 * 3600


def folder_bytes(d: Path) -> int:
    return sum(p.stat().st_size for p in d.rglob("*") if p.is_file())


def run_crossing(out: Path, scale: float, logs: str) -> dict[str, float]:
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    res = subprocess.run(
        [STAND, "crossing", "--duration-scale", str(scale), "--logs", logs, "--out", str(out), "--json",
         "--no-progress"],
        capture_output=True, text=True, check=False,
    )
    wall = time.perf_counter() - t0
    if res.returncode != 0:
        sys.exit(f"stand crossing --logs {logs}: exit {res.returncode}: {res.stderr.strip()[-300:]}")
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    metrics = json.loads(res.stdout)
    sfx = ".gz" if logs == "gz" else ""
    return {
        "wall_s": wall,
        "cpu_s": (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime),
        "sim_s": float(metrics["sim_time_s"]),
        "candump_b": (out / f"candump.log{sfx}").stat().st_size,
        "nmea_b": (out / f"nmea0183.log{sfx}").stat().st_size,
        "folder_b": folder_bytes(out),
    }


def levels(paths: list[Path]) -> list[tuple[int, float, int, int]]:
    """(level, CPU seconds, bytes in, bytes out) of gzip-compressing the files in 1 MB chunks."""
    rows = []
    for level in (1, 3, 6, 9):
        n_in = n_out = 0
        cpu = 0.0
        for p in paths:
            z = zlib.compressobj(level, zlib.DEFLATED, 31)
            with p.open("rb") as fh:
                while chunk := fh.read(1 << 20):
                    t0 = time.process_time()
                    n_out += len(z.compress(chunk))
                    cpu += time.process_time() - t0
                    n_in += len(chunk)
            t0 = time.process_time()
            n_out += len(z.flush())
            cpu += time.process_time() - t0
        rows.append((level, cpu, n_in, n_out))
    return rows


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration-scale", type=float, default=0.02, help="the crossing's scale (default 0.02)")
    ap.add_argument("--levels-only", action="store_true", help="only the zlib levels (one plain run)")
    ap.add_argument("--repeat", type=int, default=1, help="run the plain/gz pair N times (default 1)")
    args = ap.parse_args()
    if not 0 < args.duration_scale <= 1:
        print("bench_run_folder: --duration-scale must be in (0, 1]", file=sys.stderr)
        return 2
    scale = args.duration_scale
    with tempfile.TemporaryDirectory() as tmp:
        plain_dir, gz_dir = Path(tmp) / "plain", Path(tmp) / "gz"
        runs: dict[str, dict[str, float]] = {}
        for _ in range(max(1, args.repeat)):
            for logs, d in (("plain", plain_dir), ("gz", gz_dir)):
                if logs == "gz" and args.levels_only:
                    continue
                r = run_crossing(d, scale, logs)
                best = runs.setdefault(logs, r)
                best["wall_s"] = min(best["wall_s"], r["wall_s"])
                best["cpu_s"] = min(best["cpu_s"], r["cpu_s"])
        sim = runs["plain"]["sim_s"]
        print(f"stand crossing --duration-scale {scale:g}: sim {sim:.0f} s (the default crossing: "
              f"{FULL_SIM_S:.0f} s, x{FULL_SIM_S / sim:.1f}); best of {max(1, args.repeat)}")
        for name, r in runs.items():
            full = r["folder_b"] * FULL_SIM_S / sim / MB
            print(f"  --logs {name:5s}: wall {r['wall_s']:6.1f} s  cpu {r['cpu_s']:6.1f} s  "
                  f"candump {r['candump_b'] / MB:7.2f} MB  nmea0183 {r['nmea_b'] / MB:6.2f} MB  "
                  f"folder {r['folder_b'] / MB:7.2f} MB  -> default crossing ~{full:6.0f} MB "
                  f"({'meets' if full <= GOAL_MB else 'misses'} <= {GOAL_MB:.0f} MB)")
        if "gz" in runs:
            p, g = runs["plain"], runs["gz"]
            print(f"  gz/plain: logs {(g['candump_b'] + g['nmea_b']) / (p['candump_b'] + p['nmea_b']):.3f}  "
                  f"folder {g['folder_b'] / p['folder_b']:.3f}  wall {g['wall_s'] / p['wall_s']:.3f}  "
                  f"cpu {g['cpu_s'] / p['cpu_s']:.3f}")
        print("zlib level on the plain logs (1 MB chunks, gzip wrapper; CPU of compression alone):")
        for level, cpu, n_in, n_out in levels([plain_dir / "candump.log", plain_dir / "nmea0183.log"]):
            print(f"  level {level}: {cpu:6.2f} s CPU ({n_in / MB / max(cpu, 1e-9):6.1f} MB/s)  "
                  f"{n_out / MB:7.2f} MB ({n_out / n_in:.3f} of {n_in / MB:.2f} MB)  -> default crossing "
                  f"logs ~{n_out * FULL_SIM_S / sim / MB:5.0f} MB, ~{cpu * FULL_SIM_S / sim:5.0f} s CPU")
    return 0


if __name__ == "__main__":
    sys.exit(main())
