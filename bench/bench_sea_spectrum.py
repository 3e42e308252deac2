"""What the emulated sea gives the autopilot's sensors (issue 12: a wave filter only helps if it removes the
band where the wave yaw is). Prints, per sea state and for both wave models side by side (`resonator`, the
default since issue 12's sea model, and the old `gauss-markov`), the wave yaw moment's statistics measured
from `plant_emulator.sea.Sea` (Welch) for the container ship at 7 m/s in beam seas: its standard deviation,
the peak of its spectrum, the share of its variance above 0.3 rad/s and per band (the old model's analytic
Gauss-Markov shares beside), the encounter frequencies of the sea (head, beam and following seas at the
working points' speeds), the gyro's noise, and with `--closed-loop` the band of the rudder's motion and of the
heading error when the core steers the container ship in sea state 6 (weather off and auto, both seas).

    .venv/bin/python bench/bench_sea_spectrum.py [--hours 4] [--closed-loop] [--json]
"""

from __future__ import annotations

import argparse
import json
import math
from typing import Any

import numpy as np

from plant_emulator.sea import SEA_STATES, WAVE_MODELS, Sea, encounter_frequency, peak_frequency

BANDS = (0.0, 0.01, 0.03, 0.1, 0.3, 1.0, 100.0)  # rad/s
SPEEDS = (3.5, 5.6, 7.0, 8.4)  # m/s: the linearized bank's working points 1-3 and U_nom
G = 9.81
# the wave moment's rudder equivalent: 1.5 MN m is about 0.5 deg of rudder at 7 m/s (plant_emulator/sea.py),
# the rudder's yaw moment growing with the square of the speed
MNM_PER_DEG_AT_7 = 3.0e6


def _share(f: np.ndarray, p: np.ndarray) -> list[float]:
    w = 2.0 * math.pi * f
    tot = float(np.trapezoid(p, f))
    out = []
    for lo, hi in zip(BANDS[:-1], BANDS[1:], strict=True):
        m = (w >= lo) & (w < hi)
        out.append(round(float(np.trapezoid(p[m], f[m])) / tot, 3) if m.sum() > 1 else 0.0)
    return out


def gm_share(tc: float) -> list[float]:
    """The share of a first-order Gauss-Markov process's variance per band: (2/pi) atan(w Tc) below w."""
    cdf = [2.0 / math.pi * math.atan(w * tc) for w in BANDS]
    return [round(b - a, 3) for a, b in zip(cdf[:-1], cdf[1:], strict=True)]


def wave_moment(state: int, hours: float, model: str = WAVE_MODELS[0], h: float = 0.1, u: float = 7.0
                ) -> dict[str, Any]:
    """The wave yaw moment of `Sea` (`model`) sampled at h for `hours`, the container ship at u m/s in beam
    seas (heading 090, the waves from 000): its standard deviation, spectral peak, share above 0.3 rad/s,
    band shares (Welch)."""
    from scipy.signal import welch

    sea = Sea(state, seed=1, wave_model=model)
    n = int(hours * 3600.0 / h)
    x = np.empty(n)
    psi = math.pi / 2.0
    for k in range(n):
        sea.loads(h, u, 0.0, psi)
        x[k] = sea.wave_moment
    f, p = welch(x, fs=1.0 / h, nperseg=1 << 14)
    w = 2.0 * math.pi * f
    above = w >= 0.3
    return {"std_MNm": round(float(x.std()) / 1e6, 2), "peak_rad_s": round(float(w[int(np.argmax(p))]), 3),
            "share_above_0.3": round(float(np.trapezoid(p[above], f[above]) / np.trapezoid(p, f)), 3),
            "share": _share(f, p)}


def encounter(hs: float, u: float) -> dict[str, float]:
    """The sea's peak frequency (Pierson-Moskowitz, `plant_emulator.sea.peak_frequency`) and its encounter
    frequency in head, beam and following seas at speed u (rad/s; the resonator's, held at 0.3 or above)."""
    w0 = peak_frequency(hs)
    return {"peak": round(w0, 3), "head": round(encounter_frequency(w0, u, math.pi), 3),
            "beam": round(encounter_frequency(w0, u, math.pi / 2), 3),
            "following": round(encounter_frequency(w0, u, 0.0), 3)}


def closed_loop(weather: int, seconds: float = 1500.0, model: str = WAVE_MODELS[0]) -> dict[str, Any]:
    """The core steering the container ship in sea state 6 at 5.6 m/s (no bus): the band shares of the rudder
    rate's and the heading error's variance after the first 300 s, the rudder travel and the heading RMS."""
    from scipy.signal import welch

    from firmware.core import Inputs, Outputs, State, io, reset, step
    from firmware.design.config import design_for
    from firmware.settings import DEFAULTS
    from plant_emulator.plant import Plant, PlantConfig

    settings = DEFAULTS.with_changes(rudder_limit=1745, gear_rate=50, weather=weather)
    d = design_for("linearized", settings=settings)
    cfg, st, inp, out = d.config, State(), Inputs(), Outputs()
    reset(cfg, st, 0)
    plant = Plant(PlantConfig(model="container", steering="mss", speed=5.6, heading=math.radians(90.0), sea=6,
                              seed=16, wave_model=model))
    n = int(seconds / d.ts)
    rud, err, rot = np.empty(n), np.empty(n), np.empty(n)
    for k in range(n):
        for fl in ("heading_fresh", "rot_fresh", "stw_fresh", "rudder_fresh"):
            setattr(inp, fl, 0)
        for r in plant.sensor_readings():
            v = r.values
            if r.kind == "gyro" and not math.isnan(v["heading"]):
                inp.heading, inp.heading_fresh = int(round(v["heading"] / 1e-4)) % io.HEADING_FULL, 1
                inp.rot, inp.rot_fresh = int(round(v["rot"] / 3.125e-8)), 1
            elif r.kind == "log":
                inp.stw, inp.stw_fresh = max(0, int(round(v["stw"] * 100))), 1
            elif r.kind == "rudder":
                inp.rudder, inp.rudder_fresh = int(round(v["angle"] / 1e-4)), 1
        inp.cmd, inp.cmd_arg = (io.CMD_ENGAGE, 0) if k == 5 else (io.CMD_NONE, 0)
        step(cfg, st, inp, out)
        order = out.rudder_order * 1e-4 if out.rudder_order_valid else None
        s = plant.step(order, speed_order=5.6 if k == 0 else None)
        rud[k] = plant.gear.angle
        err[k] = math.radians((math.degrees(s.heading) - 90.0 + 180.0) % 360.0 - 180.0)
        rot[k] = s.rot
    m = slice(int(300.0 / d.ts), n)
    dr = np.diff(rud[m]) / d.ts
    f1, p1 = welch(dr, fs=1.0 / d.ts, nperseg=4096)
    f2, p2 = welch(err[m], fs=1.0 / d.ts, nperseg=8192)
    f3, p3 = welch(rot[m], fs=1.0 / d.ts, nperseg=4096)
    return {
        "rudder_rate_share": _share(f1, p1), "heading_error_share": _share(f2, p2),
        "yaw_rate_share": _share(f3, p3),
        "travel_deg_h": round(math.degrees(float(np.abs(np.diff(rud[m])).sum())) * 3600.0 / (seconds - 300)),
        "heading_rms_deg": round(math.degrees(float(np.sqrt(np.mean(err[m] ** 2)))), 2),
    }


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--hours", type=float, default=4.0, help="hours of wave moment per sea state (default 4)")
    ap.add_argument("--closed-loop", action="store_true", help="also steer sea state 6, weather off and auto")
    ap.add_argument("--json", action="store_true", help="print one JSON object")
    args = ap.parse_args(argv)
    if not 0.1 <= args.hours <= 48.0:
        ap.error("--hours outside 0.1..48")
    res: dict[str, Any] = {"bands_rad_s": list(BANDS), "models": list(WAVE_MODELS), "states": {}}
    for s in SEA_STATES[3:8]:
        row: dict[str, Any] = {"name": s.name, "wave_height_m": s.wave_height}
        for model in WAVE_MODELS:
            row[model] = wave_moment(s.state, args.hours, model)
        row["gauss-markov"]["share_analytic"] = gm_share(s.wave_time)
        row["gauss-markov"]["wave_time_s"] = s.wave_time
        row["encounter_rad_s"] = {u: encounter(s.wave_height, u) for u in SPEEDS}
        res["states"][s.state] = row
    res["gyro"] = {"heading_noise_deg": 0.05, "rot_noise_deg_s": 0.01, "rate_hz": 10,
                   "heading_noise_density_deg2_per_rad_s": round(0.05**2 * 0.1 / (2 * math.pi), 6)}
    if args.closed_loop:
        res["closed_loop_sea6"] = {f"{law} {model}": closed_loop(w, model=model)
                                   for model in WAVE_MODELS for law, w in (("off", 0), ("auto", 8))}
    if args.json:
        print(json.dumps(res))
        return 0
    print("bands [rad/s]:", " | ".join(f"{a:g}-{b:g}" for a, b in zip(BANDS[:-1], BANDS[1:], strict=True)))
    print("wave yaw moment, container ship at 7 m/s in beam seas (Welch):")
    for k, v in res["states"].items():
        print(f"sea state {k} ({v['name']}, Hs {v['wave_height_m']:g} m):")
        for model in WAVE_MODELS:
            m = v[model]
            extra = (f" (analytic {m['share_analytic']}, Gauss-Markov {m['wave_time_s']:g} s)"
                     if model == "gauss-markov" else "")
            print(f"   {model:12s} {m['std_MNm']:8.2f} MN m, peak {m['peak_rad_s']:.3f} rad/s, "
                  f"above 0.3 rad/s {m['share_above_0.3']:.2f}; per band {m['share']}{extra}")
        enc = v["encounter_rad_s"]
        print("   encounter: peak " + str(enc[SPEEDS[0]]["peak"]) + " rad/s; "
              + ", ".join(f"{u:g} m/s head {e['head']} following {e['following']}" for u, e in enc.items()))
    g = res["gyro"]
    print(f"gyro: heading noise {g['heading_noise_deg']} deg, rate of turn {g['rot_noise_deg_s']} deg/s, "
          f"white at {g['rate_hz']} Hz (flat to 31 rad/s)")
    for law, v in res.get("closed_loop_sea6", {}).items():
        print(f"closed loop, sea state 6, 5.6 m/s, weather {law} sea: travel {v['travel_deg_h']} deg/h, "
              f"heading RMS {v['heading_rms_deg']} deg (after 300 s); rudder rate share "
              f"{v['rudder_rate_share']}, heading error share {v['heading_error_share']}, yaw rate share "
              f"{v['yaw_rate_share']}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
