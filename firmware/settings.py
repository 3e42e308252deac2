"""Persistent settings: an EEPROM emulation with two alternating slots, each with a version and a CRC32.

Layout (little endian), ``SLOT_SIZE`` bytes per slot, slot A at offset 0 and slot B at ``SLOT_SIZE``::

    0   4  magic  b"APST"
    4   2  format version (FORMAT_VERSION)
    6   4  sequence number (uint32, +1 per save, serial-number arithmetic decides "newer")
    10  .. the fields of ``Settings`` (FIELDS: name, struct code), then the bank name
           (BANK_NAME_LEN bytes, UTF-8, NUL padded; 24 bytes up to version 4)
    ..  4  CRC32 (zlib / IEEE 802.3) of everything before it

Versions: 1 had the fields up to ``two_dof``; 2 appends ``bumpless``; 3 appends ``law``, ``weather`` and
``gear_rate``; 4 appends ``turn_mode`` and ``radius``; 5 (the present one) appends NAV mode's ``xte_limit``
and ``lookahead`` (CMD_SET_XTE_LIMIT, CMD_SET_LOOKAHEAD) and, to stay within the 64-byte slot, keeps 20
bytes of the bank name instead of 24 (``bank_name``: the shipped banks' names and a bank file's name up to
20 bytes are whole; a longer one is cut at a character). An older slot still loads (its CRC checked over its
own, shorter layout): the fields it lacks take their defaults (``bumpless = 1``, the behaviour before the
field existed; ``law = 1``: the planned law is the new firmware's default, an upgrade brings it;
``weather = 8``, automatic, the new firmware's default as ``law`` (it was 0, off, before seaway: a stored 0
stays 0); ``gear_rate = 25``; ``turn_mode = 0``, turns at the preset rate of turn as before;
``radius = 1852``; ``xte_limit = 50`` m, ``lookahead = 0``: automatic, the core's boot values before they
were stored), and the next save writes version 5.
Any other version is rejected like a corrupt slot.

A save writes the slot *not* holding the newest valid copy, completely, then flushes: a kill at any moment
leaves the other slot intact. At boot the newest valid slot wins; with no valid slot (missing, torn, corrupt,
other version) the defaults are used and ``ALARM_SETTINGS_CORRUPT`` is raised; never an exception. The
firmware always boots in STANDBY whatever the store holds (nothing in it is a mode).

The CRC and the byte layout live here, outside the core (the core sees only the resulting Config).
``Eeprom`` is the HAL-like storage adapter: ``FileEeprom`` over a file, ``MemEeprom`` in memory (tests).
"""

from __future__ import annotations

import os
import struct
import zlib
from dataclasses import asdict, dataclass, fields, replace
from pathlib import Path
from typing import Protocol

MAGIC = b"APST"
FORMAT_VERSION = 5
SLOT_SIZE = 64
BANK_NAME_LEN = 20  # version 5; versions 1-4 kept 24 bytes (BANK_LEN_IN_VERSION)
_HEADER = struct.Struct("<4sHI")

# Every persistent setting: (name, struct code); the index is the identity (append only, as AP_Param).
FIELDS: tuple[tuple[str, str], ...] = (
    ("rudder_limit", "h"),  # 0.0001 rad
    ("off_heading_limit", "H"),  # 0.0001 rad
    ("off_heading_delay", "H"),  # 0.1 s
    ("beta", "H"),  # 0.1 s; 0 = the bank's own beta
    ("hysteresis", "H"),  # 0.01 m/s
    ("dwell", "H"),  # 0.1 s
    ("rot", "I"),  # 3.125e-8 rad/s, preset rate of turn
    ("two_dof", "B"),  # 1 = setpoint path on
    ("bumpless", "B"),  # 1 = bumpless controller switches; 0 = the paper's plain switching (version 2)
    ("law", "B"),  # 0 = the paper's PID, 1 = the planned turn (version 3)
    ("weather", "B"),  # yaw deadband: 0 off, 1..7 manual levels of 0.25 deg, 8 automatic (version 3)
    ("gear_rate", "H"),  # 0.1 deg/s: the rudder order moves at most this fast (version 3)
    ("turn_mode", "B"),  # 0 = turns at the preset rate of turn, 1 = at the preset radius (version 4)
    ("radius", "H"),  # m, the preset radius of turn (version 4)
    ("xte_limit", "H"),  # m, NAV: the cross-track error limit (version 5)
    ("lookahead", "H"),  # m, NAV: the operator's lookahead, 0 = automatic (version 5)
)
# fields per format version (append only: version v has the first FIELDS_IN_VERSION[v] fields)
FIELDS_IN_VERSION = {1: 8, 2: 9, 3: 12, 4: 14, 5: 16}
# the bank name's bytes per format version
BANK_LEN_IN_VERSION = {1: 24, 2: 24, 3: 24, 4: 24, 5: BANK_NAME_LEN}
LAW_NAMES = ("paper", "planned")
TURN_MODE_NAMES = ("rate", "radius")  # turn_mode 0: at the preset rate of turn; 1: at the preset radius
WEATHER_AUTO = 8


def _body(version: int) -> struct.Struct:
    n = FIELDS_IN_VERSION[version]
    return struct.Struct("<" + "".join(code for _, code in FIELDS[:n]) + f"{BANK_LEN_IN_VERSION[version]}s")


_BODIES = {v: _body(v) for v in FIELDS_IN_VERSION}
_BODY = _BODIES[FORMAT_VERSION]
_CRC = struct.Struct("<I")
_USED = _HEADER.size + _BODY.size + _CRC.size
assert _USED <= SLOT_SIZE and len(FIELDS) == FIELDS_IN_VERSION[FORMAT_VERSION]


@dataclass(frozen=True)
class Settings:
    rudder_limit: int = 3491  # 20 deg
    off_heading_limit: int = 1745  # 10 deg
    off_heading_delay: int = 100  # 10 s
    beta: int = 0  # the bank's own (paper: 40 s)
    hysteresis: int = 20  # 0.2 m/s
    dwell: int = 100  # 10 s
    rot: int = 167552  # 0.3 deg/s
    two_dof: int = 1
    bumpless: int = 1  # 0: the paper's plain switching (the new gains act on the kept integrator)
    law: int = 1  # 1: the planned turn (default); 0: the paper's PID
    # yaw deadband: 0 off, 1..7 manual (0.25 deg each), 8 automatic (the sea law; the default since seaway:
    # on issue 12's realistic sea the calm law alone, 0, moves the rudder 4-19 times the paper's PID's)
    weather: int = 8
    gear_rate: int = 25  # 0.1 deg/s (2.5 deg/s, the paper's gear; the mss gear runs at 5 deg/s)
    turn_mode: int = 0  # 0: turns at the preset rate of turn; 1: at the preset radius (U / radius)
    radius: int = 1852  # m (1 NM), the preset radius of turn
    xte_limit: int = 50  # m, NAV: the cross-track error limit (firmware.core.io XTE_LIMIT_MIN..MAX)
    lookahead: int = 0  # m, NAV: the operator's lookahead; 0 = automatic (the working point's)
    bank: str = "paper"

    def with_changes(self, **kw: int | str) -> Settings:
        return replace(self, **kw)  # type: ignore[arg-type]

    def as_dict(self) -> dict[str, int | str]:
        return asdict(self)


DEFAULTS = Settings()


def bank_name(bank: str) -> str:
    """The name of a bank as the settings store keeps it (at most BANK_NAME_LEN bytes of UTF-8): ``paper``,
    ``linearized``, or a bank file's name (``fixed-unom.toml``; its folder does not fit)."""
    name = bank.replace("\\", "/").rsplit("/", 1)[-1] if bank.endswith(".toml") else bank
    return name.encode("utf-8")[:BANK_NAME_LEN].decode("utf-8", "ignore")


class Eeprom(Protocol):
    """The storage HAL: a fixed-size byte array (as AP_HAL Storage: read_block / write_block)."""

    size: int

    def read(self, offset: int, n: int) -> bytes: ...

    def write(self, offset: int, data: bytes) -> None: ...


class MemEeprom:
    def __init__(self, size: int = 2 * SLOT_SIZE, fill: int = 0xFF) -> None:
        self.size = size
        self.data = bytearray([fill]) * size

    def read(self, offset: int, n: int) -> bytes:
        return bytes(self.data[offset : offset + n])

    def write(self, offset: int, data: bytes) -> None:
        self.data[offset : offset + len(data)] = data


class FileEeprom:
    """EEPROM emulation over a file (erased = 0xFF); a missing or short file reads as erased."""

    def __init__(self, path: str | Path, size: int = 2 * SLOT_SIZE) -> None:
        self.path = Path(path)
        self.size = size

    def read(self, offset: int, n: int) -> bytes:
        try:
            with self.path.open("rb") as fh:
                fh.seek(offset)
                got = fh.read(n)
        except OSError:
            got = b""
        return got + b"\xff" * (n - len(got))

    def write(self, offset: int, data: bytes) -> None:
        if not self.path.exists() or self.path.stat().st_size < self.size:
            old = self.read(0, self.size)
            with self.path.open("wb") as fh:
                fh.write(old)
        with self.path.open("r+b") as fh:
            fh.seek(offset)
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())


def encode_slot(s: Settings, seq: int, version: int = FORMAT_VERSION) -> bytes:
    """One slot image; ``version`` < FORMAT_VERSION writes an older layout (tests of the migration)."""
    body_fmt = _BODIES[version]
    vals = [int(getattr(s, name)) for name, _ in FIELDS[: FIELDS_IN_VERSION[version]]]
    # cut at a character: the name must decode again (a strict UTF-8 decode at load)
    name = s.bank.encode("utf-8")[: BANK_LEN_IN_VERSION[version]].decode("utf-8", "ignore").encode("utf-8")
    body = _HEADER.pack(MAGIC, version, seq & 0xFFFFFFFF) + body_fmt.pack(*vals, name)
    raw = body + _CRC.pack(zlib.crc32(body) & 0xFFFFFFFF)
    return raw + b"\xff" * (SLOT_SIZE - len(raw))


def decode_slot(raw: bytes) -> tuple[Settings, int] | None:
    """(settings, sequence) of a valid slot (present format, or an older one migrated), else None."""
    if len(raw) < _HEADER.size:
        return None
    magic, version, seq = _HEADER.unpack_from(raw, 0)
    body_fmt = _BODIES.get(version)
    if magic != MAGIC or body_fmt is None:
        return None
    n_body = _HEADER.size + body_fmt.size
    if len(raw) < n_body + _CRC.size:
        return None
    body = raw[:n_body]
    (crc,) = _CRC.unpack_from(raw, n_body)
    if zlib.crc32(body) & 0xFFFFFFFF != crc:
        return None
    vals = body_fmt.unpack_from(body, _HEADER.size)
    names = FIELDS[: FIELDS_IN_VERSION[version]]
    kw: dict[str, int | str] = {name: int(v) for (name, _), v in zip(names, vals[:-1], strict=True)}
    try:
        kw["bank"] = vals[-1].rstrip(b"\x00").decode("utf-8")
    except UnicodeDecodeError:
        return None
    try:
        s = Settings(**kw)  # type: ignore[arg-type]
    except TypeError:
        return None
    return s, seq


def _newer(a: int, b: int) -> bool:
    """Serial-number arithmetic on uint32: a is newer than b."""
    return a != b and ((a - b) & 0xFFFFFFFF) < 0x80000000


@dataclass
class LoadResult:
    settings: Settings
    slot: int  # 0 or 1, -1 = defaults
    seq: int
    corrupt: bool  # no valid slot: defaults used, raise ALARM_SETTINGS_CORRUPT
    valid_slots: int


class SettingsStore:
    """Two alternating slots on an Eeprom."""

    def __init__(self, eeprom: Eeprom) -> None:
        self.eeprom = eeprom
        self._slot = -1
        self._seq = 0

    def load(self) -> LoadResult:
        best: tuple[Settings, int, int] | None = None
        valid = 0
        for slot in (0, 1):
            try:
                got = decode_slot(self.eeprom.read(slot * SLOT_SIZE, SLOT_SIZE))
            except (OSError, struct.error, ValueError):
                got = None
            if got is None:
                continue
            valid += 1
            if best is None or _newer(got[1], best[2]):
                best = (got[0], slot, got[1])
        if best is None:
            self._slot, self._seq = -1, 0
            return LoadResult(DEFAULTS, -1, 0, True, 0)
        self._slot, self._seq = best[1], best[2]
        return LoadResult(best[0], best[1], best[2], False, valid)

    def save(self, s: Settings) -> int:
        """Write ``s`` into the other slot; returns the slot written."""
        slot = 1 if self._slot == 0 else 0
        seq = (self._seq + 1) & 0xFFFFFFFF
        self.eeprom.write(slot * SLOT_SIZE, encode_slot(s, seq))
        self._slot, self._seq = slot, seq
        return slot


def field_names() -> list[str]:
    return [f.name for f in fields(Settings)]
