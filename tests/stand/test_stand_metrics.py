"""Course changes judged in their commanded direction (+-180 deg, repeated presses), alarm events
(raised, acknowledged, cleared): issue 14 item 6 and the metrics of issue 12."""

from __future__ import annotations

import math

import pytest

from stand import metrics as M


def _turn(change: float, start: float = 90.0, over: float = 0.0, dip: float = 0.0, n_turn: int = 200,
          n_hold: int = 400) -> list[float]:
    """A heading series (1 s samples): `dip` deg the other way first, then a smooth turn by `change` that goes
    `over` deg past the new heading and comes back."""
    out = [start] * 10 + [start - math.copysign(dip, change)] * 3
    for k in range(n_turn):
        x = (k + 1) / n_turn
        out.append(start + (change + math.copysign(over, change)) * (1 - (1 - x) ** 2))
    for k in range(n_hold):
        x = min(1.0, (k + 1) / 60)
        out.append(start + change + math.copysign(over, change) * (1 - x))
    return [h % 360.0 for h in out]


def _series(heading: list[float], hts_at: list[tuple[int, float]]) -> tuple[list[float], ...]:
    n = len(heading)
    t = [float(i) for i in range(n)]
    hts = []
    cur = heading[0]
    steps = dict(hts_at)
    for i in range(n):
        cur = steps.get(i, cur)
        hts.append(cur % 360.0)
    err = [M.wrap180(h - s) for h, s in zip(heading, hts, strict=True)]
    return t, hts, heading, err


def test_a_plus_180_press_is_judged_to_starboard():
    hd = _turn(180.0, over=1.0, dip=0.05)
    t, hts, hd, err = _series(hd, [(11, 270.0)])
    orders = [{"t_s": 10.0, "kind": "change", "delta_deg": 180.0}]
    (c,) = M.course_changes(t, hts, hd, err, orders)
    assert c["change_deg"] == pytest.approx(180.0)
    assert c["overshoot_deg"] == pytest.approx(1.0, abs=0.01)  # today: 180 (the dip read as overshoot)
    assert c["as_ordered"] and c["turned_deg"] == pytest.approx(180.0, abs=0.1)
    assert c["within_1deg_s"] is not None and c["settle_s"] is not None


def test_a_minus_180_press_is_judged_to_port():
    hd = _turn(-180.0, over=2.0, dip=0.05)
    t, hts, hd, err = _series(hd, [(11, 270.0)])
    orders = [{"t_s": 10.0, "kind": "change", "delta_deg": -180.0}]
    (c,) = M.course_changes(t, hts, hd, err, orders)
    assert c["change_deg"] == pytest.approx(-180.0)
    assert c["overshoot_deg"] == pytest.approx(2.0, abs=0.01)
    assert c["as_ordered"]


def test_an_absolute_180_goes_the_way_the_setpoint_goes():
    hd = _turn(180.0, over=0.5, dip=0.05)
    t, hts, hd, err = _series(hd, [(11, 270.0)])
    (c,) = M.course_changes(t, hts, hd, err, None, setpoint=list(hd))
    assert c["change_deg"] == pytest.approx(180.0)
    assert c["overshoot_deg"] == pytest.approx(0.5, abs=0.01)
    hd = _turn(-180.0, over=0.5, dip=0.05)
    t, hts, hd, err = _series(hd, [(11, 270.0)])
    (c,) = M.course_changes(t, hts, hd, err, None, setpoint=list(hd))
    assert c["change_deg"] == pytest.approx(-180.0) and c["overshoot_deg"] == pytest.approx(0.5, abs=0.01)


def test_a_clamped_180_is_said_not_silent():
    hd = _turn(179.994)
    t, hts, hd, err = _series(hd, [(11, 90.0 + 179.994)])
    orders = [{"t_s": 10.0, "kind": "change", "delta_deg": 180.0}]
    (c,) = M.course_changes(t, hts, hd, err, orders)
    assert c["commanded_deg"] == 180.0 and c["change_deg"] == 180.0
    assert c["applied_deg"] == pytest.approx(179.994)
    assert c["overshoot_deg"] == pytest.approx(0.0, abs=1e-3)


def test_repeated_presses_are_one_change_in_their_direction():
    hd = _turn(270.0, over=0.5, n_turn=400)
    t, hts, hd, err = _series(hd, [(11, 180.0), (21, 270.0), (31, 0.0)])
    orders = [{"t_s": 10.0 + 10 * k, "kind": "change", "delta_deg": 90.0} for k in range(3)]
    changes = M.course_changes(t, hts, hd, err, orders)
    assert len(changes) == 1  # today: three changes, the last one "-90"
    (c,) = changes
    assert c["change_deg"] == pytest.approx(270.0) and c["presses"] == 3
    assert c["overshoot_deg"] == pytest.approx(0.5, abs=0.01) and c["as_ordered"]
    # the ship that turned 90 deg to port instead: not as ordered, never settled
    wrong = _turn(-90.0)
    t, hts, wrong, err = _series(wrong, [(11, 180.0), (21, 270.0), (31, 0.0)])
    (c,) = M.course_changes(t, hts, wrong, err, orders)
    assert c["change_deg"] == pytest.approx(270.0)
    assert not c["as_ordered"] and c["settle_s"] is None and c["within_1deg_s"] is None
    assert c["turned_deg"] == pytest.approx(-90.0, abs=0.1)


def test_two_minus_100_presses_are_minus_200():
    hd = _turn(-200.0, over=0.3, n_turn=400)
    t, hts, hd, err = _series(hd, [(11, 350.0), (21, 250.0)])
    orders = [{"t_s": 10.0 + 10 * k, "kind": "change", "delta_deg": -100.0} for k in range(2)]
    (c,) = M.course_changes(t, hts, hd, err, orders)
    assert c["change_deg"] == pytest.approx(-200.0) and c["overshoot_deg"] == pytest.approx(0.3, abs=0.01)


def test_overshoot_is_past_the_new_heading_only():
    # a 45 deg change whose heading first swings 2 deg the other way: that is no overshoot
    hd = _turn(45.0, over=0.7, dip=2.0)
    t, hts, hd, err = _series(hd, [(11, 135.0)])
    (c,) = M.course_changes(t, hts, hd, err)
    assert c["overshoot_deg"] == pytest.approx(0.7, abs=0.01)


def test_alarm_events_raised_acknowledged_cleared():
    rec = M.Recorder()
    hl = 1 << 1  # heading lost
    seq = [(0, 0), (hl, hl), (hl, hl), (hl, 0), (0, 0), (hl, hl), (hl, hl), (0, 0)]
    for k, (alarms, unacked) in enumerate(seq):
        rec.tick({"t": float(k), "alarms": alarms, "alarms_unacked": unacked})
    got = [(a["t_s"], a["alarm"], a["state"]) for a in rec.alarms]
    assert got == [
        (1.0, "heading_lost", "raised"),
        (3.0, "heading_lost", "acknowledged"),  # today: not recorded
        (4.0, "heading_lost", "cleared"),
        (5.0, "heading_lost", "raised"),
        (7.0, "heading_lost", "acknowledged"),
        (7.0, "heading_lost", "cleared"),
    ]


def test_travel_per_hour_and_alarm_counts():
    rec = M.Recorder()
    for k in range(3601):
        rec.tick({"t": k * 1.0, "rudder_angle": math.radians(1.0) * (k % 2), "mode": 1,
                  "alarms": 1 if 100 <= k < 200 else 0})
    m = M.compute(rec, sim_time_s=3600.0)
    assert m["rudder_travel_deg_h"] == pytest.approx(3600.0, rel=1e-3)
    assert m["off_heading_alarms"] == 1


PRESS_180 = """\
name = "press-180"
duration = "00:06:00"
[plant]
model = "paper"
[initial]
heading_deg = 90
speed_m_s = 7.0
[[event]]
t = 0
action = "engage"
[[event]]
t = 20
action = "heading_change"
delta_deg = 180
"""


def test_a_180_press_on_the_stand_reads_its_real_overshoot(tmp_path):
    from stand import drive as runner
    from stand.scenario import loads

    m = runner.run(loads(PRESS_180, "press-180.toml"), tmp_path, runner.RunSetup(progress=False))
    (c,) = m["course_changes"]
    assert c["commanded_deg"] == 180.0 and c["change_deg"] == 180.0 and c["as_ordered"]
    assert c["applied_deg"] == pytest.approx(179.9946, abs=1e-3)  # today's core: never silent
    assert m["max_overshoot_deg"] < 20.0  # today: 180 (the first samples of the turn read as overshoot)
    assert m["orders"][-1] == {"t_s": pytest.approx(20.0, abs=0.15), "kind": "change", "delta_deg": 180.0}
    report = (tmp_path / "report.md").read_text()
    assert "| within 1° after [s] | turned [deg] |" in report and "| +180.0 |" in report


def test_overshoot_follows_the_navigators_re_aims():
    # +40 deg, then the navigator re-aims by +3 deg twice while the ship turns: the overshoot is measured
    # against the heading to steer of the moment (+46), as before, not against the first target
    hd = _turn(46.0, over=0.8)
    t, hts, hd, err = _series(hd, [(11, 130.0), (60, 133.0), (65, 136.0)])
    (c,) = M.course_changes(t, hts, hd, err, [{"t_s": 10.0, "kind": "heading", "heading_deg": 130.0}])
    assert c["change_deg"] == pytest.approx(40.0) and c["overshoot_deg"] == pytest.approx(0.8, abs=0.01)


def test_a_re_aim_back_against_the_turn_is_not_overshoot():
    # the short crossing (law-fix): +45.7 deg into Barcelona, then 90 min later the navigator re-aims by 1 deg
    # back (61.2 -> 60.2) with the ship on 61.2: it is behind the new heading to steer by the re-aim, not
    # 1 deg past the turn (the old figure: 1.108 = 1 deg + the sea's yaw)
    hd = _turn(40.0, over=0.3)
    t, hts, hd, err = _series(hd, [(11, 130.0), (500, 129.0)])
    (c,) = M.course_changes(t, hts, hd, err, [{"t_s": 10.0, "kind": "heading", "heading_deg": 130.0}])
    assert c["change_deg"] == pytest.approx(40.0)
    assert c["overshoot_deg"] == pytest.approx(0.3, abs=0.01)  # before: 1.0 (the re-aim read as overshoot)
    # a ship that goes past the farthest target while the change is judged (the re-aim in the turn, before
    # it has settled) still shows it
    t, hts, hd, err = _series(hd, [(11, 130.0), (150, 129.0)])
    hd2 = hd[:300] + [(h + 0.7) % 360.0 for h in hd[300:]]
    err2 = [M.wrap180(h - s) for h, s in zip(hd2, hts, strict=True)]
    (c2,) = M.course_changes(t, hts, hd2, err2, [{"t_s": 10.0, "kind": "heading", "heading_deg": 130.0}])
    assert c2["overshoot_deg"] == pytest.approx(0.7, abs=0.01)


def _reaim(heading: list[float], at: int, by: float, over: float, n: int = 40) -> list[float]:
    """`heading` from sample `at` on turned by `by` deg (a navigator's re-aim), going `over` deg past it and
    back over n samples each way."""
    out = list(heading[:at])
    for k in range(len(heading) - at):
        x = min(k, 2 * n) / n
        past = over * (x if x <= 1 else 2 - x)
        out.append((heading[at + k] + by * min(1.0, k / n) + math.copysign(past, by)) % 360.0)
    return out


def test_a_re_aim_after_the_ship_has_settled_is_judged_on_its_own():
    # the paper setting's short crossing (crosslaw): +41.8 deg, then 55 min later a +1 deg re-aim that the
    # fast paper plant overshoots by 0.8-1.0 deg; main read it as the 41.8 deg change's overshoot (1.00)
    hd = _turn(40.0, over=0.3, n_hold=4000)
    hd = _reaim(hd, 3300, 1.0, 0.8)
    t, hts, hd, err = _series(hd, [(11, 130.0), (3300, 131.0)])
    orders = [{"t_s": 10.0, "kind": "heading", "heading_deg": 130.0},
              {"t_s": 3299.0, "kind": "heading", "heading_deg": 131.0}]
    changes, small = M.heading_orders(t, hts, hd, err, orders)
    (c,) = changes
    assert c["overshoot_deg"] == pytest.approx(0.3, abs=0.01)  # main: 0.8 (the re-aim's)
    assert c["within_1deg_s"] is not None and c["within_1deg_s"] < 300  # main: 3290 s (to the re-aim)
    (r,) = small  # the re-aim's own overshoot is not lost: it is reported beside the course changes
    assert r["change_deg"] == pytest.approx(1.0) and r["overshoot_deg"] == pytest.approx(0.8, abs=0.02)


def test_an_excursion_long_after_the_change_has_settled_is_heading_keeping():
    # a change on a long leg (the whole crossing's legs last 16-30 h): a yaw 1.5 deg past the heading two
    # hours after the change is heading keeping (heading_max_deg), not the change's overshoot
    hd = _turn(40.0, over=0.3, n_hold=8000)
    hd = hd[:7200] + [(h + 1.5) % 360.0 for h in hd[7200:7230]] + hd[7230:]
    t, hts, hd, err = _series(hd, [(11, 130.0)])
    (c,) = M.course_changes(t, hts, hd, err, [{"t_s": 10.0, "kind": "heading", "heading_deg": 130.0}])
    assert c["overshoot_deg"] == pytest.approx(0.3, abs=0.01)  # main: 1.5
    # while the change is still judged (within SETTLE_MAX_S of settling) the same yaw counts
    hd = _turn(40.0, over=0.3, n_hold=2000)
    hd = hd[:1200] + [(h + 1.5) % 360.0 for h in hd[1200:1230]] + hd[1230:]
    t, hts, hd, err = _series(hd, [(11, 130.0)])
    (c,) = M.course_changes(t, hts, hd, err, [{"t_s": 10.0, "kind": "heading", "heading_deg": 130.0}])
    assert c["overshoot_deg"] == pytest.approx(1.5, abs=0.01)


def test_presets_in_quick_succession_are_changes_of_their_own():
    hd = _turn(60.0)
    t, hts, hd, err = _series(hd, [(11, 120.0), (21, 150.0)])
    orders = [{"t_s": 10.0, "kind": "heading", "heading_deg": 120.0},
              {"t_s": 20.0, "kind": "heading", "heading_deg": 150.0}]
    assert [c["change_deg"] for c in M.course_changes(t, hts, hd, err, orders)] == [30.0, 30.0]


def test_rudder_order_rate_shows_an_order_step():
    rec = M.Recorder()
    orders = [0.0] * 10 + [math.radians(0.2 * k) for k in range(1, 11)] + [math.radians(6.0)] * 5
    for k, o in enumerate(orders):
        rec.tick({"t": 0.1 * k, "rudder_order": o})
    rec.tick({"t": 3.0, "rudder_order": None})  # STANDBY: no order
    rec.tick({"t": 3.1, "rudder_order": 0.0})  # and no step from the last one
    m = M.compute(rec, sim_time_s=3.1)
    assert m["max_rudder_order_rate_deg_s"] == pytest.approx(40.0, rel=1e-6)  # 2 -> 6 deg in one tick


GYRO_DROPOUT = """\
name = "gyro-dropout"
duration = "00:01:00"
[plant]
model = "paper"
[initial]
heading_deg = 90
speed_m_s = 7.0
[[event]]
t = 0
action = "engage"
[[event]]
t = 20
action = "fault"
fault = "dropout"
sensor = "gyro"
duration_s = 3
"""


def test_a_fault_cleared_without_acknowledge_shows_its_clear_time(tmp_path):
    # issue 14 item 6: the autopilot's 65300 `alarms` carries the active condition alone, so a run shows
    # when a fault cleared although nobody acknowledged it (before: latched in `alarms`, never cleared)
    from stand import drive as runner
    from stand.scenario import loads

    m = runner.run(loads(GYRO_DROPOUT, "gyro-dropout.toml"), tmp_path, runner.RunSetup(progress=False))
    hl = [(a["t_s"], a["state"]) for a in m["alarms"] if a["alarm"] == "heading_lost"]
    assert [s for _, s in hl] == ["raised", "cleared"], hl  # no acknowledge in the scenario
    (raised, _), (cleared, _) = hl
    assert 20.0 < raised < 22.5 and 23.0 <= cleared < 25.0, hl  # the gyro was back at 23 s


def _lf_run(wave_amp: float, wave_w: float = 0.6, lf_over: float = 0.3) -> M.Recorder:
    """A +45 deg change whose low-frequency heading goes `lf_over` past the new heading, with wave yaw of
    amplitude `wave_amp` on top (1 s samples), through the Recorder as the stand's snapshots carry it."""
    lf = _turn(45.0, over=lf_over, n_turn=200, n_hold=1200)
    rec = M.Recorder()
    for k, h in enumerate(lf):
        wf = wave_amp * math.sin(wave_w * k)
        rec.tick({"t": float(k), "heading": math.radians(h + wf), "heading_lf": math.radians(h),
                  "heading_to_steer": math.radians(90.0 if k < 11 else 135.0), "mode": 1})
    rec.order(10.0, "heading", 135.0)
    return rec


def test_the_low_frequency_heading_overshoot_beside_the_raw_one(tmp_path):
    # issue 12 in a seaway: the raw overshoot is the manoeuvre's plus the wave yaw at its peak; the
    # low-frequency heading's (the plant's heading without its wave-frequency yaw) is the manoeuvre's alone
    rec = _lf_run(wave_amp=1.5)
    m = M.compute(rec, sim_time_s=float(len(rec.rows)))
    (c,) = m["course_changes"]
    assert c["overshoot_deg"] == pytest.approx(1.8, abs=0.05)  # 0.3 + the wave's 1.5
    assert c["overshoot_lf_deg"] == pytest.approx(0.3, abs=0.01)
    assert list(c)[list(c).index("overshoot_deg") + 1] == "overshoot_lf_deg"
    assert m["max_overshoot_lf_deg"] == pytest.approx(0.3, abs=0.01)
    # the column round-trips through timeseries.csv, after the others
    rec.write_csv(tmp_path / "timeseries.csv")
    header = (tmp_path / "timeseries.csv").read_text().splitlines()[0].split(",")
    assert header == [*M.COLUMNS, M.LF_COLUMN]
    cols = M.read_csv(tmp_path / "timeseries.csv")
    assert cols[M.LF_COLUMN][-1] == pytest.approx(135.0, abs=1e-3)
    # a run without wave yaw (calm, the old sea) has neither the column nor the figure
    calm = M.Recorder()
    for k, h in enumerate(_turn(45.0, over=0.3)):
        calm.tick({"t": float(k), "heading": math.radians(h), "mode": 1,
                   "heading_to_steer": math.radians(90.0 if k < 11 else 135.0)})
    mc = M.compute(calm, sim_time_s=600.0)
    assert "max_overshoot_lf_deg" not in mc and "overshoot_lf_deg" not in mc["course_changes"][0]
    assert calm.column_names() == M.COLUMNS


def test_report_and_compare_show_the_low_frequency_overshoot(tmp_path):
    from stand import compare as C
    from stand import report as RP

    metrics = M.compute(_lf_run(wave_amp=1.5), sim_time_s=1400.0)
    text = RP.write_report(tmp_path, metrics, title="t", setup={}, plots=[]).read_text()
    assert "wave yaw left out: 0.30 deg)" in text
    assert "| overshoot [deg] | overshoot, low-frequency heading [deg] |" in text
    assert "| 1.80 | 0.30 |" in text
    rows = C.table({**metrics, "n_alarms": 0}, {**metrics, "n_alarms": 0}, "a", "b")
    assert any(r.startswith("| largest overshoot of the low-frequency heading") and "| 0.30 |" in r
               for r in rows)
    calm = {"max_overshoot_deg": 0.3, "n_alarms": 0}
    assert not any("low-frequency" in r for r in C.table(calm, calm, "a", "b"))
