"""A fresh process's first `Plant.step`: the numba kernels compiled (an empty cache) and loaded from numba's
on-disk cache, side by side in one run.

    .venv/bin/python bench/bench_jit_cache.py            # 3 alternating pairs of child processes
    .venv/bin/python bench/bench_jit_cache.py --repeat 5

Each child is a new Python that imports the plant, builds a `Plant` (both models) and times its first
`step` (the kernels' compilation or their load from the cache happens on the first call). "cold": the child
gets an empty NUMBA_CACHE_DIR, so numba compiles (what every process paid without a cache); "warm": a
NUMBA_CACHE_DIR that the cold child has filled. NUMBA_CACHE_DIR only moves numba's cache; the in-tree
`__pycache__` is not used while it is set. Printed: the median wall and CPU of import + first step per path.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent

CHILD = r"""
import json, resource, time
t0 = time.perf_counter(); c0 = time.process_time()
from plant_emulator.plant import Plant, PlantConfig
t1 = time.perf_counter()
out = {"import_s": t1 - t0}
for model in ("container", "paper"):
    p = Plant(PlantConfig(model=model))
    t2 = time.perf_counter()
    p.step(rudder_order=0.1)
    out[model + "_first_step_s"] = time.perf_counter() - t2
    t3 = time.perf_counter()
    p.step(rudder_order=0.1)
    out[model + "_second_step_s"] = time.perf_counter() - t3
out["total_wall_s"] = time.perf_counter() - t0
out["total_cpu_s"] = time.process_time() - c0
print(json.dumps(out))
"""


def child(cache_dir: str) -> dict[str, float]:
    env = dict(os.environ, NUMBA_CACHE_DIR=cache_dir)
    res = subprocess.run([sys.executable, "-c", CHILD], env=env, cwd=ROOT, capture_output=True, text=True,
                         check=True)
    return json.loads(res.stdout.strip().splitlines()[-1])  # type: ignore[no-any-return]


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    runs: dict[str, list[dict[str, float]]] = {"cold": [], "warm": []}
    for _ in range(args.repeat):
        with tempfile.TemporaryDirectory(prefix="nbcache-") as d:
            runs["cold"].append(child(d))  # an empty cache: compiles, and fills it
            runs["warm"].append(child(d))  # the cache the cold child filled
    keys = ("import_s", "container_first_step_s", "paper_first_step_s", "container_second_step_s",
            "total_wall_s", "total_cpu_s")
    print(f"{'median of ' + str(args.repeat):<24}" + "".join(f"{k:>24}" for k in keys))
    for name, rs in runs.items():
        print(f"{name:<24}" + "".join(f"{statistics.median(r[k] for r in rs):>24.4f}" for k in keys))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
