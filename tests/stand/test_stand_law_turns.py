"""Issue 12, the planned law's remaining turn cases (law-turn), on the stand (container ship, its 10 deg
``mss`` gear, ``linearized`` bank, lockstep, embedded).

* A speed order one minute into a 60 deg turn (law-speed-mid-turn's first turn): the working point changes
  while the ship turns. Before the feedforward and the reference's limits followed the measured speed
  (``planned.speed_segment``), they stayed on the old point until the hysteresis and the dwell let the
  controller switch, the ship fell 2.9 deg behind the reference and overshot 0.64 deg.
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
