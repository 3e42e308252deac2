"""Sea states 0-9 after the WMO/Beaufort tables, an explicit wind honoured, one vocabulary on `stand` and
`ship-plant run`, and the speed-through-water order (issue 14 item 10)."""

from __future__ import annotations

import math

import pytest

from plant_emulator.plant import Plant, PlantConfig
from plant_emulator.sea import SEA_STATES, Sea, get_sea_state, sea_state_number

# WMO Beaufort scale: mean wind at 10 m, m/s, per force
BEAUFORT = {0: (0.0, 0.2), 1: (0.3, 1.5), 2: (1.6, 3.3), 3: (3.4, 5.4), 4: (5.5, 7.9), 5: (8.0, 10.7),
            6: (10.8, 13.8), 7: (13.9, 17.1), 8: (17.2, 20.7), 9: (20.8, 24.4), 10: (24.5, 28.4),
            11: (28.5, 32.6), 12: (32.7, 60.0)}
# WMO sea state code: significant wave height, m
WAVES = {0: (0.0, 0.0), 1: (0.0, 0.1), 2: (0.1, 0.5), 3: (0.5, 1.25), 4: (1.25, 2.5), 5: (2.5, 4.0),
         6: (4.0, 6.0), 7: (6.0, 9.0), 8: (9.0, 14.0), 9: (14.0, 30.0)}


def test_every_sea_state_has_its_own_wind_and_waves_from_the_tables():
    assert [s.state for s in SEA_STATES] == list(range(10))
    for s in SEA_STATES:
        forces = [int(f) for f in s.beaufort.split("-")]
        lo, hi = BEAUFORT[forces[0]][0], BEAUFORT[forces[-1]][1]
        assert lo <= s.wind_speed <= hi, s
        assert WAVES[s.state][0] <= s.wave_height <= WAVES[s.state][1], s
    winds = [s.wind_speed for s in SEA_STATES]
    yaws = [s.wave_yaw_std for s in SEA_STATES]
    assert winds == sorted(winds) and len(set(winds)) == 10  # 5-9 were all the same "rough" preset
    assert yaws == sorted(yaws) and len(set(yaws)) == 10
    assert SEA_STATES[0].wind_speed == 0.0 and SEA_STATES[0].wave_yaw_std == 0.0
    assert Sea(0).quiet and not Sea(1).quiet


def test_one_vocabulary_numbers_and_wmo_names():
    assert [sea_state_number(x) for x in (0, "0", 7, "7", " 9 ")] == [0, 0, 7, 7, 9]
    names = ("calm", "moderate", "rough", "very-rough", "Very Rough", "high")
    assert [sea_state_number(x) for x in names] == [0, 4, 5, 6, 6, 7]
    for bad in (10, -1, "10", "hurricane", True, ""):
        with pytest.raises(ValueError, match="0-9"):
            sea_state_number(bad)
    assert get_sea_state("moderate") is SEA_STATES[4]


def test_an_explicit_wind_is_honoured_and_keeps_the_waves():
    s = get_sea_state(7, 20.0)
    assert s.wind_speed == 20.0 and s.gust_std == pytest.approx(4.0)
    assert s.wave_yaw_std == SEA_STATES[7].wave_yaw_std and s.state == 7
    p = Plant(PlantConfig(model="container", sea=7, wind_speed=20.0, seed=1))
    assert p.sea.state.wind_speed == 20.0
    winds = []
    for _ in range(6000):
        p.step(0.0)
        winds.append(p.sea.wind_speed)
    assert sum(winds) / len(winds) == pytest.approx(20.0, abs=2.0)
    with pytest.raises(ValueError):
        get_sea_state(4, -1.0)


def test_heavy_weather_gets_the_20_m_s_it_asks_for(tmp_path):
    from stand import drive
    from stand.scenario import load, resolve

    sc = load(resolve("heavy-weather"))
    st = drive.make_stand(sc, tmp_path, dict(sc.initial))
    try:
        assert st.plant.sea.state.wind_speed == 20.0  # 15 before (the "rough" preset)
        assert st.plant.sea.state.state == 7 and st.plant.sea.state.name == "high"
    finally:
        st.close()


def _cruise(order: str, seconds: float = 1800.0) -> float:
    """Mean speed through water over the last 10 minutes of a half-hour in heavy weather (sea state 7,
    20 m/s on the bow), heading held by a simple rudder law, for an order of 6.3 m/s."""
    p = Plant(PlantConfig(model="container", sea=7, wind_speed=20.0, seed=4, speed=6.3,
                          heading=math.radians(45)))
    p.step(0.0, **{order: 6.3})
    acc = []
    n = int(seconds / p.h)
    for k in range(n):
        e = (math.radians(45) - p.state.heading + math.pi) % (2 * math.pi) - math.pi
        p.step(max(-0.35, min(0.35, 2.0 * e - 20.0 * p.state.rot)))
        if k >= n - 6000:
            acc.append(p.state.stw)
    return sum(acc) / len(acc)


def test_speed_through_water_order_holds_the_speed_in_a_seaway():
    telegraph = _cruise("speed_order")
    governed = _cruise("stw_order")
    assert telegraph < 6.0  # the telegraph's calm-water rpm loses speed in the seaway
    assert governed == pytest.approx(6.3, abs=0.05)


def test_stw_order_checks_and_ends_with_a_telegraph_order():
    p = Plant(PlantConfig(model="container", seed=1))
    with pytest.raises(ValueError):
        p.step(0.0, stw_order=50.0)
    with pytest.raises(ValueError):
        p.step(0.0, stw_order=6.0, speed_order=6.0)
    p.step(0.0, stw_order=6.0)
    assert p.engine.stw_order == 6.0
    p.step(0.0, speed_order=6.0)
    assert p.engine.stw_order is None


@pytest.mark.parametrize("argv,fragment", [
    (["--sea", "12"], "0-9"),
    (["--sea", "stormy"], "0-9"),
    (["--wind", "nan"], "--wind"),
    (["--event", "2:stw=0.1"], "speed_order 0.1"),
    (["--event", "2:stw=99"], "must be <= 20"),
])
def test_ship_plant_run_sea_and_stw_errors_exit_2_one_line(argv, fragment, capsys):
    from plant_emulator.cli import main as plant_main

    rc = plant_main(["run", "--can", "virtual:sea-bad", "--nmea", "none", "--model", "paper",
                     "--clock", "lockstep", "--wait-autopilot", "0.1", *argv])
    assert rc == 2
    err = capsys.readouterr().err.strip()
    assert fragment in err and len(err.splitlines()) == 1, err


def test_ship_plant_run_takes_the_stands_sea_states(capsys):
    import json

    from plant_emulator.cli import main as plant_main

    rc = plant_main(["run", "--can", "virtual:sea-ok", "--nmea", "none", "--model", "paper", "--clock",
                     "realtime", "--duration", "0.3", "--sea", "7", "--wind", "20", "--event", "0.1:stw=12",
                     "--no-autopilot", "--json"])
    assert rc == 0
    assert json.loads(capsys.readouterr().out)["events"]["applied"] == 1


def test_scenario_stw_event_runs_the_speed_governor(tmp_path):
    import json

    from stand import drive
    from stand.scenario import loads

    sc = loads("""
name = "stw"
duration_s = 20
seed = 1
[plant]
model = "container"
[initial]
lat = 38.0
lon = 5.0
heading_deg = 90
speed_m_s = 6.3
[sea]
state = 6
[[event]]
t = 0
action = "stw"
speed_kn = 12.0
""")
    ev = sc.events[0]
    assert ev.action == "stw" and ev.params["speed_m_s"] == pytest.approx(6.1733, abs=1e-4)
    metrics = drive.run(sc, tmp_path / "run")
    report = (tmp_path / "run" / "report.md").read_text()
    assert "speed-through-water order 6.17 m/s" in report
    assert "state 6 (very rough" in report and "wind 15.5 m/s (the sea state's)" in report
    saved = json.loads((tmp_path / "run" / "metrics.json").read_text())
    assert saved["sea_state"] == 6 == metrics["sea_state"]
