"""The realistic sea on the paper's Nomoto plant (issue 12, seapaper): the wave moment is sized by the yaw it
gives the ship (0.1 deg per metre of H_s) through the plant's effective yaw inertia at its present speed.

Table 1's K/T hardly changes with speed while the equivalent rudder's c u^2 does, so the plant's inertia
c u^2 T / K is 5 times smaller at the harbour speed (0.4 U_nom) than at U_nom. With the inertia held at its
U_nom value (main before seapaper) the paper plant yawed 0.9-1.2 deg in sea state 4 at 0.4 U_nom (the sea
state's 0.19 deg), the run's low-frequency heading kept it and the crossing's harbour turns overshot 5-8 deg.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from scipy.signal import butter, sosfiltfilt

from plant_emulator.nomoto import _HALF_RHO_L3_ND, U_NOM, nomoto_parameters, yaw_inertia
from plant_emulator.plant import Plant, PlantConfig
from plant_emulator.sea import SEA_STATES, WAVE_YAW_DEG_PER_M

H = 0.1


def test_the_paper_plants_inertia_follows_its_nomoto_models() -> None:
    for u in (5.1, 6.375, 9.44, U_NOM, 16.6, 19.125):
        k, t = nomoto_parameters(u)
        assert yaw_inertia(u) == pytest.approx(_HALF_RHO_L3_ND * u * u * t / k)
    # 1.05e11 at the harbour speed, 5.2e11 at U_nom (the old constant), 9.1e11 at 1.5 U_nom
    assert yaw_inertia(0.4 * U_NOM) == pytest.approx(1.05e11, rel=0.02)
    assert yaw_inertia(U_NOM) == pytest.approx(5.19e11, rel=0.01)
    assert yaw_inertia(1.5 * U_NOM) == pytest.approx(9.1e11, rel=0.02)


def _wave_band_yaw_deg(model: str, speed: float, waves_off_bow_deg: float, sea: int = 4) -> float:
    """Open loop, rudder midships, no wind (the waves stay): the heading's standard deviation in the wave band
    (0.25-3 rad/s), 20 minutes."""
    hdg = math.radians(90.0)
    p = Plant(PlantConfig(model=model, sea=sea, seed=3, speed=speed, heading=hdg, wind_speed=0.0,
                          wind_from=hdg + math.radians(waves_off_bow_deg), ideal_sensors=True))
    psi = np.empty(12_000)
    for k in range(psi.size):
        p.step(0.0 if k == 0 else None)
        psi[k] = p.ship.state[5]
    sos = butter(4, [0.25 / (math.pi / H), 3.0 / (math.pi / H)], "bandpass", output="sos")
    return math.degrees(float(sosfiltfilt(sos, psi)[600:-600].std()))


@pytest.mark.parametrize("ratio", [0.4, 0.74, 1.0, 1.3])
@pytest.mark.parametrize("waves", [0.0, 90.0])
def test_the_paper_plant_yaws_in_the_wave_band_as_the_sea_state_says_at_every_speed(ratio: float,
                                                                                   waves: float) -> None:
    """Sea state 4: sigma_psi 0.19 deg (the rest of the band: the drift's broadband moment and the yaw
    damping's lag, as on the container ship: 0.16-0.25 deg there). Before: 1.15 deg at 0.4 U_nom in head
    seas, 0.39 at 0.74."""
    sigma = WAVE_YAW_DEG_PER_M * SEA_STATES[4].wave_height
    got = _wave_band_yaw_deg("paper", ratio * U_NOM, waves)
    assert 0.7 * sigma < got < 1.6 * sigma, (ratio, waves, got)


HARBOUR_TURNS = """
name = "paper-sea4-harbour"
description = "paper setting, the crossing's sea, 0.4 U_nom: a -99 deg change into the wind"
duration = "00:22:00"
seed = 1
[plant]
model = "paper"
[autopilot]
bank = "paper"
[initial]
lat = 43.9
lon = 9.7
heading_deg = 62
speed_m_s = 5.1
[sea]
state = 4
current_kn = 0.5
current_dir_deg = 60
wind_m_s = 8
wind_dir_deg = 300
[[event]]
t = 0
action = "speed"
speed_m_s = 5.1
[[event]]
t = 0
action = "engage"
heading_deg = 62
[[event]]
t = "00:05:00"
action = "heading"
heading_deg = 323
"""


def test_a_harbour_turn_of_the_paper_setting_in_the_crossings_sea(tmp_path, capsys) -> None:
    """The end of the crossing's leg 2 in miniature: the paper plant at 0.4 U_nom in sea state 4 (8 m/s wind
    from 300 deg, 0.5 kn current), -99 deg into the wind. Before: 5.8 deg raw, 5.5 deg on the low-frequency
    heading, RMS 1.6 deg; now about 1 deg (the sea law's own, as on the container ship)."""
    from stand import cli

    f = tmp_path / "harbour.toml"
    f.write_text(HARBOUR_TURNS)
    assert cli.main(["run", str(f), "--out", str(tmp_path / "run"), "--json", "--no-progress"]) == 0
    m = json.loads(capsys.readouterr().out)
    (change,) = m["course_changes"]
    assert change["as_ordered"] and change["change_deg"] == pytest.approx(-99.0)
    assert change["overshoot_lf_deg"] < 2.0, change
    assert change["overshoot_deg"] < 2.0, change
    assert m["heading_rms_deg"] < 1.0
    assert m["off_heading_alarms"] == 0
