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
