"""Issue 12, the planned law's remaining turn cases (law-turn), on the stand (container ship, its 10 deg
``mss`` gear, ``linearized`` bank, lockstep, embedded).

* A speed order one minute into a 60 deg turn (law-speed-mid-turn's first turn): the working point changes
  while the ship turns. Before the feedforward and the reference's limits followed the measured speed
  (``planned.speed_segment``), they stayed on the old point until the hysteresis and the dwell let the
  controller switch, the ship fell 2.9 deg behind the reference and overshot 0.64 deg.
* A -180 deg press at 0.65 U_nom (law-turns-065's fourth change): the ship slows to 4.0 m/s in the turn and
  the reference cruises at r_max, which follows the measured speed. At the speed log's noise (0.02 m/s, 1 Hz)
  r_max jumped by several a_max per sample, the reference rate chased each jump at a_max, and the
  acceleration feedforward (30 % of the rudder limit) made the order chatter between 5.5 and 9.5 deg: 435 deg
  of rudder travel in 16 minutes. Now r_max follows the speed low-passed over 20 s and, cruising, the rate
  closes its gap smoothly (core change 13): 82 deg.
"""

from __future__ import annotations

SPEED_MID_TURN = """
name = "speed-mid-turn-60"
duration = "00:14:00"
seed = 13
[plant]
model = "container"
[autopilot]
bank = "linearized"
[initial]
lat = 38.0
lon = 5.0
heading_deg = 90
speed_m_s = 7.0
[sea]
state = 0
[[event]]
t = 0
action = "speed"
speed_m_s = 7.0
[[event]]
t = 0
action = "engage"
heading_deg = 90
[[event]]
t = 60
action = "heading"
heading_deg = 150
[[event]]
t = 120
action = "speed"
speed_m_s = 4.55
"""

TURN_180 = """
name = "turn-180-065"
duration = "00:16:00"
seed = 2
[plant]
model = "container"
[autopilot]
bank = "linearized"
[initial]
lat = 38.0
lon = 5.0
heading_deg = 145
speed_m_s = 4.55
[sea]
state = 0
[[event]]
t = 0
action = "speed"
speed_m_s = 4.55
[[event]]
t = 0
action = "engage"
heading_deg = 145
[[event]]
t = 60
action = "heading_change"
delta_deg = -180
"""


def _run(text: str, name: str, tmp_path):  # type: ignore[no-untyped-def]
    from stand import drive
    from stand.scenario import loads

    return drive.run(loads(text, name), tmp_path, drive.RunSetup(progress=False))


def test_a_speed_order_mid_turn_overshoots_at_most_half_a_degree(tmp_path):
    m = _run(SPEED_MID_TURN, "speed-mid-turn-60.toml", tmp_path)
    (c,) = m["course_changes"]
    assert c["change_deg"] == 60.0 and c["as_ordered"]
    assert c["overshoot_deg"] <= 0.5, c  # before: 0.64 deg
    assert [a for a in m["alarms"] if a["alarm"] == "off_heading"] == []


def test_a_180_deg_turn_near_the_rudder_limit_does_not_chatter(tmp_path):
    m = _run(TURN_180, "turn-180-065.toml", tmp_path)
    (c,) = m["course_changes"]
    assert c["change_deg"] == -180.0 and c["as_ordered"]
    assert c["overshoot_deg"] <= 0.5, c
    (leg,) = m["legs"]
    assert leg["rudder_travel_deg"] <= 150.0, leg  # before: 435 deg (the order chattered at the limit)
    assert [a for a in m["alarms"] if a["alarm"] == "off_heading"] == []
