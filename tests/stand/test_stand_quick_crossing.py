"""The quick crossing (`stand crossing --quick`, the README's one-minute taste) is a faithful short voyage:
waypoints that fit the shortened legs, the wheel put over before a turn, no circling, no off-heading
alarm, each leg's distance near its plan, and a track plot that is a sketch of the shortened route (no
foreign coastline, the port names beside the ports, off the track)."""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
import pytest

from stand import crossing, plots
from stand import route as R
from stand.cli import main


def test_a_shortened_route_keeps_its_ports_and_no_segment_inside_the_turning_circle():
    for scale in (0.01, crossing.QUICK_SCALE, 0.1):
        wps = R.scaled(R.CROSSING, scale)
        assert [w.name for w in wps if w.port] == ["Oran", "Barcelona", "La Spezia", "Tunis"]
        assert wps[0] == R.CROSSING[0]
        for a, b in zip(wps, wps[1:], strict=False):
            # on today's code the harbour approaches shrink to 15-110 m segments at 1 %
            assert R.inverse(a.lat, a.lon, b.lat, b.lon)[0] >= R.MIN_SEGMENT_M * 0.99, (scale, a.name, b.name)
        # every leg still runs from its port towards the next on the voyage's bearing
        for leg, full in zip(R.legs(wps), R.legs(R.CROSSING), strict=True):
            assert R.leg_distance_m(leg) == pytest.approx(R.leg_distance_m(full) * scale, rel=0.08)
    assert R.scaled(R.CROSSING, 1.0) == list(R.CROSSING)


def test_the_navigator_puts_the_wheel_over_before_a_turn():
    wps = R.scaled(R.CROSSING, crossing.QUICK_SCALE)
    plain = R.Navigator(list(wps), arrival_radius_m=1000.0)
    nav = R.Navigator(list(wps), arrival_radius_m=1000.0, turn_radius_m=2000.0)
    spezia = [w.name for w in wps].index("La Spezia")
    assert plain.arrival_m(spezia) == 1000.0
    # La Spezia: about 115 deg of course change -> 2 km * tan(57.5 deg) = 3.1 km before the port
    assert nav.arrival_m(spezia) == pytest.approx(3100.0, rel=0.1)
    assert nav.arrival_m(0) == 1000.0  # the departure
    assert nav.arrival_m(len(wps) - 1) == 250.0  # the voyage's end: no turn there, a quarter of the circle


def test_a_leg_ends_where_the_ship_passes_its_port():
    """Kinematic: the ship turns at most 0.3 deg/s towards the navigator's heading; the navigator puts the
    wheel over before Barcelona, and the leg ends abeam of it, not at the wheel-over point."""
    wps = R.scaled(R.CROSSING, crossing.QUICK_SCALE)
    nav = R.Navigator(list(wps), arrival_radius_m=1000.0, turn_radius_m=1200.0)
    barcelona = wps[1]
    lat, lon, heading, want, speed, t, dt = (
        wps[0].lat,
        wps[0].lon,
        nav.initial_heading_deg(),
        None,
        6.0,
        0.0,
        5.0,
    )
    track = []
    while not nav.done and t < 20000.0:
        order = nav.update(t, lat, lon)
        if order is not None and order.heading_deg is not None:
            want = order.heading_deg
        if want is not None:
            turn = (want - heading + 180.0) % 360.0 - 180.0
            heading = (heading + max(-0.3 * dt, min(0.3 * dt, turn))) % 360.0
        lat, lon = R.direct(lat, lon, heading, speed * dt)
        t += dt
        track.append((t, R.inverse(lat, lon, barcelona.lat, barcelona.lon)[0]))
    assert nav.done
    t_abeam = min(track, key=lambda p: p[1])[0]
    assert abs(nav.legs[0].t_end - t_abeam) <= 2 * dt  # today: at the arrival circle, 1 km before
    assert nav.legs[1].t_start == nav.legs[0].t_end
    assert nav.record_leg == nav.leg


def test_the_sketch_of_a_shortened_route_has_no_coastline_and_labels_beside_the_ports(tmp_path, monkeypatch):
    calls = []
    monkeypatch.setattr(plots, "_coastline", lambda *a: calls.append(a) or True)
    wps = R.scaled(R.CROSSING, crossing.QUICK_SCALE)
    lat = np.linspace(wps[0].lat, wps[-1].lat, 50)
    lon = np.linspace(wps[0].lon, wps[-1].lon, 50)
    cols = {"lat": list(lat), "lon": list(lon)}
    plots.plot_track(cols, tmp_path / "sketch.png", wps, chart=False)
    assert calls == [] and (tmp_path / "sketch.png").stat().st_size > 0
    plots.plot_track(cols, tmp_path / "chart.png", wps, chart=True)
    assert len(calls) == 1

    fig, ax = plt.subplots()
    ports = [("A", 0.0, 0.0), ("B", 10.0, 0.0)]
    tx, ty = np.linspace(0.0, 10.0, 100), np.zeros(100)  # the track runs along y = 0 through both ports
    plots._label_ports(ax, ports, tx, ty, 10.0)
    ax.set_xlim(-3, 13)
    ax.set_ylim(-8, 8)
    fig.canvas.draw()
    texts = {t.get_text(): t for t in ax.texts}
    assert set(texts) == {"A", "B"}
    for name, x, y in ports:
        label = texts[name]
        assert label.xy == (x, y)  # the label belongs to its port
        lx, ly = label.xyann
        assert math.hypot(lx - x, ly - y) < 1.0  # beside it
        # off the track: no point of the track inside the label's box
        box = label.get_window_extent().transformed(ax.transData.inverted())
        assert not any(
            box.x0 <= px <= box.x1 and box.y0 <= py <= box.y1 for px, py in zip(tx, ty, strict=True)
        )
    plt.close(fig)


@pytest.mark.parametrize("setting", [[], ["--paper"]], ids=["container", "paper"])
def test_the_quick_crossing_is_a_faithful_short_voyage(tmp_path, capsys, setting):
    out = tmp_path / "quick"
    assert main(["crossing", "--quick", *setting, "--json", "--no-progress", "--out", str(out)]) == 0
    m = json.loads(capsys.readouterr().out)
    assert [(lg["from"], lg["to"]) for lg in m["legs"]] == [
        ("Oran", "Barcelona"),
        ("Barcelona", "La Spezia"),
        ("La Spezia", "Tunis"),
    ]
    assert all(lg["arrived"] for lg in m["legs"])
    # today: an off-heading alarm at Barcelona, 12.8 deg of overshoot and 18.6 km on a 7 km last leg
    assert m["alarms"] == []
    assert m["max_overshoot_deg"] < 6.0
    for lg in m["legs"]:
        assert lg["distance_km"] == pytest.approx(lg["planned_km"], rel=0.12), lg
    assert len(m["course_changes"]) <= 4
    # no circling: the heading turns through the course changes, not round and round. Summed on the
    # heading's 60 s running mean: on issue 12's realistic sea (seaway) the wave-frequency yaw sampled every
    # 5 s alone summed to 501 / 370 deg tick to tick (container / paper; the limit 300), the mean 214 / 202
    with (out / "timeseries.csv").open() as f:
        rows = list(csv.DictReader(f))
    heading = [float(r["heading_deg"]) for r in rows]
    unwrapped = [heading[0]]
    for a, b in zip(heading, heading[1:], strict=False):
        unwrapped.append(unwrapped[-1] + (b - a + 180.0) % 360.0 - 180.0)
    n = max(1, int(round(60.0 / (float(rows[1]["t"]) - float(rows[0]["t"])))))
    mean = [sum(unwrapped[i:i + n]) / n for i in range(len(unwrapped) - n + 1)]
    turned = sum(abs(b - a) for a, b in zip(mean, mean[1:], strict=False))
    assert turned < 300.0
    scenario = (out / "scenario.toml").read_text()
    # the container ship turns at what it can at its 10 deg rudder limit; the paper's ship keeps 0.3 deg/s
    assert (f"rot_deg_s = {crossing.QUICK_ROT_DEG_S}" in scenario) == (not setting)
    assert (out / "plots" / "track.png").exists()
    assert "sketch of the shortened route" in (out / "report.md").read_text()


def test_rot_deg_s_reaches_the_settings_file(tmp_path):
    from firmware.settings import FileEeprom, SettingsStore
    from stand import drive
    from stand.scenario import loads

    sc = loads(
        'duration_s = 60\n[autopilot]\nrot_deg_s = 0.15\n[[event]]\nt = 0\naction = "engage"\n', "r.toml"
    )
    path = drive.write_settings(sc, Path(tmp_path))
    rot = SettingsStore(FileEeprom(path)).load().settings.rot
    assert rot * 3.125e-8 == pytest.approx(math.radians(0.15), rel=1e-4)
