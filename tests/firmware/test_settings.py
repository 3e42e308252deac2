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
                   rot=6, two_dof=0, bank="x" * S.BANK_NAME_LEN)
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
    assert out.alarms & io.ALARM_SETTINGS_CORRUPT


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
