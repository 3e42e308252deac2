"""The plant's numba kernels are cached on disk: a new process loads them (no compilation); without a
writable cache directory they still compile (plant_emulator/_jit.py)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numba.core.caching as caching

from plant_emulator import _jit

ROOT = Path(__file__).resolve().parents[2]

# one plant step per model; then per kernel that ran, numba's cache hits and misses in this process
CHILD = r"""
import json
from plant_emulator import compiled, container
from plant_emulator.plant import Plant, PlantConfig
a = Plant(PlantConfig(model="container")).step(rudder_order=0.1)
b = Plant(PlantConfig(model="paper")).step(rudder_order=0.1)
out = {}
for mod in (compiled, container):
    for name, f in vars(mod).items():
        st = getattr(f, "stats", None)
        if st is not None and getattr(f, "signatures", None):
            out[mod.__name__ + "." + name] = [sum(st.cache_hits.values()), sum(st.cache_misses.values())]
print(json.dumps({"kernels": out, "state": [repr(x) for x in (*a, *b)]}))
"""


def _child(cache_dir: Path) -> dict:
    env = dict(os.environ, NUMBA_CACHE_DIR=str(cache_dir))
    res = subprocess.run([sys.executable, "-c", CHILD], env=env, cwd=ROOT, capture_output=True, text=True,
                         check=True, timeout=600)
    return json.loads(res.stdout.strip().splitlines()[-1])


def test_a_new_process_loads_the_kernels_from_the_cache(tmp_path):
    cold = _child(tmp_path)  # an empty cache directory: compiles and fills it
    assert any(tmp_path.rglob("*.nbi")), "nothing was cached"
    warm = _child(tmp_path)
    assert warm["kernels"] and "plant_emulator.compiled.step" in warm["kernels"]
    for name, (hits, misses) in warm["kernels"].items():
        assert hits >= 1 and misses == 0, (name, hits, misses)
    assert warm["state"] == cold["state"]  # the cached machine code steps bit for bit the same


def test_no_writable_cache_directory_still_compiles(monkeypatch):
    monkeypatch.setattr(caching.CacheImpl, "_locator_classes", [])  # no locator finds a directory

    def twice(x: float) -> float:
        return 2.0 * x

    f = _jit.njit(twice)  # numba alone: RuntimeError "cannot cache function ...: no locator available"
    assert f(1.5) == 3.0
