"""The wire as real decoders read it (issue 14 item 8): the heartbeat interval, the proprietary PGNs in
`stand sniff`, 127237 lines without their unavailable fields, the channel name in `stand record`."""

from __future__ import annotations

import argparse
import threading

import can
import pytest
from nmea2000 import NMEA2000Decoder

from bus import record, sniff
from bus.n2k import ids, pgns, proprietary, units
from bus.n2k.claim import make_name
from bus.n2k.node import N2kNode

# canboat's own regression samples of 126993 (database/pgns/126993-heartbeat.yaml, canboat 8.0.0-beta3):
# the Data transmit offset in milliseconds (canboat #696; a Furuno FAP-7011C autopilot sends 0xEA60 = 60 s)
CANBOAT_HEARTBEATS = [
    ("3c,00,d1,0c,ff,ff,ff,ff", 0.060, 209),
    ("60,ea,9b,cc,ff,ff,ff,ff", 60.000, 155),
    ("70,17,9c,cc,ff,ff,ff,ff", 6.000, 156),
]


@pytest.mark.parametrize("hexbytes,seconds,seq", CANBOAT_HEARTBEATS)
def test_heartbeat_interval_reads_as_canboats_database(hexbytes, seconds, seq):
    payload = bytes(int(b, 16) for b in hexbytes.split(","))
    si = units.to_si(126993, pgns.decode_raw(126993, payload))
    assert si["dataTransmitOffset"] == pytest.approx(seconds, abs=1e-9)
    assert si["sequenceCounter"] == seq
    # PyPI nmea2000 (an independent decoder) reads the same
    r = NMEA2000Decoder(units="si").decode(
        can.Message(arbitration_id=ids.compose(7, 126993, 1), is_extended_id=True, data=payload)
    )
    assert {f.id: f.value for f in r.fields}["dataTransmitOffset"] == pytest.approx(seconds)


def test_node_heartbeat_says_60_s_as_ttlappalainen_writes_it(new_bus, clock, drain):
    """60 s on the wire is 60000 (0xEA60), what ttlappalainen's SetN2kPGN126993 writes for 60000 ms."""
    tx, spy = new_bus(), new_bus()
    node = N2kNode(tx, make_name("autopilot", 4242), 42, clock=clock)
    node.start()
    clock.advance(0.3)
    node.poll()
    hb = [m for m in drain(spy) if ids.pgn_of(m.arbitration_id) == 126993]
    assert hb and bytes(hb[0].data[:2]) == b"\x60\xea"


def _msg(pgn: int, src: int, payload: bytes, prio: int = 3) -> can.Message:
    return can.Message(arbitration_id=ids.compose(prio, pgn, src), is_extended_id=True, data=payload)


def test_sniff_decodes_the_projects_proprietary_pgns():
    dec = sniff.N2kDecoder()
    status = dec.decode(_msg(65300, 20, proprietary.encode_status(1, 2, 0b11, 0b01, 31416, 7)))
    assert status is not None and status.description == "steering-stand: Autopilot status extension"
    assert status.fields["mode"] == 1 and status.fields["controller"] == 2 and status.fields["switches"] == 7
    assert status.fields["setpoint"] == pytest.approx(3.1416)
    line = sniff.format_text(status)
    assert "Unknown PGN" not in line and "setpoint=180.00°" in line
    assert "alarms=off_heading|heading_lost (0x03)" in line and "alarmsUnacked=off_heading (0x01)" in line
    cmd = dec.decode(_msg(65301, 30, proprietary.encode_command(proprietary.CMD_ACK)))
    assert cmd is not None and cmd.description == "steering-stand: Autopilot command"
    assert "command=Acknowledge (1)" in sniff.format_text(cmd)


def test_sniff_names_other_proprietary_pgns_as_canboat_does():
    dec = sniff.N2kDecoder()
    # canboat's own sample of 65280 (B & G, manufacturer 381, marine): its fallback description
    bg = dec.decode(_msg(65280, 8, bytes.fromhex("7d99080100030000"), prio=7))
    assert bg is not None
    assert bg.description == "0xFF00-0xFFFF: Manufacturer Proprietary single-frame non-addressed"
    assert bg.fields["manufacturerCode"] == 381 and bg.fields["industryCode"] == 4
    assert bg.fields["data"] == "080100030000"
    # 65300 under another manufacturer's header (BEP Marine, 295) is not ours: not decoded as ours
    bep = dec.decode(_msg(65300, 9, bytes([295 & 0xFF, (295 >> 8) | 0x98, 1, 2, 3, 4, 5, 6])))
    assert bep is not None and bep.description.startswith("0xFF00-0xFFFF: Manufacturer Proprietary")
    assert bep.fields["manufacturerCode"] == 295 and "mode" not in bep.fields
    assert "Manufacturer Proprietary single-frame non-addressed" in sniff.format_text(bep)
    # a proprietary fast packet (130816-131071) is reassembled, as canboat does
    from bus.n2k.fastpacket import split_frames

    done = [dec.decode(_msg(130840, 5, f, prio=7)) for f in split_frames(bytes(range(20)), 0)]
    assert done[-1] is not None and all(x is None for x in done[:-1])
    assert done[-1].description == "0x1FF00-0x1FFFF: Manufacturer Specific fast-packet non-addressed"
    assert done[-1].fields["data"] == bytes(range(2, 20)).hex().upper()
    # a PGN outside the proprietary ranges with no layout stays unknown
    unk = dec.decode(_msg(130311, 5, bytes(8), prio=5))
    assert unk is not None and unk.description == "Unknown PGN"


def test_127237_line_leaves_unavailable_fields_out():
    si = {"steeringMode": 4, "headingToSteerCourse": 0.7854, "rudderLimit": 0.6109, "vesselHeading": 0.7}
    payload = pgns.encode_raw(127237, units.from_si(127237, si))
    dec = sniff.N2kDecoder()
    from bus.n2k.fastpacket import split_frames

    m = None
    for f in split_frames(payload, 0):
        m = dec.decode(_msg(127237, 20, f, prio=2))
    assert m is not None
    line = sniff.format_text(m)
    assert "n/a" not in line and "headingToSteerCourse=45.00°" in line and "rudderLimit=35.00°" in line
    assert "track=" not in line and "radiusOfTurnOrder" not in line
    full = sniff.format_text(m, all_fields=True)
    assert "track=n/a" in full and "radiusOfTurnOrder=n/a" in full
    assert len(line) < len(full) - 200  # about 500 characters of n/a before


def test_record_zenoh_writes_the_channels_name_and_log2asc_reads_it(tmp_path):
    import shutil
    import subprocess

    from tests.bus.test_transport_zenoh import endpoint
    from tests.bus.waiting import wait_until

    ep = endpoint()
    out = tmp_path / "rec.log"
    tx = can.Bus(interface="zenoh", channel="vcan0", listen=ep, ignore_config=True)
    args = argparse.Namespace(can=f"zenoh:{ep}", interface=None, channel=None, out=str(out), append=False,
                              iface=None, duration=20.0, count=3, json=False)
    result: list[int] = []
    th = threading.Thread(target=lambda: result.append(record.run(args)))
    th.start()
    try:
        wait_until(lambda: tx.wait_for_receivers(0.2), "the recorder's subscription")
        for i in range(3):
            tx.send(can.Message(arbitration_id=0x09F11223, is_extended_id=True, data=bytes([i] * 8)))
        th.join(20)
    finally:
        tx.shutdown()
    assert result == [0]
    lines = out.read_text().splitlines()
    assert len(lines) == 3 and all(" vcan0 09F11223#" in ln for ln in lines), lines
    if shutil.which("log2asc"):  # can-utils: selects the lines by interface name
        asc = tmp_path / "rec.asc"
        subprocess.run(["log2asc", "-I", str(out), "-O", str(asc), "vcan0"], check=True, timeout=30)
        body = [ln for ln in asc.read_text().splitlines() if "9F11223" in ln.upper()]
        assert len(body) == 3
