"""Issue 12 follow-up (law-fix): no off-heading alarm in a manoeuvre without a fault, at the lowest working
point too. law-turns-040's -180 deg press at 0.4 U_nom (container ship, its 10 deg gear, calm) raised the
alarm 15.5 min into the turn before the reference waited for a ship at its rudder limit (eae65c5)."""

from __future__ import annotations

PRESS_180_LOW_SPEED = """
name = "press-180-040"
duration = "00:22:00"
seed = 1
[plant]
model = "container"
[autopilot]
bank = "linearized"
[initial]
heading_deg = 145
speed_m_s = 2.8
[sea]
state = 0
[[event]]
t = 0
action = "speed"
speed_m_s = 2.8
[[event]]
t = 0
action = "engage"
heading_deg = 145
[[event]]
t = 60
action = "heading_change"
delta_deg = -180
"""


def test_a_180_press_at_0_4_u_nom_raises_no_off_heading_alarm(tmp_path):
    from stand import drive as runner
    from stand.scenario import loads

    sc = loads(PRESS_180_LOW_SPEED, "press-180-040.toml")
    m = runner.run(sc, tmp_path, runner.RunSetup(progress=False))
    assert [a for a in m["alarms"] if a["alarm"] == "off_heading"] == []  # before eae65c5: raised at 15.5 min
    (c,) = m["course_changes"]
    assert c["change_deg"] == -180.0 and c["as_ordered"]
    assert c["overshoot_deg"] <= 0.5
