"""Issue 12 (seaway2): no off-heading alarm in a planned turn without a fault, in a seaway. The crossing's
leg 2 raised one in its -97.2 deg change at the Gulf of La Spezia's mouth: the ship slowing from 5.2 to
2.4 m/s in the turn with the wind on the new heading's bow, the rudder on its stop for minutes, and the
reference, waiting for it, coming down to the ship's rate of turn only at a_max: it trailed the ship's falling
rate and ran 10.7 deg ahead. The shipped cut of that change (law-cross-mouth, seed 5) on main e52b4c2: the
alarm 444 s after the order; now the reference comes down at 2**HOLD_SHIFT a_max, without the wait's
acceleration feedforward (planned._reference)."""

from __future__ import annotations

import csv
import math


def _lag_deg(row: dict[str, str]) -> float:
    d = float(row["setpoint_deg"]) - float(row["heading_deg"])
    return (d + 180.0) % 360.0 - 180.0


def test_the_mouth_turn_slowing_in_a_seaway_raises_no_off_heading_alarm(tmp_path):
    from stand import drive as runner
    from stand import scenario as S

    sc = S.load(S.resolve("law-cross-mouth"))
    m = runner.run(sc, tmp_path, runner.RunSetup(progress=False))
    assert [a for a in m["alarms"] if a["alarm"] == "off_heading"] == []  # main e52b4c2: raised at 744 s
    (c,) = m["course_changes"]
    assert math.isclose(c["change_deg"], -97.2, abs_tol=0.1) and c["as_ordered"]
    with open(tmp_path / "timeseries.csv", newline="") as f:
        rows = [r for r in csv.DictReader(f) if float(r["t"]) > 300.0]
    lag = max(abs(_lag_deg(r)) for r in rows)
    assert lag < 7.0, lag  # main e52b4c2: 10.7 deg (the limit 10 deg); seaway2: 5.0 deg
    assert sum(1 for r in rows if r["mode"] == "TURN") * 5.0 < 900.0  # the wait ends: the turn is done
