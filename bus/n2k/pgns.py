"""NMEA 2000 PGN layouts as data, and one compiled raw-integer codec.

Each PGN is a `PgnDef`: a tuple of `Field` rows copied from canboat's field tables (canboat field ids as
names, bit offsets counted LSB first from bit 0 of byte 0, little-endian). The codec works on raw field
integers only (bit operations on one Python int; no floats), so the firmware HAL uses it as is and its
fixed-point units are the wire units. Engineering units live one layer up, in `bus.n2k.units`.

Rules (canboat and the NMEA 2000 practice, see ``shared/reference/nmea2000.md`` section 5):

* reserved bits are sent as ones, spare bits as zeros, padding bytes as 0xFF;
* a field left out of `encode_raw` gets its "not available" value: the largest positive value of its type
  (all ones unsigned, 0x7F.. signed); lookups all ones;
* every value is range-checked against its bit width (`EncodeError`), unknown names are errors;
* `decode_raw` returns numbers and lookups (signed ones sign-extended), not reserved or spare bits; fixed
  strings come from `decode_text`.

Sentinels of a NUMBER field of 4 bits or more: max = not available, max - 1 = error (out of range),
max - 2 = reserved; see `na_value`, `error_value`, `max_valid`.

`PGNS` holds standard PGNs only (checked against canboat). The project's proprietary PGNs (65300
autopilot status extension, 65301 autopilot command, 65302 autopilot alarms in 16 bits: Proprietary B, single
frame) are `PgnDef` rows too, in
`PROPRIETARY`: a proprietary PGN means something only with its header's manufacturer code, so they are kept
apart from the table the tools decode for any sender; check `proprietary_header_ok` first. Their alarm bits
are named in `BITLOOKUPS["STEERING_STAND_ALARM"]`; `firmware/hal/steering_stand.dbc` describes the same
layout for cantools (a test compares them field by field).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from dataclasses import field as dc_field
from typing import Final

from bus.n2k.claim import PLACEHOLDER_MANUFACTURER

__all__ = [
    "NUMBER",
    "LOOKUP",
    "BITLOOKUP",
    "RESERVED",
    "SPARE",
    "STRING_FIX",
    "PGN_FIELD",
    "Field",
    "PgnDef",
    "PGNS",
    "FAST_PACKET_PGNS",
    "PROPRIETARY",
    "BITLOOKUPS",
    "STATUS_EXT_PGN",
    "ALARMS_PGN",
    "COMMAND_PGN",
    "CMD_ACK",
    "CMD_CHANGE_HEADING",
    "CMD_TRIAL",
    "INDUSTRY_MARINE",
    "PROPRIETARY_HEADER",
    "proprietary_header_ok",
    "proprietary_range",
    "proprietary_fields",
    "EncodeError",
    "DecodeError",
    "get",
    "encode_raw",
    "decode_raw",
    "decode_text",
    "na_value",
    "error_value",
    "max_valid",
    "min_valid",
    "U16_NA",
    "U16_ERR",
    "U16_MAX",
    "S16_NA",
    "S16_ERR",
    "S16_MAX",
    "S32_NA",
    "S32_ERR",
    "S32_MAX",
    "U32_NA",
    "U32_MAX",
    "ROUTE_WP_PGN",
    "ROUTE_WP_ITEM",
    "RouteWaypoint",
    "RouteWpInfo",
    "encode_route_wp",
    "decode_route_wp",
    "route_wp_size",
]

NUMBER: Final = "number"
LOOKUP: Final = "lookup"
BITLOOKUP: Final = "bitlookup"  #: bit i set = the name of bit i in its `BITLOOKUPS` table (canboat BITLOOKUP)
RESERVED: Final = "reserved"
SPARE: Final = "spare"
STRING_FIX: Final = "string_fix"
PGN_FIELD: Final = "pgn"  #: a 24-bit PGN number (59904, 59392); behaves as an unsigned number


class EncodeError(ValueError):
    """A value does not fit its field, a field name is unknown, or the PGN is not in the table."""


class DecodeError(ValueError):
    """A payload too short for its PGN, or a PGN not in the table."""


@dataclass(frozen=True, slots=True)
class Field:
    """One field of a PGN (canboat id, bit offset and length, signedness, resolution, unit, kind)."""

    name: str
    offset: int
    length: int
    signed: bool = False
    resolution: float = 1.0
    unit: str = ""
    kind: str = NUMBER
    lookup: str = ""
    label: str = ""

    @property
    def mask(self) -> int:
        return (1 << self.length) - 1


def na_value(f: Field) -> int:
    """The raw "not available" value of a field: the largest positive value of its type."""
    if f.signed:
        return (1 << (f.length - 1)) - 1
    return f.mask


def error_value(f: Field) -> int | None:
    """The raw "error / out of range" value (max - 1), for numbers of 4 bits or more; else None."""
    if f.kind not in (NUMBER,) or f.length < 4:
        return None
    return na_value(f) - 1


def max_valid(f: Field) -> int:
    """The largest raw value that carries data (below the reserved, error and n/a sentinels)."""
    if f.kind == NUMBER and f.length >= 4:
        return na_value(f) - 3
    if f.kind in (NUMBER, LOOKUP) and f.length >= 2:
        return na_value(f) - 1
    return na_value(f)


def min_valid(f: Field) -> int:
    return -(1 << (f.length - 1)) if f.signed else 0


# The sentinels of the number types the nodes use (`na_value`, `error_value`, `max_valid` of a field of that
# type), for code that checks raw values inline: the one place 0xFFFF, 0x7FFF, ... are written down.
U16_NA: Final = 0xFFFF  #: "not available" of an unsigned 16-bit number
U16_ERR: Final = U16_NA - 1  #: "error / out of range"
U16_MAX: Final = U16_NA - 3  #: the largest value that carries data
S16_NA: Final = 0x7FFF
S16_ERR: Final = S16_NA - 1
S16_MAX: Final = S16_NA - 3
S32_NA: Final = 0x7FFFFFFF
S32_ERR: Final = S32_NA - 1
S32_MAX: Final = S32_NA - 3
U32_NA: Final = 0xFFFFFFFF
U32_MAX: Final = U32_NA - 3


@dataclass(frozen=True, slots=True)
class PgnDef:
    """One PGN: number, canboat id, description, fields, payload length, fast-packet flag, priority."""

    pgn: int
    id: str
    description: str
    fields: tuple[Field, ...]
    length: int
    fast: bool = False
    priority: int = 6
    interval: float | None = None  #: default transmission interval, s
    #: the rows are the fixed start of a variable-length message (129285): `encode_raw` refuses it
    variable: bool = False
    # compiled codec (filled in __post_init__)
    _by_name: dict[str, Field] = dc_field(default_factory=dict, repr=False, compare=False)
    _decode_ops: tuple[tuple[str, int, int, int], ...] = dc_field(default=(), repr=False, compare=False)
    _ones: int = dc_field(default=0, repr=False, compare=False)
    _encode_ops: dict[str, tuple[int, int, int, int, int, int]] = dc_field(
        default_factory=dict, repr=False, compare=False
    )

    def __post_init__(self) -> None:
        by_name: dict[str, Field] = {}
        covered = 0
        for f in self.fields:
            if f.name in by_name:
                raise ValueError(f"{self.pgn}: duplicate field {f.name}")
            if f.offset + f.length > 8 * self.length:
                raise ValueError(f"{self.pgn}: field {f.name} beyond {self.length} bytes")
            bits = f.mask << f.offset
            if covered & bits:
                raise ValueError(f"{self.pgn}: field {f.name} overlaps another")
            covered |= bits
            by_name[f.name] = f
        ops = tuple(
            (f.name, f.offset, f.mask, (1 << (f.length - 1)) if f.signed else 0)
            for f in self.fields
            if f.kind in (NUMBER, LOOKUP, BITLOOKUP, PGN_FIELD)
        )
        # every bit not owned by a data field is one (reserved, padding), except spare bits (zero)
        ones = (1 << (8 * self.length)) - 1
        for f in self.fields:
            if f.kind != RESERVED:
                ones &= ~(f.mask << f.offset)
        # not-available defaults of data fields, strings all 0xFF
        for f in self.fields:
            if f.kind in (NUMBER, LOOKUP, BITLOOKUP, PGN_FIELD):
                ones |= (na_value(f) & f.mask) << f.offset
            elif f.kind == STRING_FIX:
                ones |= f.mask << f.offset
        total = (1 << (8 * self.length)) - 1
        enc: dict[str, tuple[int, int, int, int, int, int]] = {}
        for f in self.fields:
            if f.kind in (RESERVED, SPARE):
                continue
            lo = -(1 << (f.length - 1)) if f.signed else 0
            hi = (1 << (f.length - 1)) - 1 if f.signed else f.mask
            nbytes = f.length // 8 if f.kind == STRING_FIX else 0
            enc[f.name] = (f.offset, f.mask, lo, hi, total & ~(f.mask << f.offset), nbytes)
        object.__setattr__(self, "_encode_ops", enc)
        object.__setattr__(self, "_by_name", by_name)
        object.__setattr__(self, "_decode_ops", ops)
        object.__setattr__(self, "_ones", ones)

    def field(self, name: str) -> Field:
        try:
            return self._by_name[name]
        except KeyError:
            raise KeyError(f"PGN {self.pgn} ({self.id}) has no field {name!r}") from None

    @property
    def data_fields(self) -> tuple[Field, ...]:
        return tuple(f for f in self.fields if f.kind in (NUMBER, LOOKUP, BITLOOKUP, PGN_FIELD, STRING_FIX))

    def encode(self, values: Mapping[str, object]) -> bytes:
        """The payload of raw field integers (fixed strings as str). Typed `object`: a value of another type
        raises the EncodeError below (a compiled build, bus/native.py, checks annotations at run time)."""
        acc = self._ones
        ops = self._encode_ops
        for name, v in values.items():
            op = ops.get(name)
            if op is None:
                raise EncodeError(f"PGN {self.pgn} ({self.id}) has no field {name!r}")
            shift, mask, lo, hi, clear, nbytes = op
            if nbytes:
                if not isinstance(v, str):
                    raise EncodeError(f"{self.pgn}.{name}: expected a string, got {v!r}")
                raw = v.encode("ascii", errors="replace")
                if len(raw) > nbytes:
                    raise EncodeError(f"{self.pgn}.{name}: {len(raw)} characters, at most {nbytes}")
                iv = int.from_bytes(raw + b"\xff" * (nbytes - len(raw)), "little")
            else:
                if type(v) is not int:
                    if isinstance(v, bool) or not isinstance(v, int):
                        raise EncodeError(f"{self.pgn}.{name}: raw values are integers, got {v!r}")
                    v = int(v)
                n: int = v  # type: ignore[assignment]
                if n < lo or n > hi:
                    raise EncodeError(f"{self.pgn}.{name}: {n} outside {lo}..{hi}")
                iv = n & mask
            acc = (acc & clear) | (iv << shift)
        return acc.to_bytes(self.length, "little")

    def decode(self, payload: bytes) -> dict[str, int]:
        if len(payload) < self.length:
            raise DecodeError(f"PGN {self.pgn} ({self.id}): {len(payload)} bytes, expected {self.length}")
        x = int.from_bytes(payload[: self.length], "little")
        out: dict[str, int] = {}
        for name, shift, mask, sign in self._decode_ops:
            v = (x >> shift) & mask
            if sign and v & sign:
                v -= mask + 1
            out[name] = v
        return out

    def decode_text(self, payload: bytes) -> dict[str, str]:
        if len(payload) < self.length:
            raise DecodeError(f"PGN {self.pgn} ({self.id}): {len(payload)} bytes, expected {self.length}")
        out: dict[str, str] = {}
        for f in self.fields:
            if f.kind == STRING_FIX:
                start = f.offset // 8
                raw = bytes(payload[start : start + f.length // 8])
                out[f.name] = raw.rstrip(b"\xff\x00").decode("ascii", errors="replace")
        return out

    def reserved_ok(self, payload: bytes) -> bool:
        """True if every reserved bit is one and every spare bit zero (a receiver need not check)."""
        x = int.from_bytes(payload[: self.length], "little")
        for f in self.fields:
            v = (x >> f.offset) & f.mask
            if f.kind == RESERVED and v != f.mask:
                return False
            if f.kind == SPARE and v != 0:
                return False
        return True


# --- the tables -------------------------------------------------------------------------------------------

RAD = "rad"
U, S = False, True
ROUTE_WP_PGN: Final = 129285  #: Navigation - Route/WP Information (variable length: `encode_route_wp`)


def _n(
    name: str, off: int, bits: int, signed: bool = False, res: float = 1.0, unit: str = "", label: str = ""
) -> Field:
    return Field(name, off, bits, signed, res, unit, NUMBER, "", label)


def _l(name: str, off: int, bits: int, lookup: str, label: str = "") -> Field:
    return Field(name, off, bits, False, 1.0, "", LOOKUP, lookup, label)


def _r(name: str, off: int, bits: int) -> Field:
    return Field(name, off, bits, False, 1.0, "", RESERVED, "", "Reserved")


def _b(name: str, off: int, bits: int, lookup: str, label: str = "") -> Field:
    return Field(name, off, bits, False, 1.0, "", BITLOOKUP, lookup, label)


_TABLE: tuple[PgnDef, ...] = (
    PgnDef(59392, "isoAcknowledgement", "ISO Acknowledgement", (
        _l("control", 0, 8, "ISO_CONTROL", "Control"),
        _n("groupFunction", 8, 8, label="Group Function"),
        _r("reserved", 16, 24),
        Field("pgn", 40, 24, kind=PGN_FIELD, label="PGN"),
    ), 8, priority=6),
    PgnDef(59904, "isoRequest", "ISO Request", (
        Field("pgn", 0, 24, kind=PGN_FIELD, label="PGN"),
    ), 3, priority=6),
    PgnDef(60928, "isoAddressClaim", "ISO Address Claim", (
        _n("uniqueNumber", 0, 21, label="Unique Number"),
        _l("manufacturerCode", 21, 11, "MANUFACTURER_CODE", "Manufacturer Code"),
        _n("deviceInstanceLower", 32, 3, label="Device Instance Lower"),
        _n("deviceInstanceUpper", 35, 5, label="Device Instance Upper"),
        _l("deviceFunction", 40, 8, "DEVICE_FUNCTION", "Device Function"),
        Field("spare", 48, 1, kind=SPARE, label="Spare"),
        _l("deviceClass", 49, 7, "DEVICE_CLASS", "Device Class"),
        _n("systemInstance", 56, 4, label="System Instance"),
        _l("industryGroup", 60, 3, "INDUSTRY_CODE", "Industry Group"),
        _l("arbitraryAddressCapable", 63, 1, "YES_NO", "Arbitrary address capable"),
    ), 8, priority=6),
    PgnDef(126992, "systemTime", "System Time", (
        _n("sid", 0, 8, label="SID"),
        _l("source", 8, 4, "TIME_SOURCE", "Source"),
        _r("reserved", 12, 4),
        _n("date", 16, 16, res=1.0, unit="d", label="Date"),
        _n("time", 32, 32, res=0.0001, unit="s", label="Time"),
    ), 8, priority=3, interval=1.0),
    PgnDef(126993, "heartbeat", "Heartbeat", (
        _n("dataTransmitOffset", 0, 16, res=0.001, unit="s", label="Data transmit offset"),
        _n("sequenceCounter", 16, 8, label="Sequence Counter"),
        _l("controller1State", 24, 2, "CONTROLLER_STATE", "Controller 1 State"),
        _l("controller2State", 26, 2, "CONTROLLER_STATE", "Controller 2 State"),
        _l("equipmentStatus", 28, 2, "EQUIPMENT_STATUS", "Equipment Status"),
        _r("reserved", 30, 34),
    ), 8, priority=7, interval=60.0),
    PgnDef(126996, "productInformation", "Product Information", (
        _n("nmea2000Version", 0, 16, res=0.001, label="NMEA 2000 Version"),
        _n("productCode", 16, 16, label="Product Code"),
        Field("modelId", 32, 256, kind=STRING_FIX, label="Model ID"),
        Field("softwareVersionCode", 288, 256, kind=STRING_FIX, label="Software Version Code"),
        Field("modelVersion", 544, 256, kind=STRING_FIX, label="Model Version"),
        Field("modelSerialCode", 800, 256, kind=STRING_FIX, label="Model Serial Code"),
        _l("certificationLevel", 1056, 8, "CERTIFICATION_LEVEL", "Certification Level"),
        _n("loadEquivalency", 1064, 8, label="Load Equivalency"),
    ), 134, fast=True, priority=6),
    PgnDef(127237, "headingTrackControl", "Heading/Track control", (
        _l("rudderLimitExceeded", 0, 2, "YES_NO", "Rudder Limit Exceeded"),
        _l("offHeadingLimitExceeded", 2, 2, "YES_NO", "Off-Heading Limit Exceeded"),
        _l("offTrackLimitExceeded", 4, 2, "YES_NO", "Off-Track Limit Exceeded"),
        _l("override", 6, 2, "YES_NO", "Override"),
        _l("steeringMode", 8, 3, "STEERING_MODE", "Steering Mode"),
        _l("turnMode", 11, 3, "TURN_MODE", "Turn Mode"),
        _l("headingReference", 14, 2, "DIRECTION_REFERENCE", "Heading Reference"),
        _r("reserved", 16, 5),
        _l("commandedRudderDirection", 21, 3, "DIRECTION_RUDDER", "Commanded Rudder Direction"),
        _n("commandedRudderAngle", 24, 16, S, 0.0001, RAD, "Commanded Rudder Angle"),
        _n("headingToSteerCourse", 40, 16, U, 0.0001, RAD, "Heading-To-Steer (Course)"),
        _n("track", 56, 16, U, 0.0001, RAD, "Track"),
        _n("rudderLimit", 72, 16, U, 0.0001, RAD, "Rudder Limit"),
        _n("offHeadingLimit", 88, 16, U, 0.0001, RAD, "Off-Heading Limit"),
        _n("radiusOfTurnOrder", 104, 16, S, 1.0, "m", "Radius of Turn Order"),
        _n("rateOfTurnOrder", 120, 16, S, 3.125e-5, "rad/s", "Rate of Turn Order"),
        _n("offTrackLimit", 136, 16, S, 1.0, "m", "Off-Track Limit"),
        _n("vesselHeading", 152, 16, U, 0.0001, RAD, "Vessel Heading"),
    ), 21, fast=True, priority=2, interval=0.25),
    PgnDef(127245, "rudder", "Rudder", (
        _n("instance", 0, 8, label="Instance"),
        _l("directionOrder", 8, 3, "DIRECTION_RUDDER", "Direction Order"),
        _r("reserved", 11, 5),
        _n("angleOrder", 16, 16, S, 0.0001, RAD, "Angle Order"),
        _n("position", 32, 16, S, 0.0001, RAD, "Position"),
        _r("reserved6", 48, 16),
    ), 8, priority=2, interval=0.1),
    PgnDef(127250, "vesselHeading", "Vessel Heading", (
        _n("sid", 0, 8, label="SID"),
        _n("heading", 8, 16, U, 0.0001, RAD, "Heading"),
        _n("deviation", 24, 16, S, 0.0001, RAD, "Deviation"),
        _n("variation", 40, 16, S, 0.0001, RAD, "Variation"),
        _l("reference", 56, 2, "DIRECTION_REFERENCE", "Reference"),
        _r("reserved", 58, 6),
    ), 8, priority=2, interval=0.1),
    PgnDef(127251, "rateOfTurn", "Rate of Turn", (
        _n("sid", 0, 8, label="SID"),
        _n("rate", 8, 32, S, 3.125e-8, "rad/s", "Rate"),
        _r("reserved5", 40, 24),
    ), 8, priority=2, interval=0.1),
    PgnDef(127488, "engineParametersRapidUpdate", "Engine Parameters, Rapid Update", (
        _l("instance", 0, 8, "ENGINE_INSTANCE", "Instance"),
        _n("speed", 8, 16, U, 0.25 / 60.0, "Hz", "Speed"),
        _n("boostPressure", 24, 16, U, 100.0, "Pa", "Boost Pressure"),
        _n("tiltTrim", 40, 8, S, 0.01, "ratio", "Tilt/Trim"),
        _r("reserved", 48, 16),
    ), 8, priority=2, interval=0.1),
    PgnDef(128259, "speed", "Speed", (
        _n("sid", 0, 8, label="SID"),
        _n("speedWaterReferenced", 8, 16, U, 0.01, "m/s", "Speed Water Referenced"),
        _n("speedGroundReferenced", 24, 16, U, 0.01, "m/s", "Speed Ground Referenced"),
        _l("speedWaterReferencedType", 40, 8, "WATER_REFERENCE", "Speed Water Referenced Type"),
        _n("speedDirection", 48, 4, label="Speed Direction"),
        _r("reserved", 52, 12),
    ), 8, priority=2, interval=1.0),
    PgnDef(129025, "positionRapidUpdate", "Position, Rapid Update", (
        _n("latitude", 0, 32, S, 1e-7, "deg", "Latitude"),
        _n("longitude", 32, 32, S, 1e-7, "deg", "Longitude"),
    ), 8, priority=2, interval=0.1),
    PgnDef(129026, "cogSogRapidUpdate", "COG & SOG, Rapid Update", (
        _n("sid", 0, 8, label="SID"),
        _l("cogReference", 8, 2, "DIRECTION_REFERENCE", "COG Reference"),
        _r("reserved", 10, 6),
        _n("cog", 16, 16, U, 0.0001, RAD, "COG"),
        _n("sog", 32, 16, U, 0.01, "m/s", "SOG"),
        _r("reserved6", 48, 16),
    ), 8, priority=2, interval=0.25),
    PgnDef(129029, "gnssPositionData", "GNSS Position Data", (
        _n("sid", 0, 8, label="SID"),
        _n("date", 8, 16, res=1.0, unit="d", label="Date"),
        _n("time", 24, 32, res=0.0001, unit="s", label="Time"),
        _n("latitude", 56, 64, S, 1e-16, "deg", "Latitude"),
        _n("longitude", 120, 64, S, 1e-16, "deg", "Longitude"),
        _n("altitude", 184, 64, S, 1e-6, "m", "Altitude"),  # above the WGS-84 ellipsoid
        _l("gnssType", 248, 4, "GNS", "GNSS type"),
        _l("method", 252, 4, "GNS_METHOD", "Method"),
        _l("integrity", 256, 2, "GNS_INTEGRITY", "Integrity"),
        _r("reserved", 258, 6),
        _n("numberOfSvs", 264, 8, label="Number of SVs"),
        _n("hdop", 272, 16, S, 0.01, label="HDOP"),
        _n("pdop", 288, 16, S, 0.01, label="PDOP"),
        _n("geoidalSeparation", 304, 32, S, 0.01, "m", "Geoidal Separation"),
        _n("referenceStations", 336, 8, label="Reference Stations"),  # 0: no repeating station fields
    ), 43, fast=True, priority=3, interval=1.0),
    # track control (issue 19): what a chart plotter sends an autopilot (docs/bus.md, "Track control")
    PgnDef(129283, "crossTrackError", "Cross Track Error", (
        _n("sid", 0, 8, label="SID"),
        _l("xteMode", 8, 4, "RESIDUAL_MODE", "XTE mode"),
        _r("reserved", 12, 2),
        _l("navigationTerminated", 14, 2, "YES_NO", "Navigation Terminated"),
        # positive: the vessel is to starboard of the track (steer to port); Signal K crossTrackError
        _n("xte", 16, 32, S, 0.01, "m", "XTE"),
        _r("reserved6", 48, 16),
    ), 8, priority=3, interval=1.0),
    PgnDef(129284, "navigationData", "Navigation Data", (
        _n("sid", 0, 8, label="SID"),
        _n("distanceToWaypoint", 8, 32, U, 0.01, "m", "Distance to Waypoint"),
        _l("courseBearingReference", 40, 2, "DIRECTION_REFERENCE", "Course/Bearing reference"),
        _l("perpendicularCrossed", 42, 2, "YES_NO", "Perpendicular Crossed"),
        _l("arrivalCircleEntered", 44, 2, "YES_NO", "Arrival Circle Entered"),
        _l("calculationType", 46, 2, "BEARING_MODE", "Calculation Type"),
        _n("etaTime", 48, 32, U, 0.0001, "s", "ETA Time"),
        _n("etaDate", 80, 16, U, 1.0, "d", "ETA Date"),
        _n("bearingOriginToDestinationWaypoint", 96, 16, U, 0.0001, RAD,
           "Bearing, Origin to Destination Waypoint"),
        _n("bearingPositionToDestinationWaypoint", 112, 16, U, 0.0001, RAD,
           "Bearing, Position to Destination Waypoint"),
        _n("originWaypointNumber", 128, 32, label="Origin Waypoint Number"),
        _n("destinationWaypointNumber", 160, 32, label="Destination Waypoint Number"),
        _n("destinationLatitude", 192, 32, S, 1e-7, "deg", "Destination Latitude"),
        _n("destinationLongitude", 224, 32, S, 1e-7, "deg", "Destination Longitude"),
        _n("waypointClosingVelocity", 256, 16, S, 0.01, "m/s", "Waypoint Closing Velocity"),
    ), 34, fast=True, priority=3, interval=1.0),
    # the fixed part of 129285 alone: the route's name (STRING_LAU), a reserved byte and the repeating
    # waypoints follow; `encode_route_wp` / `decode_route_wp` code the whole message (encode_raw refuses it)
    PgnDef(ROUTE_WP_PGN, "navigationRouteWpInformation", "Navigation - Route/WP Information", (
        _n("startRps", 0, 16, label="Start RPS#"),
        _n("nitems", 16, 16, label="nItems"),
        _n("databaseId", 32, 16, label="Database ID"),
        _n("routeId", 48, 16, label="Route ID"),
        _l("navigationDirectionInRoute", 64, 3, "DIRECTION", "Navigation direction in route"),
        _l("supplementaryRouteWpDataAvailable", 67, 2, "OFF_ON", "Supplementary Route/WP data available"),
        _r("reserved", 69, 3),
    ), 9, fast=True, priority=6, variable=True),
    PgnDef(129539, "gnssDops", "GNSS DOPs", (
        _n("sid", 0, 8, label="SID"),
        _l("desiredMode", 8, 3, "GNSS_MODE", "Desired Mode"),
        _l("actualMode", 11, 3, "GNSS_MODE", "Actual Mode"),
        _r("reserved", 14, 2),
        _n("hdop", 16, 16, S, 0.01, label="HDOP"),
        _n("vdop", 32, 16, S, 0.01, label="VDOP"),
        _n("tdop", 48, 16, S, 0.01, label="TDOP"),
    ), 8, priority=6, interval=1.0),
    PgnDef(130306, "windData", "Wind Data", (
        _n("sid", 0, 8, label="SID"),
        _n("windSpeed", 8, 16, U, 0.01, "m/s", "Wind Speed"),
        _n("windAngle", 24, 16, U, 0.0001, RAD, "Wind Angle"),
        _l("reference", 40, 3, "WIND_REFERENCE", "Reference"),
        _r("reserved", 43, 21),
    ), 8, priority=2, interval=0.1),
)

PGNS: Final[dict[int, PgnDef]] = {d.pgn: d for d in _TABLE}

# --- the project's proprietary PGNs (Proprietary B: PDU2, single frame; docs/architecture.md, "Owners") ---

STATUS_EXT_PGN: Final = 65300  #: autopilot status extension (autopilot -> all), with every 127237
COMMAND_PGN: Final = 65301  #: autopilot command (bridge panel -> autopilot)
#: autopilot alarms, 16 bits (autopilot -> all): before its 65300 while an alarm bit >= 8 is set (NAV)
ALARMS_PGN: Final = 65302
CMD_ACK: Final = 1  #: 65301 command: acknowledge the alarms
CMD_CHANGE_HEADING: Final = 2  #: 65301 command: change the heading to steer by `arg`
CMD_TRIAL: Final = 3  #: 65301 command: start the sea trial (TRIAL mode), `arg` its amplitude (0: default)
INDUSTRY_MARINE: Final = 4
#: the first two bytes of both (little-endian): manufacturer code, 2 reserved bits (ones), industry group
PROPRIETARY_HEADER: Final[int] = PLACEHOLDER_MANUFACTURER | (0b11 << 11) | (INDUSTRY_MARINE << 13)


def _header() -> tuple[Field, ...]:
    return (
        _l("manufacturerCode", 0, 11, "MANUFACTURER_CODE", "Manufacturer Code"),
        _r("reserved", 11, 2),
        _l("industryCode", 13, 3, "INDUSTRY_CODE", "Industry Code"),
    )


_PROPRIETARY_TABLE: tuple[PgnDef, ...] = (
    PgnDef(STATUS_EXT_PGN, "steeringStandAutopilotStatus", "steering-stand: Autopilot status extension", (
        *_header(),
        _n("mode", 16, 4, label="Mode"),  # the core's mode code (firmware/core/io.py MODE_*)
        _n("controller", 20, 4, label="Controller"),  # active controller of the bank, 0-based
        _b("alarms", 24, 8, "STEERING_STAND_ALARM", "Alarms"),  # the active conditions alone
        _b("alarmsUnacked", 32, 8, "STEERING_STAND_ALARM", "Alarms unacknowledged"),  # raised, unacked
        _n("setpoint", 40, 16, U, 0.0001, RAD, "Setpoint"),  # the reference-model heading
        _n("switches", 56, 8, label="Controller switches"),  # counter, mod 256
    ), 8, priority=3, interval=0.25),
    PgnDef(COMMAND_PGN, "steeringStandAutopilotCommand", "steering-stand: Autopilot command", (
        *_header(),
        _l("command", 16, 8, "STEERING_STAND_COMMAND", "Command"),
        _n("arg", 24, 16, S, 0.0001, RAD, "Argument"),
        _r("reserved5", 40, 24),
    ), 8, priority=3),
    PgnDef(ALARMS_PGN, "steeringStandAutopilotAlarms", "steering-stand: Autopilot alarms (16 bits)", (
        *_header(),
        _b("alarms", 16, 16, "STEERING_STAND_ALARM", "Alarms"),  # all 16 bits of 65300's alarms
        _b("alarmsUnacked", 32, 16, "STEERING_STAND_ALARM", "Alarms unacknowledged"),
        _r("reserved4", 48, 16),
    ), 8, priority=3),
)

PROPRIETARY: Final[dict[int, PgnDef]] = {d.pgn: d for d in _PROPRIETARY_TABLE}


def proprietary_header_ok(payload: bytes) -> bool:
    """True if a proprietary payload starts with the project's header (manufacturer code, reserved bits
    ones, marine industry group): only then do `PROPRIETARY`'s layouts apply."""
    return len(payload) >= 2 and payload[0] | (payload[1] << 8) == PROPRIETARY_HEADER


# canboat's names of the manufacturer-proprietary PGN ranges (its "fallback" PGNs): what a decoder shows
# for a proprietary PGN whose layout it does not know (another manufacturer's, or one of ours under another
# manufacturer's header). Each starts with the same header as ours: manufacturer code (11 bits), 2
# reserved bits, industry group (3 bits).
_PROPRIETARY_RANGES: Final[tuple[tuple[int, int, str], ...]] = (
    (61184, 61184, "0xEF00: Manufacturer Proprietary single-frame addressed"),
    (65280, 65535, "0xFF00-0xFFFF: Manufacturer Proprietary single-frame non-addressed"),
    (126720, 126720, "0x1EF00: Manufacturer Proprietary fast-packet addressed"),
    (130816, 131071, "0x1FF00-0x1FFFF: Manufacturer Specific fast-packet non-addressed"),
)


def proprietary_range(pgn: int) -> str | None:
    """canboat's description of the manufacturer-proprietary range `pgn` is in, or None if it is not one."""
    for lo, hi, name in _PROPRIETARY_RANGES:
        if lo <= pgn <= hi:
            return name
    return None


def proprietary_fields(payload: bytes) -> dict[str, int | str]:
    """canboat's fields of a proprietary PGN it has no layout for: manufacturerCode, industryCode and the
    rest as hex (`data`)."""
    if len(payload) < 2:
        return {"data": payload.hex().upper()}
    head = payload[0] | (payload[1] << 8)
    return {"manufacturerCode": head & 0x7FF, "industryCode": head >> 13, "data": payload[2:].hex().upper()}


FAST_PACKET_PGNS: Final[frozenset[int]] = (
    frozenset(d.pgn for d in _TABLE if d.fast)
    | {
        126208,  # group function
        126464,  # PGN list
        126720,  # proprietary addressed fast packet
    }
    | frozenset(range(130816, 131072))  # proprietary non-addressed fast packets (canboat: all fast)
)

# Lookup tables (canboat names and codes); the raw codec does not need them, the tools print the labels.
LOOKUPS: Final[dict[str, dict[int, str]]] = {
    "DIRECTION_REFERENCE": {0: "True", 1: "Magnetic", 2: "Error"},
    "DIRECTION_RUDDER": {0: "No Order", 1: "Move to starboard", 2: "Move to port"},
    "YES_NO": {0: "No", 1: "Yes"},
    "STEERING_MODE": {
        0: "Main Steering",
        1: "Non-Follow-Up Device",
        2: "Follow-Up Device",
        3: "Heading Control Standalone",
        4: "Heading Control",
        5: "Track Control",
    },
    "TURN_MODE": {0: "Rudder limit controlled", 1: "Turn rate controlled", 2: "Radius controlled"},
    "WATER_REFERENCE": {
        0: "Paddle wheel",
        1: "Pitot tube",
        2: "Doppler",
        3: "Correlation (ultra sound)",
        4: "Electro Magnetic",
    },
    "WIND_REFERENCE": {
        0: "True (ground referenced to North)",
        1: "Magnetic (ground referenced to Magnetic North)",
        2: "Apparent",
        3: "True (boat referenced)",
        4: "True (water referenced)",
    },
    "ENGINE_INSTANCE": {0: "Single Engine or Dual Engine Port", 1: "Dual Engine Starboard"},
    "TIME_SOURCE": {
        0: "GPS",
        1: "GLONASS",
        2: "Radio Station",
        3: "Local Cesium clock",
        4: "Local Rubidium clock",
        5: "Local Crystal clock",
    },
    "CONTROLLER_STATE": {0: "Error Active", 1: "Error Passive", 2: "Bus Off"},
    "GNS": {0: "GPS", 1: "GLONASS", 2: "GPS+GLONASS", 3: "GPS+SBAS/WAAS", 4: "GPS+SBAS/WAAS+GLONASS"},
    "GNS_METHOD": {0: "no GNSS", 1: "GNSS fix", 2: "DGNSS fix", 3: "Precise GNSS", 6: "Estimated (DR) mode"},
    "GNS_INTEGRITY": {0: "No integrity checking", 1: "Safe", 2: "Caution"},
    "GNSS_MODE": {0: "1D", 1: "2D", 2: "3D", 3: "Auto"},
    "RESIDUAL_MODE": {0: "Autonomous", 1: "Differential enhanced", 2: "Estimated", 3: "Simulator",
                      4: "Manual"},
    "BEARING_MODE": {0: "Great Circle", 1: "Rhumbline"},
    "DIRECTION": {0: "Forward", 1: "Reverse"},
    "OFF_ON": {0: "Off", 1: "On"},
    "EQUIPMENT_STATUS": {0: "Operational", 1: "Fault"},
    "CERTIFICATION_LEVEL": {0: "Level A", 1: "Level B"},
    "ISO_CONTROL": {0: "ACK", 1: "NAK", 2: "Access Denied", 3: "Address Busy"},
    "INDUSTRY_CODE": {
        0: "Global",
        1: "Highway",
        2: "Agriculture",
        3: "Construction",
        4: "Marine",
        5: "Industrial",
    },
    "STEERING_STAND_COMMAND": {CMD_ACK: "Acknowledge", CMD_CHANGE_HEADING: "ChangeHeading",
                               CMD_TRIAL: "Trial"},
    "DEVICE_CLASS": {
        25: "Internetwork device",
        40: "Steering and Control surfaces",
        50: "Propulsion",
        60: "Navigation",
        120: "Display",
    },
}


# Bit lookups: bit number -> name. The alarm bits are those of the firmware core (`firmware/core/io.py`
# ALARM_<NAME> = 1 << bit; a test checks they agree), named as the stand's metrics and reports name them.
BITLOOKUPS: Final[dict[str, dict[int, str]]] = {
    "STEERING_STAND_ALARM": {
        0: "off_heading",
        1: "heading_lost",
        2: "speed_lost",
        3: "steering_failure",
        4: "task_overrun",
        5: "settings_corrupt",
        6: "heading_frozen",
        7: "xte",  # NAV mode (track control, issue 19) from here on
        8: "course_diff",
        9: "end_of_track",
        10: "position_lost",
        11: "low_speed",
        12: "course_change",
        13: "wheel_over",
    },
}


def get(pgn: int) -> PgnDef:
    """The `PgnDef` of `pgn` (KeyError if the project has no layout for it)."""
    return PGNS[pgn]


def encode_raw(pgn: int, fields: Mapping[str, int | str]) -> bytes:
    """The payload of `pgn` from raw field integers (fixed strings as str); missing fields are n/a."""
    d = PGNS.get(pgn)
    if d is None:
        raise EncodeError(f"no layout for PGN {pgn}")
    if d.variable:
        raise EncodeError(f"PGN {pgn} ({d.id}) has a variable length: encode_route_wp codes it")
    return d.encode(fields)


def decode_raw(pgn: int, payload: bytes) -> dict[str, int]:
    """Raw field integers of a payload (signed fields sign-extended; reserved, spare and strings left out)."""
    d = PGNS.get(pgn)
    if d is None:
        raise DecodeError(f"no layout for PGN {pgn}")
    return d.decode(payload)


def decode_text(pgn: int, payload: bytes) -> dict[str, str]:
    """Fixed-string fields of a payload (0xFF and NUL padding stripped)."""
    d = PGNS.get(pgn)
    if d is None:
        raise DecodeError(f"no layout for PGN {pgn}")
    return d.decode_text(payload)


# --- 129285 Navigation - Route/WP Information: variable length ----------------------------------------------
#
# canboat: the fixed rows of `PGNS[129285]` (9 bytes), then routeName (STRING_LAU: a length byte counting
# itself and the next, a control byte 1 = ASCII / 0 = UTF-16LE, the characters), reserved9 (8 bits, ones),
# then `nitems` times: wpId (16 bits), wpName (STRING_LAU), wpLatitude, wpLongitude (32 bits signed, 1e-7
# deg). A plotter sends a long route as several messages, each with the route position of its first
# waypoint in `startRps`. Raw integers here, as the rest of this module (`ROUTE_WP_ITEM` has the items'
# resolutions; their offsets are the offsets inside an item once its name is skipped).

ROUTE_WP_ITEM: Final[dict[str, Field]] = {
    "wpId": _n("wpId", 0, 16, label="WP ID"),
    "wpLatitude": _n("wpLatitude", 0, 32, S, 1e-7, "deg", "WP Latitude"),
    "wpLongitude": _n("wpLongitude", 32, 32, S, 1e-7, "deg", "WP Longitude"),
}
_FAST_MAX: Final = 223  #: the largest fast-packet payload


@dataclass(frozen=True, slots=True)
class RouteWaypoint:
    """One waypoint of 129285, raw: id (`U16_NA`: none), name, latitude and longitude in 1e-7 deg."""

    wp_id: int
    name: str
    latitude: int
    longitude: int


@dataclass(frozen=True, slots=True)
class RouteWpInfo:
    """A decoded 129285: the fixed fields (raw, `nitems` included), the route's name, its waypoints."""

    header: dict[str, int]
    route_name: str
    waypoints: tuple[RouteWaypoint, ...]


def _lau(text: str) -> bytes:
    try:
        raw = text.encode("ascii")
        control = 1
    except UnicodeEncodeError:
        raw = text.encode("utf-16-le")
        control = 0
    if len(raw) > 253:
        raise EncodeError(f"{ROUTE_WP_PGN}: string of {len(raw)} bytes, at most 253")
    return bytes((len(raw) + 2, control)) + raw


def route_wp_size(route_name: str, names: Sequence[str]) -> int:
    """The payload length of a 129285 with this route name and these waypoint names (at most 223 fit)."""
    return PGNS[ROUTE_WP_PGN].length + len(_lau(route_name)) + 1 + sum(12 + len(_lau(n)) - 2 for n in names)


def _check(f: Field, v: int) -> int:
    if isinstance(v, bool) or not isinstance(v, int):
        raise EncodeError(f"{ROUTE_WP_PGN}.{f.name}: raw values are integers, got {v!r}")
    lo = -(1 << (f.length - 1)) if f.signed else 0
    hi = (1 << (f.length - 1)) - 1 if f.signed else f.mask
    if v < lo or v > hi:
        raise EncodeError(f"{ROUTE_WP_PGN}.{f.name}: {v} outside {lo}..{hi}")
    return v & f.mask


def encode_route_wp(header: Mapping[str, int], route_name: str, waypoints: Sequence[RouteWaypoint]) -> bytes:
    """The whole 129285 payload: the fixed fields (raw; `nitems` is the number of waypoints, left out or
    equal), the route's name and the waypoints. EncodeError for a bad value or more than 223 bytes."""
    d = PGNS[ROUTE_WP_PGN]
    fixed = dict(header)
    n = fixed.setdefault("nitems", len(waypoints))
    if n != len(waypoints):
        raise EncodeError(f"{ROUTE_WP_PGN}: nitems {n} for {len(waypoints)} waypoints")
    out = bytearray(d.encode(fixed))
    out += _lau(route_name)
    out.append(0xFF)  # reserved9
    wid, wla, wlo = ROUTE_WP_ITEM["wpId"], ROUTE_WP_ITEM["wpLatitude"], ROUTE_WP_ITEM["wpLongitude"]
    for w in waypoints:
        out += _check(wid, w.wp_id).to_bytes(2, "little")
        out += _lau(w.name)
        out += _check(wla, w.latitude).to_bytes(4, "little")
        out += _check(wlo, w.longitude).to_bytes(4, "little")
    if len(out) > _FAST_MAX:
        raise EncodeError(f"{ROUTE_WP_PGN}: {len(out)} bytes, a fast packet holds at most {_FAST_MAX}")
    return bytes(out)


def _read_lau(payload: bytes, i: int) -> tuple[str, int]:
    if i + 2 > len(payload):
        raise DecodeError(f"PGN {ROUTE_WP_PGN}: a string cut short at byte {i}")
    n, control = payload[i], payload[i + 1]
    if n < 2 or i + n > len(payload):
        raise DecodeError(f"PGN {ROUTE_WP_PGN}: a string of length {n} at byte {i} of {len(payload)}")
    raw = bytes(payload[i + 2 : i + n])
    if control == 1:
        text = raw.decode("ascii", errors="replace")
    elif control == 0:
        text = raw.decode("utf-16-le", errors="replace")
    else:
        raise DecodeError(f"PGN {ROUTE_WP_PGN}: string control byte {control} (0 UTF-16, 1 ASCII)")
    return text.rstrip("\x00\xff"), i + n


def _signed(raw: bytes) -> int:
    return int.from_bytes(raw, "little", signed=True)


def decode_route_wp(payload: bytes) -> RouteWpInfo:
    """A whole 129285 payload; DecodeError when it is shorter than its `nitems` waypoints need."""
    d = PGNS[ROUTE_WP_PGN]
    header = d.decode(payload)
    name, i = _read_lau(payload, d.length)
    i += 1  # reserved9
    n = header["nitems"]
    if n == U16_NA:
        n = 0
    wps: list[RouteWaypoint] = []
    for k in range(n):
        if i + 2 > len(payload):
            raise DecodeError(f"PGN {ROUTE_WP_PGN}: {k} of {n} waypoints in {len(payload)} bytes")
        wp_id = int.from_bytes(payload[i : i + 2], "little")
        wp_name, i = _read_lau(payload, i + 2)
        if i + 8 > len(payload):
            raise DecodeError(f"PGN {ROUTE_WP_PGN}: waypoint {k} cut short in {len(payload)} bytes")
        lat, lon = _signed(payload[i : i + 4]), _signed(payload[i + 4 : i + 8])
        wps.append(RouteWaypoint(wp_id, wp_name, lat, lon))
        i += 8
    return RouteWpInfo(header, name, tuple(wps))
