"""The container model's steady-running solutions cached from one start to the next (issue 17 item 2):
the same floats as solving, keyed on the model, and a start with them cached imports no solver."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from plant_emulator import container as c

ROOT = Path(__file__).resolve().parents[2]

_START = r"""
import json, sys
import plant_emulator.container as c
from plant_emulator.plant import Plant, PlantConfig
p = Plant(PlantConfig(model="container", speed=7.0))
t = c.speed_table()
print(json.dumps({"scipy_optimize": "scipy.optimize" in sys.modules, "rpm": p.engine.rpm_order,
                  "speeds": [float(x) for x in t.speed_points], "path": str(c.SOLVED.path)}))
"""


def _start(folder: Path | str) -> dict:
    env = dict(os.environ, STAND_SOLVED_CACHE=str(folder))
    out = subprocess.run([sys.executable, "-c", _START], cwd=ROOT, env=env, capture_output=True, text=True,
                         timeout=300, check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])  # type: ignore[no-any-return]


def test_cached_solutions_are_the_solvers_floats(tmp_path: Path) -> None:
    first = _start(tmp_path)  # solves and writes the cache
    files = list(tmp_path.glob("container-solved-*.json"))
    assert len(files) == 1 and c.SolvedCache.key() in files[0].name
    second = _start(tmp_path)  # reads it
    assert second["path"] == str(files[0])
    assert second["rpm"] == first["rpm"] == c._solve_rpm_for_speed(7.0)
    solved = [c._solve_steady_speed(float(n)) for n in np.arange(5.0, c.N_MAX_RPM + 0.5, 1.0)]
    assert second["speeds"] == first["speeds"] == solved  # bit for bit
    off = _start("0")
    assert off["rpm"] == first["rpm"] and off["speeds"] == first["speeds"]


def test_a_start_with_the_solutions_cached_needs_no_solver(tmp_path: Path) -> None:
    _start(tmp_path)
    assert _start(tmp_path)["scipy_optimize"] is False
    assert _start("0")["scipy_optimize"] is True  # without the cache: brentq, as before


def test_another_model_misses_the_cache(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    _start(tmp_path)
    (f,) = tmp_path.glob("container-solved-*.json")
    data = json.loads(f.read_text())
    data["rpm_for_speed"] = {k: 1.0 for k in data["rpm_for_speed"]}  # a wrong value under this key
    f.write_text(json.dumps(data))
    assert _start(tmp_path)["rpm"] == 1.0  # read from the file (the key is the model's)
    monkeypatch.setattr(c.SolvedCache, "key", staticmethod(lambda: "another-model"))
    cache = c.SolvedCache()
    monkeypatch.setenv("STAND_SOLVED_CACHE", str(tmp_path))
    assert cache.get("rpm_for_speed", 7.0, c._solve_rpm_for_speed) == c._solve_rpm_for_speed(7.0)
