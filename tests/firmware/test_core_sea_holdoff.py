"""The sea law's hold-off (weather = auto) at the end of a turn, in NAV mode too (calmlaw, issue 12 item 4).

At the tick a turn's reference arrives the yaw activity restarts at ``cfg.swh`` (below the sea law's
threshold), so that the calm law brings the turn home (core change 11). The test keyed on MODE_TURN only: a
NAV turn onto the next leg (mode NAV, ``st.ntr`` = track.NTR_TURN) ended with the activity of the turn kept,
and the sea law came straight back in after it.
"""

from __future__ import annotations

from firmware.core import io, planned, track
from firmware.design.config import design_for
from firmware.settings import DEFAULTS

CFG = design_for("linearized", settings=DEFAULTS.with_changes(weather=io.WEATHER_AUTO)).config


def _ended_turn(mode: int, ntr: int) -> int:
    """The yaw activity after the tick on which the reference arrived (rem = rr = 0), from a high one."""
    st = io.State()
    st.mode = mode
    st.ntr = ntr
    st.wdb = 10 * CFG.sa0  # the turn's own yaw activity, far above the threshold
    planned._sea_weight(CFG, st, 0, 0, 0)
    return st.wdb


def test_the_planned_law_names_the_nav_turn_as_track_does() -> None:
    assert planned.NTR_TURN == track.NTR_TURN


def test_the_sea_law_is_held_off_when_a_nav_turn_ends() -> None:
    assert CFG.swh < 0 < CFG.sa0
    held = _ended_turn(io.MODE_TURN, track.NTR_TRACK)
    assert held < 0  # AUTO: the turn ended, the activity restarted at swh (as before)
    assert _ended_turn(io.MODE_NAV, track.NTR_TURN) == held  # main: 10 sa0 less 1/1024 of it
    # keeping the track (the line of sight's small re-aims): no hold-off
    assert _ended_turn(io.MODE_NAV, track.NTR_TRACK) > 9 * CFG.sa0
    assert _ended_turn(io.MODE_NAV, track.NTR_AFTER) > 9 * CFG.sa0
