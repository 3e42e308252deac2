"""Issue 12's turn orders over the bus (law-radius): a 127237 (or HTC) heading with a commanded rudder
direction turns the ship the ordered way, the long way round if need be; a radius order reaches the core
and shows in the autopilot's 127237 status. Before: the HAL did not decode the direction (the short way)."""

from __future__ import annotations

import pytest

DIRECTED = """
name = "directed"
duration = "00:06:00"
seed = 1
[plant]
model = "paper"
[autopilot]
bank = "paper"
[bus]
panel = "{panel}"
[initial]
heading_deg = 10
speed_m_s = 7.0
[sea]
state = 0
[[event]]
t = 0
action = "engage"
heading_deg = 10
[[event]]
t = 20
action = "heading"
heading_deg = 160
dir = "port"
"""


@pytest.mark.parametrize("panel", ["n2k", "n0183"])
def test_heading_with_a_direction_turns_the_ordered_way(tmp_path, panel: str) -> None:
    from stand import drive
    from stand.scenario import loads

    sc = loads(DIRECTED.format(panel=panel), "directed.toml")
    m = drive.run(sc, tmp_path, drive.RunSetup(progress=False))
    (c,) = m["course_changes"]
    assert c["change_deg"] == pytest.approx(-210.0, abs=0.01), c  # 160 from 10, to port: the long way
    assert c["as_ordered"] and c["turned_deg"] < -20.0, c  # the short way would be +150 to starboard
    assert m["orders"][-1]["kind"] == "heading_port"
    assert m["changes_not_as_ordered"] == 0


def test_radius_turn_over_127237_keeps_the_radius(tmp_path) -> None:
    """A `radius` event (127237 Turn Mode 2, Radius of Turn Order 2500 m) then a preset heading 90 deg away:
    the paper plant's track keeps the radius within 10 % (the metrics' `radius_turns`). Before: no radius
    turns (the preset rate of turn, 0.3 deg/s: about 1,340 m at 7 m/s). A radius under the rate the rudder
    limit gives (1,200 m here: 0.33 deg/s) is capped by it (about 1,900 m since the model follows the
    speed), as a preset rate of turn beyond it is."""
    from stand import drive
    from stand.scenario import loads

    text = (DIRECTED.format(panel="n2k").replace('dir = "port"', "").replace('"00:06:00"', '"00:12:00"')
            .replace("heading_deg = 160", "heading_deg = 100"))
    sc = loads(text + '\n[[event]]\nt = 5\naction = "radius"\nradius_m = 2500\n', "radius.toml")
    m = drive.run(sc, tmp_path, drive.RunSetup(progress=False))
    assert {"kind": "radius", "radius_m": 2500.0} in [{k: o[k] for k in ("kind", "radius_m")}
                                                      for o in m["orders"] if o["kind"] == "radius"]
    (rt,) = m["radius_turns"]
    assert rt["radius_set_m"] == 2500 and rt["points"] > 60
    assert abs(rt["radius_error_pct"]) <= 10.0, rt
