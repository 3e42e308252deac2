"""The realistic sea on the paper's Nomoto plant (issue 12, seapaper): how the sea's moments enter the paper
plant, their size against its rudder, beside the container ship, with the wave moment's inertia as now (the
plant's at its present speed, `plant_emulator.nomoto.yaw_inertia`) and as before (held at its U_nom value),
side by side in one run.

Prints (1) the paper plant's equivalent-rudder scale c u^2 and its effective yaw inertia c u^2 T / K per speed
(c = 1/2 rho L^3 N_delta'), (2) the heading's standard deviation in the wave band (0.25-3 rad/s, open loop,
rudder midships, no wind, 20 min) in head, beam and following seas, now and before, the container ship
beside, (3) the wind's and the wave drift's equivalent rudder (the weather helm the autopilot must hold)
against each gear's limit.

    .venv/bin/python bench/bench_sea_paper.py [--sea 4] [--wind 8] [--json]
"""

from __future__ import annotations

import argparse
import json
import math
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import replace
from typing import Any

import numpy as np
from scipy.signal import butter, sosfiltfilt

from plant_emulator import plant as P
from plant_emulator.nomoto import _HALF_RHO_L3_ND, U_NOM, nomoto_parameters, yaw_inertia
from plant_emulator.sea import SEA_STATES, WAVE_YAW_DEG_PER_M, YAW_INERTIA_175, Sea, get_sea_state

H = 0.1
RATIOS = (0.4, 0.5, 0.74, 0.88, 1.0, 1.3)
CONTAINER_U_NOM = 7.0
# the container ship's rudder moment: about 3.0 MN m per degree at 7 m/s (bench_sea_spectrum.py), with u^2
CONTAINER_NM_PER_RAD_AT_7 = 3.0e6 * 180.0 / math.pi
GEAR_LIMIT_DEG = {"paper": 35.0, "container": 10.0}


@contextmanager
def held_inertia() -> Iterator[None]:
    """The sea as before seapaper: the paper plant's wave moment sized with its inertia at U_nom."""
    old = P._yaw_inertia
    P._yaw_inertia = lambda model: None if model == "container" else yaw_inertia(U_NOM)  # type: ignore
    try:
        yield
    finally:
        P._yaw_inertia = old  # type: ignore


def wave_band_yaw_deg(model: str, speed: float, waves_off_bow_deg: float, sea: int, seed: int = 3,
                      wave_model: str = "resonator") -> float:
    hdg = math.radians(90.0)
    p = P.Plant(P.PlantConfig(model=model, sea=sea, seed=seed, speed=speed, heading=hdg, wind_speed=0.0,
                              wind_from=hdg + math.radians(waves_off_bow_deg), ideal_sensors=True,
                              wave_model=wave_model))
    psi = np.empty(12_000)
    for k in range(psi.size):
        p.step(0.0 if k == 0 else None)
        psi[k] = p.ship.state[5]
    sos = butter(4, [0.25 / (math.pi / H), 3.0 / (math.pi / H)], "bandpass", output="sos")
    return math.degrees(float(sosfiltfilt(sos, psi)[600:-600].std()))


def rudder_moment(model: str, u: float) -> float:
    """N m per rad of rudder at u: the equivalent rudder's scale."""
    if model == "paper":
        return _HALF_RHO_L3_ND * u * u
    return CONTAINER_NM_PER_RAD_AT_7 * (u / CONTAINER_U_NOM) ** 2


def wind_helm_deg(model: str, u: float, sea: int, wind: float) -> tuple[float, float]:
    """The mean wind's yaw moment as rudder (deg): the largest over the wind's angle off the bow, and the
    drift moment's standard deviation as rudder."""
    length = 230.66 if model == "paper" else 175.0
    row = replace(get_sea_state(sea, wind), gust_std=0.0, wave_yaw_std=0.0)
    sea_w = Sea(row, ship_length=length)
    worst = max(abs(sea_w.loads(H, u, 0.0, math.radians(a)).fn) for a in range(0, 181, 5))
    drift = 0.25 * SEA_STATES[sea].wave_yaw_std * (length / 175.0) ** 3
    c = rudder_moment(model, u)
    return math.degrees(worst / c), math.degrees(drift / c)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sea", type=int, default=4, choices=range(1, 10), metavar="STATE")
    ap.add_argument("--wind", type=float, default=8.0, help="mean wind, m/s (the crossing's: 8)")
    ap.add_argument("--json", action="store_true")
    a = ap.parse_args()
    sigma = WAVE_YAW_DEG_PER_M * SEA_STATES[a.sea].wave_height
    out: dict[str, Any] = {"sea": a.sea, "sigma_psi_deg": round(sigma, 3), "rows": []}
    i_nom = yaw_inertia(U_NOM)
    for model, unom in (("paper", U_NOM), ("container", CONTAINER_U_NOM)):
        for r in RATIOS:
            u = r * unom
            row: dict[str, Any] = {"model": model, "ratio": r, "u": round(u, 2)}
            if model == "paper":
                k, t = nomoto_parameters(u)
                row.update(K=round(k, 4), T=round(t, 2), c_u2=f"{rudder_moment(model, u):.3g}",
                           inertia_now=f"{yaw_inertia(u):.3g}", inertia_before=f"{i_nom:.3g}")
            else:
                row.update(c_u2=f"{rudder_moment(model, u):.3g}", inertia_now=f"{YAW_INERTIA_175:.3g}")
            for name, off in (("head", 0.0), ("beam", 90.0), ("following", 180.0)):
                row[f"{name}_now"] = round(wave_band_yaw_deg(model, u, off, a.sea), 3)
                if model == "paper":
                    with held_inertia():
                        row[f"{name}_before"] = round(wave_band_yaw_deg(model, u, off, a.sea), 3)
            # the old sea (gauss-markov): broadband, its moment's standard deviation as rudder
            row["beam_gauss_markov"] = round(
                wave_band_yaw_deg(model, u, 90.0, a.sea, wave_model="gauss-markov"), 3)
            length = 230.66 if model == "paper" else 175.0
            row["gauss_markov_rudder_deg"] = round(math.degrees(
                SEA_STATES[a.sea].wave_yaw_std * (length / 175.0) ** 3 / rudder_moment(model, u)), 2)
            helm, drift = wind_helm_deg(model, u, a.sea, a.wind)
            row.update(wind_helm_deg=round(helm, 2), drift_sigma_rudder_deg=round(drift, 3),
                       gear_limit_deg=GEAR_LIMIT_DEG[model])
            out["rows"].append(row)
    if a.json:
        print(json.dumps(out))
        return
    print(f"sea state {a.sea}: sigma_psi {sigma:.3f} deg (0.1 deg per metre of H_s); wind {a.wind:g} m/s")
    print("model     U/Unom  u m/s  c u^2 [Nm/rad]  inertia now / before [kg m^2] | wave-band yaw [deg] "
          "head, beam, following: now (before); old sea beam | wind helm max [deg], drift sigma [deg "
          "rudder], old sea's moment sigma [deg rudder], gear")
    for row in out["rows"]:
        yaw = ", ".join(f"{row[n + '_now']:.2f}"
                        + (f" ({row[n + '_before']:.2f})" if n + "_before" in row else "")
                        for n in ("head", "beam", "following"))
        inertia = row["inertia_now"] + (f" / {row['inertia_before']}" if "inertia_before" in row else "")
        print(f"{row['model']:9s} {row['ratio']:5.2f} {row['u']:6.2f}  {row['c_u2']:>14s}  {inertia:>21s} | "
              f"{yaw}; {row['beam_gauss_markov']:.2f} | {row['wind_helm_deg']:.2f}, "
              f"{row['drift_sigma_rudder_deg']:.3f}, {row['gauss_markov_rudder_deg']:.2f}, "
              f"±{row['gear_limit_deg']:g}")


if __name__ == "__main__":
    main()
