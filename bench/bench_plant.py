"""Benchmark: plant steps per second at h = 0.1 s, side by side with a straightforward pure-Python baseline.

    .venv/bin/python bench/bench_plant.py [--seconds 2]

The baseline `baseline_container` (`plant_emulator.reference.container`, the tests' reference too) is a
line-by-line pure-Python transcription of MSS container.m (with the corrected u_P = u*(...) inflow, its own
rudder and shaft dynamics inside the derivative, constants defined in the function as the MATLAB file does)
integrated with a textbook RK4 on lists. The baseline paper plant is the same kind of transcription of the
first-order Nomoto model with a rate-limited rudder. `Plant.step` runs twice side by side: on the Python
reference objects (`kernel="python"`: sea, gear, engine, sensors as Python objects around the compiled ship
kernel) and on the compiled step (`kernel="compiled"`, `plant_emulator.compiled`: all of it in one numba
call). Both run on one core in this process. The figures are printed; nothing is asserted. Rates are per
second of this process's CPU time, the best of 5 interleaved rounds (baseline and candidates alternate, so
a shared machine's load affects them alike).
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import time

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))

from plant_emulator.reference import container as baseline_container  # noqa: E402
from plant_emulator.reference import nomoto as baseline_nomoto  # noqa: E402
from plant_emulator.reference import rk4 as baseline_rk4  # noqa: E402


# ---- measurement ----------------------------------------------------------------------------------------
def rate_once(fn, seconds: float) -> float:  # type: ignore[no-untyped-def]
    """Calls of fn(k) per second of this process's CPU time, over about `seconds`."""
    n = 0
    t0 = time.process_time()
    while True:
        for _ in range(200):
            fn(n)
            n += 1
        dt = time.process_time() - t0
        if dt >= seconds:
            return n / dt


def rates(fns, seconds: float, rounds: int = 5) -> list[float]:  # type: ignore[no-untyped-def]
    """Best rate of each function over `rounds` interleaved rounds (fair side by side on a shared machine)."""
    best = [0.0] * len(fns)
    for _ in range(rounds):
        for i, fn in enumerate(fns):
            best[i] = max(best[i], rate_once(fn, seconds / rounds))
    return best


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=3.0, help="time per measurement (s)")
    args = ap.parse_args()
    import numpy as np

    from plant_emulator import container as c
    from plant_emulator.nomoto import NomotoShip
    from plant_emulator.plant import Plant, PlantConfig

    h = 0.1
    order = math.radians(5.0)
    rpm = c.rpm_for_speed(7.0)

    x = [7.0, 0, 0, 0, 0, 0, 0, 0, 0, rpm]

    def base_step(k: int) -> None:
        nonlocal x
        x = baseline_rk4(baseline_container, x, [order, rpm], h)

    ship = c.ContainerShip(7.0)
    ship.step(h, order)

    def ship_step(k: int) -> None:
        ship.step(h, order)

    def plants(**cfg):  # type: ignore[no-untyped-def]
        """The same plant on the Python reference objects and on the compiled step (`--kernel`)."""
        return [Plant(PlantConfig(kernel=k, **cfg)) for k in ("python", "compiled")]

    plant_py, plant = plants(model="container", sea="calm")

    def plant_step_py(k: int) -> None:
        plant_py.step(order)

    def plant_step(k: int) -> None:
        plant.step(order)

    plant_sea_py, plant_sea = plants(model="container", sea="rough", current_drift=1.0, seed=1)

    def plant_sea_step_py(k: int) -> None:
        plant_sea_py.step(order)
        plant_sea_py.sensor_readings()

    def plant_sea_step(k: int) -> None:
        plant_sea.step(order)
        plant_sea.sensor_readings()

    s = np.zeros(10)
    s[0], s[9] = 7.0, rpm
    c.run_fixed(s, h, 10, order, rpm / 60)

    def kernel_batch(k: int) -> None:  # counted per 1000 steps below
        c.run_fixed(s, h, 1000, order, rpm / 60)

    xp = [0.0, 0.0, 0.0, 0.0, 0.0]

    def base_paper(k: int) -> None:
        nonlocal xp
        xp = baseline_rk4(baseline_nomoto, xp, [order, 12.75], h)

    paper = NomotoShip()

    def paper_step(k: int) -> None:
        paper.step(h, order)

    from plant_emulator import nomoto

    sp = paper.state.copy()
    nomoto.run_fixed(sp, h, 10, order, 100.0)

    def paper_batch(k: int) -> None:  # counted per 1000 steps below
        nomoto.run_fixed(sp, h, 1000, order, 100.0)

    paper_plant_py, paper_plant = plants(model="paper", sea=5, seed=1)

    def paper_plant_step_py(k: int) -> None:
        paper_plant_py.step(order)
        paper_plant_py.sensor_readings()

    def paper_plant_step(k: int) -> None:
        paper_plant.step(order)
        paper_plant.sensor_readings()

    sec = args.seconds
    fns = [
        base_step,
        ship_step,
        plant_step_py,
        plant_step,
        plant_sea_step_py,
        plant_sea_step,
        kernel_batch,
        base_paper,
        paper_step,
        paper_plant_step_py,
        paper_plant_step,
        paper_batch,
    ]
    (r_base, r_ship, r_plant_py, r_plant, r_plant_sea_py, r_plant_sea, r_batch, r_base_p, r_paper,
     r_paper_plant_py, r_paper_plant, r_paper_batch) = rates(fns, sec)
    r_paper_batch *= 1000
    r_batch *= 1000
    import numba  # noqa: F401  (report the version)

    print(
        f"plant steps per second at h = {h} s, one core (python {sys.version.split()[0]}, "
        f"numba {sys.modules['numba'].__version__}, numpy {np.__version__})"
    )
    print(f"{'what':66} {'steps/s':>12} {'x baseline':>11} {'us/step':>8}")
    rows = [
        ("baseline: pure-Python transcription of container.m + RK4", r_base, r_base),
        ("ContainerShip.step (gear + engine + RK4 kernel)", r_ship, r_base),
        ("Plant.step, container, calm: python objects (reference)", r_plant_py, r_base),
        ("Plant.step, container, calm: compiled step", r_plant, r_base),
        ("Plant.step + sensor_readings, rough sea + current: python objects", r_plant_sea_py, r_base),
        ("Plant.step + sensor_readings, rough sea + current: compiled step", r_plant_sea, r_base),
        ("container kernel run_fixed (compiled loop, no Python per step)", r_batch, r_base),
        ("baseline: pure-Python Nomoto + rate-limited rudder + RK4", r_base_p, r_base_p),
        ("NomotoShip.step (paper plant)", r_paper, r_base_p),
        ("Plant.step + sensor_readings, paper, sea 5: python objects", r_paper_plant_py, r_base_p),
        ("Plant.step + sensor_readings, paper, sea 5: compiled step", r_paper_plant, r_base_p),
        ("paper kernel run_fixed (compiled loop, no Python per step)", r_paper_batch, r_base_p),
    ]
    for name, r, ref in rows:
        print(f"{name:66} {r:12,.0f} {r / ref:10.1f}x {1e6 / r:8.2f}")
    print(f"compiled step / python objects: calm {r_plant / r_plant_py:.1f}x, rough sea + sensors "
          f"{r_plant_sea / r_plant_sea_py:.1f}x, paper plant {r_paper_plant / r_paper_plant_py:.1f}x")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
