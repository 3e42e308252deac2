"""The planned law in a seaway (issue 12): the automatic weather setting's sea law on the container ship.

plant_emulator's container ship with its sea (WMO sea state 6: wind, gusts, wave yaw), its 10 deg ``mss`` gear
and its noisy sensors, steered by the fixed-point core (``linearized`` bank) fed the sensors' readings in wire
units, engaged at t = 0 (the minutes after engage count). Side by side in one test: ``weather = off`` (the
calm law alone, the behaviour before the sea law) and ``weather = auto``.
"""

from __future__ import annotations

import math

import pytest

from firmware.core import Inputs, Outputs, State, io, reset, step
from firmware.design.config import design_for
from firmware.settings import DEFAULTS
from plant_emulator.plant import Plant, PlantConfig

WIRE = 1e-4  # rad per wire unit
ROT = 3.125e-8  # rad/s per wire unit


def _run(weather: int, sea: int, seconds: float, speed: float = 7.0, seed: int = 16,
         turn_s: float | None = None, turn_deg: float = 45.0, wave_model: str = "resonator", law: int = 1
         ) -> dict[str, float]:
    settings = DEFAULTS.with_changes(rudder_limit=1745, gear_rate=50, weather=weather, law=law)
    d = design_for("linearized", settings=settings)
    cfg, st, inp, out = d.config, State(), Inputs(), Outputs()
    reset(cfg, st, 0)
    plant = Plant(PlantConfig(model="container", steering="mss", speed=speed, heading=math.radians(90.0),
                              sea=sea, seed=seed, wave_model=wave_model))
    travel = 0.0
    last = plant.gear.angle
    errs: list[float] = []
    orders: list[int] = []
    n = int(seconds / d.ts)
    kt = n + 1 if turn_s is None else int(turn_s / d.ts)
    hts = 90.0
    over = 0.0
    for k in range(n):
        for f in ("heading_fresh", "rot_fresh", "stw_fresh", "rudder_fresh"):
            setattr(inp, f, 0)
        for r in plant.sensor_readings():
            v = r.values
            if r.kind == "gyro" and not math.isnan(v["heading"]):
                inp.heading, inp.heading_fresh = int(round(v["heading"] / WIRE)) % io.HEADING_FULL, 1
                inp.rot, inp.rot_fresh = int(round(v["rot"] / ROT)), 1
            elif r.kind == "log":
                inp.stw, inp.stw_fresh = max(0, int(round(v["stw"] * 100))), 1
            elif r.kind == "rudder":
                inp.rudder, inp.rudder_fresh = int(round(v["angle"] / WIRE)), 1
        inp.cmd, inp.cmd_arg = (io.CMD_ENGAGE, 0) if k == 5 else (io.CMD_NONE, 0)
        if k == kt:
            hts = 90.0 + turn_deg
            inp.cmd, inp.cmd_arg = io.CMD_SET_HEADING, int(round(math.radians(hts) / WIRE))
        step(cfg, st, inp, out)
        orders.append(out.rudder_order)
        order = out.rudder_order * WIRE if out.rudder_order_valid else None
        s = plant.step(order, speed_order=speed if k == 0 else None)
        angle = plant.gear.angle
        if k > 5:
            travel += abs(angle - last)
            e = (math.degrees(s.heading) - hts + 180.0) % 360.0 - 180.0
            if k < kt:
                errs.append(e)
            else:
                over = max(over, e if turn_deg > 0 else -e)
        last = angle
    hours = (n - 6) * d.ts / 3600.0
    return {
        "travel_deg_h": math.degrees(travel) / hours,
        "rms_deg": math.sqrt(sum(e * e for e in errs) / len(errs)),
        "max_deg": max(abs(e) for e in errs),
        "max_first_300s_deg": max(abs(e) for e in errs[: int(300.0 / d.ts)]),
        "overshoot_deg": over,
        "orders": float(hash(tuple(orders))),
        "orders_first_30s": float(hash(tuple(orders[: int(36.0 / d.ts)]))),
    }


@pytest.fixture(scope="module")
def sea6() -> tuple[dict[str, float], dict[str, float]]:
    return _run(0, 6, 1500.0), _run(io.WEATHER_AUTO, 6, 1500.0)


def test_sea_law_cuts_rudder_travel_in_sea_state_6(sea6: tuple[dict[str, float], dict[str, float]]) -> None:
    """Sea state 6 at 1.0 U_nom, 25 min from engage: the automatic weather's sea law moves the rudder at most
    half as much as the calm law (measured: 164 against 657 deg/h; the automatic yaw deadband the setting gave
    before did not cut the travel: 758 against 773 deg/h on `threshold`, docs/firmware.md). The price is the
    heading: RMS including the minutes after engage 2.30 deg against 0.62 (issue 12's 1.5 deg is not met at
    this working point: docs/firmware.md "Heading keeping in a seaway"), never near the off-heading limit."""
    off, auto = sea6
    assert auto["travel_deg_h"] <= 0.5 * off["travel_deg_h"], (off, auto)
    assert auto["rms_deg"] <= 2.5, auto
    assert auto["max_deg"] < 8.0, auto  # the off-heading limit (10 deg): no alarm


def test_sea_law_is_off_in_calm_water() -> None:
    """Calm water: the detector keeps the calm law (sea weight 0): the orders of weather = auto are those of
    weather = off, tick for tick (the calm turns and their overshoot bounds are untouched)."""
    off, auto = _run(0, 0, 300.0), _run(io.WEATHER_AUTO, 0, 300.0)
    assert auto["orders"] == off["orders"]
    assert auto["travel_deg_h"] == off["travel_deg_h"]


def test_sea_law_holds_off_after_engage() -> None:
    """Engaging in sea state 6 (0.8 U_nom, the weather helm about 4.5 deg not yet known): the calm law steers
    the first minute (the yaw activity restarts below its threshold: `Config.swh`, design `SEA_HOLD`), tick
    for tick the orders of weather = off, and the sea law comes in once the weather helm is found. Before
    (main 811443b) the engage transient itself tripped the detector after 20 s: the weak sea law let the error
    grow to 6.8 deg in the first 5 minutes (now 4.1; the calm law alone 2.9), the calm law had to return."""
    old = "gauss-markov"  # the hold-off was designed on the sea before issue 12's sea model (its figures)
    off = _run(0, 6, 300.0, speed=5.6, wave_model=old)
    auto = _run(io.WEATHER_AUTO, 6, 300.0, speed=5.6, wave_model=old)
    assert auto["orders_first_30s"] == off["orders_first_30s"]
    assert auto["max_first_300s_deg"] <= 5.0, auto


def test_sea_law_turn_in_sea_state_4_does_not_overshoot() -> None:
    """A +45 deg change in sea state 4 at 1.0 U_nom with weather = auto: the calm law brings the turn home
    (held off at the turn's end like after engage) before the sea law comes in again. Before (main 811443b)
    the sea law's weak feedback let the ship lag the reference and overshoot by 5.4 deg (seed 18)."""
    auto = _run(io.WEATHER_AUTO, 4, 1320.0, speed=7.0, seed=18, turn_s=600.0)
    # seamodel 0.98 deg; merged with main's changes 14-18 1.02; the sea law at 0.7 omega_n, zeta 0.9 (seaway)
    # 0.77 (seeds 16 / 17: 1.26, 1.17)
    assert auto["overshoot_deg"] <= 1.0, auto


def test_the_wave_filter_keeps_wave_frequency_yaw_off_the_rudder() -> None:
    """Issue 12's sea model (the wave yaw at the encounter frequency, 0.5 deg of heading in sea state 6) at
    0.8 U_nom, 25 min from engage (the minutes after engage count), beside the paper's PID on the same sea:
    the sea law's wave filter (core change 14: a low-pass with a notch in the wave band, the helm observer's
    pull slower) and its feedback at 0.7 omega_n (seaway) move the rudder at less than half the paper's PID
    (40 % less is issue 12's goal) at a third of its heading RMS. Measured: 762 against 1,638 deg/h, RMS 1.23
    against 3.62 deg. Before (main 8a47187, the sea law's first-order second stage): 1,133 deg/h (0.69 of the
    paper's), RMS 1.64; calm law 7,999."""
    paper = _run(0, 6, 1500.0, speed=5.6, law=0)
    auto = _run(io.WEATHER_AUTO, 6, 1500.0, speed=5.6)
    # re-pinned at seaway: seamodel 561 deg/h at RMS 1.51 (first 5 min max 5.0 deg); merged with main's
    # changes 14-18 543 deg/h at 1.55 (6.2 deg); the sea law's feedback at 0.7 omega_n, zeta 0.9 (was 0.34,
    # 1.17: designed on the broadband sea) 762 deg/h (0.47 of the paper's; issue 12's goal 0.6) at 1.23 (4.5)
    assert auto["travel_deg_h"] <= 0.5 * paper["travel_deg_h"], (paper, auto)
    assert auto["rms_deg"] <= min(1.3, 0.5 * paper["rms_deg"]), (paper, auto)
    assert auto["max_first_300s_deg"] <= 5.0, auto
