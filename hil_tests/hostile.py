"""Hostile-input targets shared by the property tests (tests/hostile/) and the fuzz campaign
(bench/fuzz_campaign.py).

Each target takes one input, runs it through the project's own receiving code exactly as a node does, and
returns the list of *out-of-range values that reached the controller* (the firmware core's `Inputs`
record, filled by the HAL's `InputLatch`). An exception escaping a target is an uncaught exception: a bug.

* `N0183Target`: `bus.nmea0183.parse_line` (only `NmeaError` may escape it, by contract), `to_si` of what
  it accepts (finite values only), the receiver's `SentenceGate.feed` (never raises) and the firmware HAL's
  NMEA 0183 driver `N0183Input.feed` (never raises) into an `InputLatch`, then `fill(Inputs)`.
* `N2kTarget`: `bus.n2k.pgns.decode_raw` (only `DecodeError` may escape), `bus.n2k.units.to_si` of what it
  decodes (finite values), and the HAL's `N2kInput.feed` (never raises), then `fill(Inputs)`.
* `FastPacketTarget`: `bus.n2k.fastpacket.Reassembler.push` over a frame sequence: never raises, delivers
  only payloads of the declared length (at most 223 bytes) that were sent as one message.

The command policy is `any` (every source may command): the worst case for what reaches the core.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Iterable
from typing import Any

from bus.n2k import pgns as n2k_pgns
from bus.n2k import units as n2k_units
from bus.n2k.fastpacket import MAX_PAYLOAD, Reassembler
from bus.nmea0183 import NmeaError, SentenceGate, parse_line, to_si
from firmware.core import io as core_io
from firmware.hal import wire
from firmware.hal.accept import AcceptPolicy
from firmware.hal.inputs import InputLatch
from firmware.hal.n0183_in import N0183Input
from firmware.hal.n2k_in import N2kInput
from firmware.node import Codes  # the command codes under the names the HAL drivers use

QUIET = logging.getLogger("hil_tests.hostile")
QUIET.addHandler(logging.NullHandler())
QUIET.propagate = False
for _name in ("firmware.hal", "bus.nmea0183", "bus"):
    logging.getLogger(_name).setLevel(logging.CRITICAL)




# what the core may receive: (lo, hi) of each sample, and of each command's argument
SAMPLE_RANGES = {
    "heading": (0, wire.HEADING_MAX),
    "rot": (-wire.ROT_MAX, wire.ROT_MAX),
    "stw": (0, wire.STW_MAX),
    "rudder": (-wire.RUDDER_MAX, wire.RUDDER_MAX),
}
COMMAND_RANGES = {
    core_io.CMD_NONE: (0, 0),
    core_io.CMD_ENGAGE: (0, 0),
    core_io.CMD_STANDBY: (0, 0),
    core_io.CMD_ACK: (0, 0),
    core_io.CMD_SET_HEADING: (0, wire.HEADING_MAX),
    core_io.CMD_CHANGE_HEADING: (-(wire.HEADING_FULL // 2), wire.HEADING_FULL // 2),
    # the wire fields allow 0; the core clamps limits to its minimum (1 degree), see firmware/core/io.py
    core_io.CMD_SET_RUDDER_LIMIT: (0, wire.RUDDER_MAX),
    core_io.CMD_SET_OFF_HEADING_LIMIT: (0, wire.HEADING_FULL // 2),
    core_io.CMD_OVERRIDE_RUDDER: (-wire.RUDDER_MAX, wire.RUDDER_MAX),
    # issue 12's turn orders (127237 / HTC): a heading with a direction, the rate of turn, radius, turn mode
    core_io.CMD_SET_HEADING_STBD: (0, wire.HEADING_MAX),
    core_io.CMD_SET_HEADING_PORT: (0, wire.HEADING_MAX),
    core_io.CMD_SET_ROT: (1, wire.ROT_MAX),
    core_io.CMD_SET_RADIUS: (wire.RADIUS_MIN, wire.RADIUS_MAX),
    core_io.CMD_SET_TURN_MODE: (core_io.TURN_RATE, core_io.TURN_RADIUS),
    # issue 19's track control: 127237 Steering Mode 5 (no argument); the XTE limit and the lookahead have no
    # wire command yet (the core clamps them: firmware/core/io.py)
    core_io.CMD_NAV: (0, 0),
    core_io.CMD_SET_XTE_LIMIT: (core_io.XTE_LIMIT_MIN, core_io.XTE_LIMIT_MAX),
    core_io.CMD_SET_LOOKAHEAD: (0, core_io.LOOKAHEAD_MAX),
}
# the track inputs (129283, 129284, 129285; XTE, APB, RMB): (lo, hi) of each, and their fresh flags
TRACK_RANGES = {
    "xte": (-wire.XTE_MAX, wire.XTE_MAX),
    "btk": (0, wire.HEADING_MAX),
    "bwp": (0, wire.HEADING_MAX),
    "dwp": (0, wire.DIST_MAX),
    "bnx": (0, wire.HEADING_MAX),
    "arrival": (0, core_io.NAV_ARRIVAL | core_io.NAV_PERPENDICULAR),
}
TRACK_FLAGS = ("xte_fresh", "nav_fresh", "bnx_ok")


def check_inputs(inp: Any) -> list[str]:
    """Out-of-range or non-integer values in one tick's core `Inputs` record."""
    bad = []
    for name, (lo, hi) in SAMPLE_RANGES.items():
        v = getattr(inp, name)
        fresh = getattr(inp, name + "_fresh")
        if fresh not in (0, 1) or type(fresh) is not int:
            bad.append(f"{name}_fresh = {fresh!r}")
        if type(v) is not int or not lo <= v <= hi:
            bad.append(f"{name} = {v!r} outside {lo}..{hi}")
    for name, (lo, hi) in TRACK_RANGES.items():
        v = getattr(inp, name)
        if type(v) is not int or not lo <= v <= hi:
            bad.append(f"{name} = {v!r} outside {lo}..{hi}")
    for name in TRACK_FLAGS:
        if getattr(inp, name) not in (0, 1) or type(getattr(inp, name)) is not int:
            bad.append(f"{name} = {getattr(inp, name)!r}")
    rng = COMMAND_RANGES.get(inp.cmd)
    if type(inp.cmd) is not int or rng is None:
        bad.append(f"cmd = {inp.cmd!r} unknown")
    elif type(inp.cmd_arg) is not int or not rng[0] <= inp.cmd_arg <= rng[1]:
        bad.append(f"cmd {inp.cmd} arg = {inp.cmd_arg!r} outside {rng[0]}..{rng[1]}")
    return bad


def drain(latch: InputLatch) -> list[str]:
    """Fill `Inputs` until the command queue is empty; every record checked."""
    bad: list[str] = []
    while True:
        inp = core_io.Inputs()
        queued = bool(latch.commands)
        latch.fill(inp, core_io.CMD_NONE)
        bad += check_inputs(inp)
        if not queued:
            return bad


def _finite(values: dict[str, Any]) -> list[str]:
    return [f"{k} = {v!r}" for k, v in values.items()
            if isinstance(v, float) and not math.isfinite(v)]


class N0183Target:
    """One NMEA 0183 line (bytes) through the bus parser, the gate and the firmware HAL driver."""

    name = "nmea0183"

    def __init__(self) -> None:
        self.gate = SentenceGate(sentences=None, talkers=None, logger=QUIET, clock=lambda: 0.0)
        self.latch = InputLatch()
        self.hal = N0183Input(self.latch, Codes, AcceptPolicy(any=True), heading=True, speed=True,
                              rudder=True)
        self.accepted = 0

    def __call__(self, data: bytes) -> list[str]:
        bad: list[str] = []
        text = data.decode("latin-1")
        for arg in (data, text):
            try:
                s = parse_line(arg, talkers=None)
            except NmeaError:
                continue
            self.accepted += 1
            bad += [f"to_si {x}" for x in _finite(to_si(s))]
        self.gate.feed(data)
        self.hal.feed(text, port="fuzz")
        return bad + drain(self.latch)


# PGNs the autopilot's HAL reads, and the rest of the table
HAL_PGNS = (127250, 127251, 128259, 127245, 127237, 60928, 65301)


class N2kTarget:
    """One NMEA 2000 message (PGN, source, payload) through the raw codec, the SI layer and the HAL."""

    name = "n2k"

    def __init__(self) -> None:
        self.latch = InputLatch()
        self.hal = N2kInput(self.latch, Codes, AcceptPolicy(any=True), heading=True, speed=True, rudder=True)
        self.decoded = 0

    def __call__(self, pgn: int, src: int, payload: bytes) -> list[str]:
        bad: list[str] = []
        try:
            raw = n2k_pgns.decode_raw(pgn, payload)
        except n2k_pgns.DecodeError:
            raw = None
        if raw is not None:
            self.decoded += 1
            if any(type(v) is not int for v in raw.values()):
                bad.append(f"decode_raw {pgn}: non-integer field")
            bad += [f"to_si {pgn} {x}" for x in _finite(n2k_units.to_si(pgn, raw))]
        self.hal.feed(pgn, src, payload)
        return bad + drain(self.latch)


class FastPacketTarget:
    """A sequence of (source, PGN, frame data, time step) through one `Reassembler`.

    `sent` (optional): {(source, PGN): set of payloads sent whole}; a delivered payload must be one of them.
    """

    name = "fastpacket"

    def __init__(self) -> None:
        self.delivered = 0

    def __call__(self, frames: Iterable[tuple[int, int, bytes, float]],
                 sent: dict[tuple[int, int], set[bytes]] | None = None) -> list[str]:
        r = Reassembler(timeout=0.75)
        now = 0.0
        bad: list[str] = []
        keys = set()
        for src, pgn, data, dt in frames:
            now += dt
            keys.add((src, pgn))
            out = r.push(src, pgn, data, now)
            if out is None:
                continue
            self.delivered += 1
            if not isinstance(out, bytes) or len(out) > MAX_PAYLOAD:
                bad.append(f"delivered {len(out)} bytes from {src}/{pgn}")
            elif sent is not None and out not in sent.get((src, pgn), set()):
                bad.append(f"delivered a payload never sent whole by {src}/{pgn}: {out.hex()}")
            if r.in_progress > len(keys):
                bad.append(f"{r.in_progress} messages in progress for {len(keys)} keys")
        r.expire(now + 10.0)
        if r.in_progress:
            bad.append(f"{r.in_progress} messages still in progress after expire")
        if any(v < 0 for v in r.counters.values()):
            bad.append(f"negative counter {r.counters}")
        return bad


# --- seeds: well-formed inputs that mutations start from ---------------------------------------------
def n0183_seeds() -> list[bytes]:
    """Valid sentences of every kind the project parses, built with the project's own builders."""
    from bus import nmea0183 as n

    lines = [
        n.hdt(1.2345), n.hdt(0.0), n.hdt(6.283), n.ths(2.5), n.ths(None), n.rot(0.01), n.rot(-0.2),
        n.rot(None), n.vhw(6.2, 1.0), n.vhw(0.0), n.vhw(None), n.rsa(0.1), n.rsa(-0.6), n.rsa(None),
        n.vtg(1.0, 5.0),
    ]
    raw_fields = [
        ("II", "HTC", ["V", "", "", "H", "R", "35.0", "20.0", "", "", "90.0", "", "", "T"]),
        ("II", "HTC", ["V", "5.0", "R", "M", "", "", "", "", "", "", "", "", ""]),
        ("AP", "HTD", ["V", "", "", "H", "R", "30.0", "15.0", "", "", "123.4", "", "", "T", "A", "A", "A",
                       "120.0"]),
        ("II", "ACN", ["123456.00", "", "10", "1", "A", "C"]),
        ("AG", "ALR", ["120000.00", "001", "A", "V", "HEADING LOST"]),
        ("AG", "HBT", ["1.0", "A", "3"]),
        ("GP", "RMC", ["120000.00", "A", "4351.1234", "N", "00701.5678", "E", "12.3", "125.0", "131226",
                       "", "", "A"]),
        ("AG", "TXT", ["01", "01", "00", "hello"]),
    ]
    for talker, formatter, fields in raw_fields:
        try:
            lines.append(n.build(talker, formatter, fields))
        except (ValueError, NmeaError):
            pass
    lines.append("$PSSTK,42*" + f"{n.checksum('PSSTK,42'):02X}")
    return [line.encode("ascii") for line in lines]


def n2k_seeds() -> list[tuple[int, int, bytes]]:
    """(PGN, source, payload) of valid messages: every table PGN with typical values, and sentinels."""
    out: list[tuple[int, int, bytes]] = []
    for pgn, d in sorted(n2k_pgns.PGNS.items()):
        out.append((pgn, 35, b"\xff" * d.length))  # everything not available
        values: dict[str, int | str] = {}
        for f in d.fields:
            if f.kind in (n2k_pgns.NUMBER, n2k_pgns.LOOKUP, n2k_pgns.PGN_FIELD):
                values[f.name] = min(n2k_pgns.max_valid(f), 1 if f.kind == n2k_pgns.LOOKUP else 1000)
        try:
            out.append((pgn, 35, n2k_pgns.encode_raw(pgn, values)))
        except n2k_pgns.EncodeError:
            pass
    out.append((127250, 35, bytes.fromhex("012154FF7F4CFEFC")))  # the golden vectors' heading
    out.append((127237, 16, bytes.fromhex("00043FD106A158FFFFDD17A30DFF7F2F02FF7F2154")))
    return out


def fastpacket_seed_messages() -> list[tuple[int, int, bytes]]:
    """(source, PGN, payload) of fast-packet messages of various lengths."""
    msgs = []
    for i, length in enumerate((0, 1, 6, 7, 13, 21, 40, 134, MAX_PAYLOAD)):
        payload = bytes((i * 37 + k) & 0xFF for k in range(length))
        msgs.append((16 + i % 3, (126996, 127237, 129029)[i % 3], payload))
    return msgs
