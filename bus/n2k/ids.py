"""NMEA 2000 / ISO 11783 29-bit CAN identifiers: compose and split.

Layout (bit 28 first): priority (3) | EDP (1, 0 in NMEA 2000) | DP (1) | PF (8) | PS (8) | SA (8).

* PDU1 (PF < 240): addressed; PS is the destination, the PGN's low byte is 0.
* PDU2 (PF >= 240): broadcast; PS is the group extension (part of the PGN), the destination is 255.

python-can wants the identifier without the SocketCAN EFF flag (0x80000000) and ``is_extended_id=True``.
"""

from __future__ import annotations

from typing import NamedTuple

GLOBAL = 255  #: destination "every node"
NULL = 254  #: source of a node that cannot claim an address
MAX_ADDRESS = 251  #: highest address a device may claim

__all__ = ["GLOBAL", "NULL", "MAX_ADDRESS", "CanId", "compose", "split", "split_plain", "pgn_of", "is_pdu1"]


class CanId(NamedTuple):
    prio: int
    pgn: int
    src: int
    dst: int


def is_pdu1(pgn: int) -> bool:
    """True for addressed PGNs (PDU format byte below 240)."""
    return ((pgn >> 8) & 0xFF) < 240


def compose(prio: int, pgn: int, src: int, dst: int = GLOBAL) -> int:
    """The 29-bit identifier for `pgn` sent by `src` to `dst` with priority `prio`.

    For a PDU2 (broadcast) PGN `dst` must be 255; for PDU1 the PGN's low byte must be 0.
    """
    if not 0 <= prio <= 7:
        raise ValueError(f"priority {prio} outside 0..7")
    if not 0 <= pgn <= 0x3FFFF:
        raise ValueError(f"PGN {pgn} outside 0..262143")
    if not 0 <= src <= 255:
        raise ValueError(f"source address {src} outside 0..255")
    if not 0 <= dst <= 255:
        raise ValueError(f"destination address {dst} outside 0..255")
    if is_pdu1(pgn):
        if pgn & 0xFF:
            raise ValueError(f"PDU1 PGN {pgn} has a non-zero low byte")
        return (prio << 26) | ((pgn | dst) << 8) | src
    if dst != GLOBAL:
        raise ValueError(f"PGN {pgn} is broadcast (PDU2): destination must be 255, not {dst}")
    return (prio << 26) | (pgn << 8) | src


def split_plain(can_id: int) -> tuple[int, int, int, int]:
    """(priority, PGN, source, destination) of a 29-bit identifier (EFF flag tolerated), as a plain tuple:
    `split` without the named tuple, for the per-frame receive paths."""
    can_id &= 0x1FFFFFFF
    # PGN: EDP, DP, PF, PS; an EDP of 1 yields a PGN above 0x1FFFF (not NMEA 2000)
    if (can_id >> 16) & 0xFF < 240:  # PDU1: PS is the destination
        return can_id >> 26, (can_id >> 8) & 0x3FF00, can_id & 0xFF, (can_id >> 8) & 0xFF
    return can_id >> 26, (can_id >> 8) & 0x3FFFF, can_id & 0xFF, GLOBAL


def split(can_id: int) -> CanId:
    """Priority, PGN, source and destination of a 29-bit identifier (EFF flag tolerated)."""
    return CanId(*split_plain(can_id))


def pgn_of(can_id: int) -> int:
    """The PGN of a 29-bit identifier (`split(can_id).pgn`), for per-frame filters."""
    can_id &= 0x1FFFFFFF
    return (can_id >> 8) & (0x3FF00 if (can_id >> 16) & 0xFF < 240 else 0x3FFFF)
