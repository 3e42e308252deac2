"""Persistent settings: two alternating slots with version and CRC32; torn writes; corrupt stores."""

from __future__ import annotations

from pathlib import Path

import pytest

from firmware import settings as S
from firmware.core import Inputs, Outputs, State, io, reset, step
from firmware.design.banks import paper_bank
from firmware.design.config import build_design


def test_roundtrip_and_alternation() -> None:
    ee = S.MemEeprom()
    store = S.SettingsStore(ee)
    r = store.load()
    assert r.corrupt and r.settings == S.DEFAULTS  # erased store: defaults + alarm
    s1 = S.DEFAULTS.with_changes(rudder_limit=2000, bank="linearized")
    assert store.save(s1) == 0
    s2 = s1.with_changes(off_heading_limit=900, dwell=50)
    assert store.save(s2) == 1
    assert store.save(s2.with_changes(beta=250)) == 0
    r = S.SettingsStore(ee).load()
    assert not r.corrupt and r.valid_slots == 2
    assert r.settings == s2.with_changes(beta=250)
    assert r.slot == 0 and r.seq == 3


def test_all_fields_persist() -> None:
    ee = S.MemEeprom()
    s = S.Settings(rudder_limit=-5, off_heading_limit=1, off_heading_delay=2, beta=3, hysteresis=4, dwell=5,
                   rot=6, two_dof=0, bumpless=0, bank="x" * S.BANK_NAME_LEN)
    S.SettingsStore(ee).save(s)
    assert S.SettingsStore(ee).load().settings == s


def test_kill_at_any_byte_leaves_a_valid_copy() -> None:
    old = S.DEFAULTS.with_changes(rudder_limit=1111)
    new = S.DEFAULTS.with_changes(rudder_limit=2222)
    for cut in range(S.SLOT_SIZE + 1):
        ee = S.MemEeprom()
        store = S.SettingsStore(ee)
        store.save(S.DEFAULTS)
        store.save(old)
        # the next save goes to slot 0: tear it after `cut` bytes
        raw = S.encode_slot(new, 3)
        ee.write(0, raw[:cut])
        r = S.SettingsStore(ee).load()
        assert not r.corrupt
        assert r.settings in (old, new)
        if cut < S.SLOT_SIZE - 20:
            assert r.settings == old


def test_bit_flip_detected_by_crc() -> None:
    ee = S.MemEeprom()
    store = S.SettingsStore(ee)
    store.save(S.DEFAULTS.with_changes(rudder_limit=1234))
    for byte in range(S._USED):  # the padding after the CRC is not part of the record
        ee2 = S.MemEeprom()
        ee2.data[:] = ee.data
        ee2.data[byte] ^= 0x10
        r = S.SettingsStore(ee2).load()
        assert r.corrupt and r.settings == S.DEFAULTS


def test_other_version_is_not_loaded() -> None:
    ee = S.MemEeprom()
    raw = bytearray(S.encode_slot(S.DEFAULTS.with_changes(dwell=7), 1))
    raw[4] = 99  # version
    import zlib

    body_len = S._HEADER.size + S._BODY.size
    raw[body_len : body_len + 4] = (zlib.crc32(bytes(raw[:body_len])) & 0xFFFFFFFF).to_bytes(4, "little")
    ee.write(0, bytes(raw))
    assert S.SettingsStore(ee).load().corrupt


def test_sequence_wraps() -> None:
    ee = S.MemEeprom()
    ee.write(0, S.encode_slot(S.DEFAULTS.with_changes(dwell=1), 0xFFFFFFFF))
    ee.write(S.SLOT_SIZE, S.encode_slot(S.DEFAULTS.with_changes(dwell=2), 0))
    assert S.SettingsStore(ee).load().settings.dwell == 2


def test_file_eeprom(tmp_path: Path) -> None:
    f = tmp_path / "eeprom.bin"
    store = S.SettingsStore(S.FileEeprom(f))
    assert store.load().corrupt  # missing file
    store.save(S.DEFAULTS.with_changes(rot=1000))
    assert f.stat().st_size == 2 * S.SLOT_SIZE
    assert S.SettingsStore(S.FileEeprom(f)).load().settings.rot == 1000
    f.write_bytes(b"garbage")
    r = S.SettingsStore(S.FileEeprom(f)).load()
    assert r.corrupt and r.settings == S.DEFAULTS


@pytest.mark.parametrize("content", [b"", b"\x00" * 128, b"\xff" * 3, bytes(range(128))])
def test_corrupt_store_boots_standby_with_alarm(content: bytes, tmp_path: Path) -> None:
    f = tmp_path / "e.bin"
    f.write_bytes(content)
    r = S.SettingsStore(S.FileEeprom(f)).load()
    design = build_design(paper_bank(), r.settings)
    st, inp, out = State(), Inputs(), Outputs()
    reset(design.config, st, io.ALARM_SETTINGS_CORRUPT if r.corrupt else 0)
    step(design.config, st, inp, out)
    assert out.mode == io.MODE_STANDBY
    assert out.alarms_unacked & io.ALARM_SETTINGS_CORRUPT


def test_saved_settings_reach_the_core() -> None:
    ee = S.MemEeprom()
    S.SettingsStore(ee).save(S.DEFAULTS.with_changes(rudder_limit=2500, off_heading_limit=1000))
    r = S.SettingsStore(ee).load()
    design = build_design(paper_bank(), r.settings)
    st, inp, out = State(), Inputs(), Outputs()
    reset(design.config, st, 0)
    step(design.config, st, inp, out)
    assert out.rudder_limit == 2500 and out.off_heading_limit == 1000
    assert out.mode == io.MODE_STANDBY


def test_bumpless_round_trip_and_reaches_the_core() -> None:
    ee = S.MemEeprom()
    store = S.SettingsStore(ee)
    plain = S.DEFAULTS.with_changes(hysteresis=0, dwell=0, bumpless=0)
    store.save(plain)
    r = S.SettingsStore(ee).load()
    assert not r.corrupt and r.settings == plain and r.settings.bumpless == 0
    assert build_design(paper_bank(), r.settings).config.bumpless == 0
    store.save(plain.with_changes(bumpless=1))
    assert S.SettingsStore(ee).load().settings.bumpless == 1
    assert S.DEFAULTS.bumpless == 1 and build_design(paper_bank()).config.bumpless == 1


def _v1_slot(s: S.Settings, seq: int) -> bytes:
    """A slot exactly as format version 1 wrote it (written here by hand, not by encode_slot)."""
    import struct
    import zlib

    body = struct.pack("<4sHI", b"APST", 1, seq) + struct.pack(
        "<hHHHHHIB24s", s.rudder_limit, s.off_heading_limit, s.off_heading_delay, s.beta, s.hysteresis,
        s.dwell, s.rot, s.two_dof, s.bank.encode())
    raw = body + struct.pack("<I", zlib.crc32(body))
    return raw + b"\xff" * (S.SLOT_SIZE - len(raw))


def test_version_1_slot_still_loads_with_bumpless_default() -> None:
    """The layout change (version 2 appends ``bumpless``): an old slot migrates, it is not lost."""
    old = S.DEFAULTS.with_changes(rudder_limit=2500, dwell=0, hysteresis=0, bank="linearized")
    raw = _v1_slot(old, 5)
    assert raw == S.encode_slot(old, 5, version=1)
    ee = S.MemEeprom()
    ee.write(0, raw)
    store = S.SettingsStore(ee)
    r = store.load()
    assert not r.corrupt and r.slot == 0 and r.seq == 5
    assert r.settings == old and r.settings.bumpless == 1  # the behaviour before the field existed
    # the next save writes the present version into the other slot, the v1 slot stays as the older copy
    assert store.save(r.settings.with_changes(bumpless=0)) == 1
    assert ee.read(S.SLOT_SIZE + 4, 2) == S.FORMAT_VERSION.to_bytes(2, "little") == b"\x05\x00"
    r2 = S.SettingsStore(ee).load()
    assert r2.valid_slots == 2 and r2.slot == 1 and r2.settings.bumpless == 0


def test_version_1_slot_newer_than_a_version_2_slot_wins() -> None:
    ee = S.MemEeprom()
    ee.write(0, S.encode_slot(S.DEFAULTS.with_changes(bumpless=0, dwell=1), 7))
    ee.write(S.SLOT_SIZE, _v1_slot(S.DEFAULTS.with_changes(dwell=2), 8))
    r = S.SettingsStore(ee).load()
    assert r.slot == 1 and r.settings.dwell == 2 and r.settings.bumpless == 1


def test_corrupt_version_1_slot_and_unknown_version_take_the_alarm_path() -> None:
    for raw in (bytearray(_v1_slot(S.DEFAULTS, 1)), bytearray(S.encode_slot(S.DEFAULTS, 1))):
        flipped = bytearray(raw)
        flipped[20] ^= 0x01  # a field byte: the CRC (over the slot's own layout) catches it
        ee = S.MemEeprom()
        ee.write(0, bytes(flipped))
        r = S.SettingsStore(ee).load()
        assert r.corrupt and r.settings == S.DEFAULTS and r.slot == -1
    import zlib

    raw = bytearray(S.encode_slot(S.DEFAULTS, 1))
    raw[4] = S.FORMAT_VERSION + 1  # a future version this firmware does not know, with a valid CRC
    n = S._HEADER.size + S._BODY.size
    raw[n : n + 4] = (zlib.crc32(bytes(raw[:n])) & 0xFFFFFFFF).to_bytes(4, "little")
    ee = S.MemEeprom()
    ee.write(0, bytes(raw))
    r = S.SettingsStore(ee).load()
    assert r.corrupt and r.settings == S.DEFAULTS
    design = build_design(paper_bank(), r.settings)
    st, inp, out = State(), Inputs(), Outputs()
    reset(design.config, st, io.ALARM_SETTINGS_CORRUPT)
    step(design.config, st, inp, out)
    assert out.mode == io.MODE_STANDBY and out.alarms_unacked & io.ALARM_SETTINGS_CORRUPT


def test_version_2_slot_migrates_to_version_3_with_the_planned_law() -> None:
    """Version 3 appends law, weather, gear_rate: a version-2 slot loads with their defaults (the planned
    law is the new firmware's default), and the next save writes version 3."""
    old = S.DEFAULTS.with_changes(rudder_limit=1745, bumpless=0, law=0, weather=3, gear_rate=50)
    raw = S.encode_slot(old, 9, version=2)
    assert raw[4:6] == b"\x02\x00"
    ee = S.MemEeprom()
    ee.write(0, raw)
    store = S.SettingsStore(ee)
    r = store.load()
    assert not r.corrupt and r.seq == 9
    assert r.settings.rudder_limit == 1745 and r.settings.bumpless == 0
    # weather: the default, automatic since seaway (0 before)
    assert (r.settings.law, r.settings.weather, r.settings.gear_rate) == (1, 8, 25)
    store.save(r.settings.with_changes(law=0, weather=0))
    r2 = S.SettingsStore(ee).load()
    assert r2.slot == 1 and (r2.settings.law, r2.settings.weather) == (0, 0)
    assert ee.read(S.SLOT_SIZE + 4, 2) == S.FORMAT_VERSION.to_bytes(2, "little")


def test_version_3_slot_migrates_to_version_4_turning_at_the_preset_rate() -> None:
    """Version 4 appends turn_mode and radius: a version-3 slot loads with rate turns (as before) and the
    default radius; both then persist."""
    old = S.DEFAULTS.with_changes(rot=279253, law=0, gear_rate=50, turn_mode=1, radius=999)
    raw = S.encode_slot(old, 4, version=3)
    assert raw[4:6] == b"\x03\x00"
    ee = S.MemEeprom()
    ee.write(0, raw)
    store = S.SettingsStore(ee)
    r = store.load()
    assert not r.corrupt and (r.settings.rot, r.settings.law, r.settings.gear_rate) == (279253, 0, 50)
    assert (r.settings.turn_mode, r.settings.radius) == (0, 1852)
    store.save(r.settings.with_changes(turn_mode=1, radius=2500))
    r2 = S.SettingsStore(ee).load()
    assert r2.slot == 1 and (r2.settings.turn_mode, r2.settings.radius) == (1, 2500)
    assert ee.read(S.SLOT_SIZE + 4, 2) == S.FORMAT_VERSION.to_bytes(2, "little")


def test_turn_mode_and_radius_saved_from_the_core_outputs(tmp_path: Path) -> None:
    from firmware.core import autopilot
    from firmware.design.config import design_for
    from firmware.hal.settings_file import SettingsFile

    sf = SettingsFile(tmp_path / "settings.bin")
    d = design_for("paper")
    st, inp, out = State(), Inputs(), Outputs()
    autopilot.reset(d.config, st, 0)
    inp.cmd, inp.cmd_arg = io.CMD_SET_RADIUS, 2222
    step(d.config, st, inp, out)
    assert out.settings_dirty == 1 and out.radius == 2222
    inp.cmd, inp.cmd_arg = io.CMD_SET_TURN_MODE, io.TURN_RADIUS
    step(d.config, st, inp, out)
    assert out.settings_dirty == 1 and out.turn_mode == io.TURN_RADIUS
    sf.save_from(out)
    r = SettingsFile(tmp_path / "settings.bin")
    assert (r.settings.turn_mode, r.settings.radius) == (1, 2222)


def test_law_and_weather_reach_the_config() -> None:
    from firmware.design.config import design_for

    assert design_for("paper").config.law == io.LAW_PLANNED
    cfg = design_for("paper", settings=S.DEFAULTS.with_changes(law=0, weather=8, gear_rate=50)).config
    assert cfg.law == io.LAW_PAPER and cfg.weather == io.WEATHER_AUTO
    assert abs(cfg.order_rate - 2 * design_for("paper").config.order_rate) <= 1


def test_version_4_slot_migrates_to_version_5_with_the_nav_settings() -> None:
    """Version 5 appends xte_limit and lookahead and keeps 20 bytes of the bank name (24 before): a version-4
    slot loads with the core's old boot values (50 m, automatic lookahead) and its whole name; the next save
    writes version 5, the name cut at a character (a 2-byte character across byte 20 is left out whole)."""
    name = "a" * 19 + "\u00e9xy"  # 23 bytes: the e-acute's two bytes are the 20th and 21st
    old = S.DEFAULTS.with_changes(rudder_limit=1500, turn_mode=1, radius=900, bank=name)
    raw = S.encode_slot(old, 11, version=4)
    assert raw[4:6] == b"\x04\x00" and len(raw) == S.SLOT_SIZE
    ee = S.MemEeprom()
    ee.write(0, raw)
    store = S.SettingsStore(ee)
    r = store.load()
    assert not r.corrupt and r.seq == 11 and r.settings == old
    assert (r.settings.xte_limit, r.settings.lookahead) == (50, 0)
    assert store.save(r.settings.with_changes(xte_limit=120, lookahead=900)) == 1
    assert ee.read(S.SLOT_SIZE + 4, 2) == b"\x05\x00"
    r2 = S.SettingsStore(ee).load()
    assert r2.slot == 1 and r2.seq == 12 and not r2.corrupt
    assert (r2.settings.xte_limit, r2.settings.lookahead, r2.settings.radius) == (120, 900, 900)
    assert r2.settings.bank == "a" * 19  # cut before the character that did not fit
    assert S.bank_name("fixed-unom-sea4.toml") == "fixed-unom-sea4.toml"  # 20 bytes: whole


def test_version_5_layout_fits_the_slot() -> None:
    raw = S.encode_slot(S.DEFAULTS.with_changes(xte_limit=10000, lookahead=65535, bank="b" * 30), 1)
    used = S._HEADER.size + S._BODY.size + 4
    assert used <= S.SLOT_SIZE == 64 and raw[used:] == b"\xff" * (S.SLOT_SIZE - used)
    got = S.decode_slot(raw)
    assert got is not None and got[0].lookahead == 65535 and got[0].bank == "b" * S.BANK_NAME_LEN


def test_xte_limit_and_lookahead_saved_from_the_core_and_restored_at_boot(tmp_path: Path) -> None:
    """CMD_SET_XTE_LIMIT / CMD_SET_LOOKAHEAD mark the settings dirty; the node saves them like the others and
    the next boot's configuration starts with them (the core's outputs show them after reset)."""
    from firmware.core import autopilot
    from firmware.design.config import design_for
    from firmware.hal.settings_file import SettingsFile

    sf = SettingsFile(tmp_path / "settings.bin")
    d = design_for("paper")
    st, inp, out = State(), Inputs(), Outputs()
    autopilot.reset(d.config, st, 0)
    step(d.config, st, inp, out)
    assert (out.xte_limit, out.lookahead) == (50, 0)
    inp.cmd, inp.cmd_arg = io.CMD_SET_XTE_LIMIT, 120
    step(d.config, st, inp, out)
    assert out.settings_dirty == 1 and out.xte_limit == 120
    sf.save_from(out)
    inp.cmd, inp.cmd_arg = io.CMD_SET_LOOKAHEAD, 900
    step(d.config, st, inp, out)
    assert out.settings_dirty == 1 and out.lookahead == 900
    sf.save_from(out)
    r = SettingsFile(tmp_path / "settings.bin")
    assert (r.settings.xte_limit, r.settings.lookahead) == (120, 900) and not r.corrupt
    d2 = design_for("paper", settings=r.settings)
    assert (d2.config.xte_limit, d2.config.lookahead) == (120, 900)
    st2, inp2, out2 = State(), Inputs(), Outputs()
    autopilot.reset(d2.config, st2, 0)
    step(d2.config, st2, inp2, out2)
    assert (out2.xte_limit, out2.lookahead) == (120, 900)
