"""Repeated change-heading presses and unambiguous times in the event language (issue 12, issue 14 item 6)."""

from __future__ import annotations

import pytest

from events.parse import EventError, parse_cli, parse_time
from plant_emulator.timeline import collect


def test_presses_on_the_command_line_are_played_one_by_one():
    got = [(e.t, e.action, e.params) for e in collect(["10:heading_change=90,3,10"], None)]
    assert got == [(t, "heading_change", {"delta_deg": 90.0}) for t in (10.0, 20.0, 30.0)]
    got = [e.t for e in collect(["5:heading_change=delta_deg=-100,presses=2"], None)]
    assert got == [5.0, 10.0]  # default 5 s apart
    with pytest.raises(EventError, match="presses"):
        parse_cli("5:heading_change=10,0")


def test_two_fields_are_minutes_and_seconds():
    assert parse_time("25:00") == 1500.0 and parse_time("01:25:00") == 5100.0
    for bad in ("1:75", "0:61:00", "-1:00", "1::2"):
        with pytest.raises(ValueError):
            parse_time(bad)
