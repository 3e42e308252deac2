"""The raw codec against the golden vectors, canboat's layouts and its own rules."""

from __future__ import annotations

import pytest
from hypothesis import given
from hypothesis import strategies as st

from bus.n2k import ids, pgns
from bus.n2k.fastpacket import split_frames
from bus.n2k.pgns import DecodeError, EncodeError, decode_raw, encode_raw


def _raw_and_text(message: dict) -> tuple[dict[str, int], dict[str, str]]:
    raw = {k: v["raw"] for k, v in message["fields"].items() if v.get("raw") is not None}
    text = {k: v["value"] for k, v in message["fields"].items() if v.get("raw") is None}
    return raw, text


def test_every_golden_payload_encodes_byte_for_byte(golden):
    assert len(golden["messages"]) == 14
    for m in golden["messages"]:
        raw, text = _raw_and_text(m)
        assert encode_raw(m["pgn"], {**raw, **text}).hex().upper() == m["payload_hex"], m["pgn"]


def test_every_golden_payload_decodes_to_the_recorded_raw_values(golden):
    for m in golden["messages"]:
        raw, text = _raw_and_text(m)
        payload = bytes.fromhex(m["payload_hex"])
        assert decode_raw(m["pgn"], payload) == raw, m["pgn"]
        assert pgns.decode_text(m["pgn"], payload) == text
        assert pgns.get(m["pgn"]).reserved_ok(payload)


def test_golden_frames_and_identifiers(golden, golden_log):
    """Identifiers, and the fast-packet frames with the recorded sequence counter, byte for byte."""
    for m in golden["messages"]:
        payload = bytes.fromhex(m["payload_hex"])
        can_id = ids.compose(m["priority"], m["pgn"], m["source"], m["destination"])
        assert f"{can_id:08X}" == m["can_id"]
        assert ids.split(can_id) == (m["priority"], m["pgn"], m["source"], m["destination"])
        if m["transport"] == "fast-packet":
            seq = int(m["frames"][0].split("#")[1][:2], 16) >> 5
            frames = [f"{can_id:08X}#{f.hex().upper()}" for f in split_frames(payload, seq)]
        else:
            frames = [f"{can_id:08X}#{payload.hex().upper()}"]
        assert frames == m["frames"]
        assert [golden_log[i - 1].split()[-1] for i in m["log_lines"]] == frames


def test_layouts_match_canboat_database():
    """Every PgnDef field: offset, length, resolution and kind as in canboat 9 (inside PyPI nmea2000)."""
    from nmea2000._canboat import Database

    db = Database("si")
    kinds = {
        pgns.NUMBER: {"NUMBER", "DURATION", "DATE", "TIME"},
        pgns.LOOKUP: {"LOOKUP", "INDIRECT_LOOKUP"},
        pgns.RESERVED: {"RESERVED"},
        pgns.SPARE: {"SPARE"},
        pgns.STRING_FIX: {"STRING_FIX"},
        pgns.PGN_FIELD: {"PGN"},
    }
    for d in pgns.PGNS.values():
        variants = [v for v in db.pgn_variants(d.pgn) if v.id == d.id]
        assert variants, f"{d.pgn} {d.id} is not a standard PGN in canboat"
        theirs = [(f.bit_offset, f.bit_length, f.field_type) for f in variants[0].fields]
        ours = [(f.offset, f.length, f) for f in d.fields]
        # 129029 is sent with 0 reference stations (no repeats); 129285: its fixed rows (encode_route_wp)
        if variants[0].repeating_sets and d.pgn in (129029, 129285):
            theirs = theirs[: len(ours)]
        assert len(theirs) == len(ours), d.pgn
        for (off, n, kind), (o2, n2, f) in zip(theirs, ours, strict=True):
            assert (off, n) == (o2, n2), (d.pgn, f.name)
            assert kind in kinds[f.kind], (d.pgn, f.name, kind)
        for ft, f in zip(variants[0].fields[: len(d.fields)], d.fields, strict=True):
            if f.kind == pgns.NUMBER and ft.resolution is not None:
                assert ft.resolution == pytest.approx(f.resolution, rel=1e-9), (d.pgn, f.name)
            if f.kind not in (pgns.RESERVED, pgns.SPARE):
                assert ft.id == f.name, d.pgn
        assert (variants[0].packet_type == "Fast") == d.fast, d.pgn


def test_no_non_standard_pgn_so_no_dbc_needed():
    """The project only puts standard PGNs on the bus: nothing needs a DBC file."""
    from nmea2000._canboat import Database

    db = Database("si")
    for pgn in pgns.PGNS:
        assert db.pgn_variants(pgn), pgn
        proprietary = pgn in (0xEF00, 0x1EF00) or 0xFF00 <= pgn <= 0xFFFF or 0x1FF00 <= pgn <= 0x1FFFF
        assert not proprietary, pgn


def test_missing_fields_are_not_available_and_reserved_bits_ones():
    p = encode_raw(127245, {"position": -873})
    assert p.hex().upper() == "FFFFFF7F97FCFFFF"
    raw = decode_raw(127245, p)
    assert raw["angleOrder"] == 0x7FFF and raw["instance"] == 255 and raw["directionOrder"] == 7
    p = encode_raw(
        60928,
        {
            "uniqueNumber": 0,
            "manufacturerCode": 0,
            "deviceInstanceLower": 0,
            "deviceInstanceUpper": 0,
            "deviceFunction": 0,
            "deviceClass": 0,
            "systemInstance": 0,
            "industryGroup": 0,
            "arbitraryAddressCapable": 0,
        },
    )
    assert p == bytes(8)  # the spare bit stays zero
    assert len(encode_raw(59904, {"pgn": 60928})) == 3


@pytest.mark.parametrize(
    ("pgn", "fields"),
    [
        (127250, {"heading": 65536}),
        (127250, {"heading": -1}),
        (127250, {"variation": 32768}),
        (127250, {"variation": -32769}),
        (127250, {"reference": 4}),
        (127250, {"nope": 1}),
        (127250, {"reserved": 0}),
        (127250, {"heading": 1.5}),
        (127250, {"heading": True}),
        (126996, {"modelId": "x" * 33}),
        (126996, {"modelId": 5}),
        (999999, {}),
    ],
)
def test_strict_encode_errors(pgn, fields):
    with pytest.raises(EncodeError):
        encode_raw(pgn, fields)


def test_decode_errors():
    with pytest.raises(DecodeError):
        decode_raw(127250, b"\x01\x02")
    with pytest.raises(DecodeError):
        decode_raw(12345, bytes(8))
    assert (
        decode_raw(127250, bytes.fromhex("012154FF7F4CFEFC") + b"\xff")["heading"] == 21537
    )  # excess ignored


def test_signed_sign_extension_boundaries():
    for v in (-32768, -1, 0, 1, 32766):
        assert decode_raw(127245, encode_raw(127245, {"position": v}))["position"] == v
    assert decode_raw(127251, encode_raw(127251, {"rate": -(2**31)}))["rate"] == -(2**31)


@pytest.mark.parametrize("pgn", sorted(pgns.PGNS))
def test_roundtrip_all_ones_and_zeros(pgn):
    d = pgns.get(pgn)
    for pick in (lambda f: pgns.min_valid(f), lambda f: pgns.na_value(f), lambda f: 0):
        values: dict[str, int | str] = {}
        for f in d.data_fields:
            values[f.name] = "AB" if f.kind == pgns.STRING_FIX else pick(f)
        out = d.decode(d.encode(values))
        assert out == {k: v for k, v in values.items() if not isinstance(v, str)}


@given(st.data())
def test_roundtrip_random_127237(data):
    d = pgns.get(127237)
    values = {
        f.name: data.draw(st.integers(pgns.min_valid(f), pgns.na_value(f)), label=f.name)
        for f in d.data_fields
    }
    payload = d.encode(values)
    assert len(payload) == 21
    assert d.decode(payload) == values
    assert d.reserved_ok(payload)


def test_ids_pdu1_pdu2_rules():
    assert ids.compose(6, 59904, 0x10, 0x23) == 0x18EA2310
    assert ids.split(0x18EA2310) == (6, 59904, 0x10, 0x23)
    assert ids.split(0x98EAFF10) == (6, 59904, 0x10, 255)  # the EFF flag is ignored
    assert ids.compose(2, 127250, 0x23) == 0x09F11223
    with pytest.raises(ValueError):
        ids.compose(2, 127250, 0x23, 0x10)  # broadcast PGN cannot be addressed
    with pytest.raises(ValueError):
        ids.compose(8, 127250, 0x23)
    with pytest.raises(ValueError):
        ids.compose(6, 59905, 0x23)
    assert ids.is_pdu1(126208) and not ids.is_pdu1(127237)
