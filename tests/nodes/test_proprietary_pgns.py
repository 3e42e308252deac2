"""The proprietary PGNs 65300 / 65301: the `PgnDef` rows of `bus.n2k.pgns.PROPRIETARY` (the owner) agree
with `firmware/hal/steering_stand.dbc` field by field (read with cantools), `bus.n2k.proprietary` (the
encoders of the HAL and the panel) encodes and decodes through them, and their alarm-bit names are the
firmware core's alarm bits."""

from __future__ import annotations

from pathlib import Path

import cantools
import pytest

from bus.n2k import ids, pgns
from bus.n2k import proprietary as status_pgn
from firmware.core import io as core_io

DBC = Path(__file__).resolve().parents[2] / "firmware" / "hal" / "steering_stand.dbc"


@pytest.fixture(scope="module")
def db():
    return cantools.database.load_file(str(DBC))


@pytest.mark.parametrize("pgn", sorted(pgns.PROPRIETARY))
def test_dbc_agrees_with_the_pgn_table_field_by_field(db, pgn):
    d = pgns.PROPRIETARY[pgn]
    msg = db.get_message_by_frame_id(ids.compose(d.priority, pgn, 0))
    assert msg.is_extended_frame and msg.length == d.length
    assert ids.split(msg.frame_id) == (d.priority, pgn, 0, ids.GLOBAL)
    ours = {f.name: f for f in d.fields if f.kind != pgns.RESERVED}
    assert [s.name for s in msg.signals] == list(ours)
    for s in msg.signals:
        f = ours[s.name]
        assert (s.start, s.length, s.is_signed) == (f.offset, f.length, f.signed), s.name
        assert s.byte_order == "little_endian"
        assert s.scale == pytest.approx(f.resolution, rel=1e-12) and s.offset == 0
        assert (s.unit or "") == f.unit, s.name
        choices = {k: str(v) for k, v in (s.choices or {}).items()}
        if f.kind == pgns.LOOKUP and f.lookup.startswith("STEERING_STAND_"):  # the project's own lookups
            assert choices == pgns.LOOKUPS[f.lookup], s.name
    covered = 0
    for f in d.fields:
        covered |= f.mask << f.offset
    assert covered == (1 << (8 * d.length)) - 1  # every bit of the frame has its row (reserved included)


def test_the_hal_frames_decode_with_cantools_to_what_was_encoded(db):
    status = db.get_message_by_name("AutopilotStatusExt")
    payload = status_pgn.encode_status(2, 3, 0b1000010, 0b10, 15708, 260)
    v = status.decode(payload, decode_choices=False)
    assert v["manufacturerCode"] == status_pgn.MANUFACTURER == 2000
    assert v["industryCode"] == pgns.INDUSTRY_MARINE
    assert (v["mode"], v["controller"], v["alarms"], v["alarmsUnacked"], v["switches"]) == (2, 3, 66, 2, 4)
    assert v["setpoint"] == pytest.approx(1.5708)
    assert pgns.proprietary_header_ok(payload)
    assert status_pgn.decode_status(payload) == {"mode": 2, "controller": 3, "alarms": 66, "alarmsUnacked": 2,
                                                 "setpoint": 15708, "switches": 4}
    command = db.get_message_by_name("AutopilotCommand")
    c = command.decode(status_pgn.encode_command(status_pgn.CMD_CHANGE_HEADING, -1745), decode_choices=False)
    assert c["command"] == pgns.CMD_CHANGE_HEADING and c["arg"] == pytest.approx(-0.1745)
    other = bytes([0x01, 0x00]) + payload[2:]  # another manufacturer's 65300
    assert not pgns.proprietary_header_ok(other) and status_pgn.decode_status(other) is None


def test_alarm_bit_names_are_the_core_alarm_bits():
    names = pgns.BITLOOKUPS["STEERING_STAND_ALARM"]
    core = {n[len("ALARM_"):].lower(): getattr(core_io, n) for n in dir(core_io)
            if n.startswith("ALARM_") and n != "ALARM_COUNT"}
    assert {name: 1 << bit for bit, name in names.items()} == core
    assert len(names) == core_io.ALARM_COUNT
    for f in ("alarms", "alarmsUnacked"):
        fd = pgns.PROPRIETARY[pgns.STATUS_EXT_PGN].field(f)
        assert fd.kind == pgns.BITLOOKUP and fd.lookup == "STEERING_STAND_ALARM"
        # 65300 carries the first 8 bits (the heading mode's and the cross-track limit); 65302 all 16
        assert fd.length == 8 and min(names) == 0 and max(names) < 16
        wide = pgns.PROPRIETARY[pgns.ALARMS_PGN].field(f)
        assert wide.kind == pgns.BITLOOKUP and wide.lookup == "STEERING_STAND_ALARM" and wide.length == 16


def test_65302_decodes_with_cantools_and_merges_into_65300(db):
    """NAV's alarm bits 8-13 reach the wire: 65302 carries both sets in 16 bits; a reader (`WideAlarms`)
    takes bits 8-15 for a 65300 from the 65302 received since the previous 65300, none: zero."""
    al = core_io.ALARM_POSITION_LOST | core_io.ALARM_XTE
    un = al | core_io.ALARM_WHEEL_OVER
    assert status_pgn.alarms_wide(al, un) and not status_pgn.alarms_wide(0xFF, 0x80)
    payload = status_pgn.encode_alarms(al, un)
    v = db.get_message_by_name("AutopilotAlarms").decode(payload, decode_choices=False)
    assert (v["alarms"], v["alarmsUnacked"], v["manufacturerCode"]) == (al, un, 2000)
    assert status_pgn.decode_alarms(payload) == {"alarms": al, "alarmsUnacked": un}
    assert status_pgn.decode_alarms(bytes([0x01, 0x00]) + payload[2:]) is None  # another manufacturer's
    wide = status_pgn.WideAlarms()
    st = status_pgn.decode_status(status_pgn.encode_status(5, 1, al, un, 0, 0))
    assert st is not None and (st["alarms"], st["alarmsUnacked"]) == (al & 0xFF, un & 0xFF)  # old readers
    wide.alarms(payload)
    got = wide.status(st)
    assert (got["alarms"], got["alarmsUnacked"]) == (al, un)
    got = wide.status(st)  # the next cycle without a 65302: bits 8-15 clear
    assert (got["alarms"], got["alarmsUnacked"]) == (al & 0xFF, un & 0xFF)
    from bus.sniff import layout_of

    row = layout_of(pgns.ALARMS_PGN, payload)  # `stand sniff` decodes it as ours
    assert row is not None and row.decode(payload)["alarms"] == al
