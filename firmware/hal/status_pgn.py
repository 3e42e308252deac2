"""The project's two proprietary NMEA 2000 frames (Proprietary B, single frame, PDU2), described in
`firmware/hal/steering_stand.dbc` for cantools.

127237 has no field for the active controller of the speed-scheduled bank, the alarm set or the filtered
setpoint, which a steering stand must see on the bus. So the autopilot sends, in the same 250 ms status
cycle as 127237, a proprietary status extension; and the bridge panel acknowledges alarms with a
proprietary command (NMEA 2000 has no acknowledge in 127237).

Both start with the Proprietary B header: manufacturer code (11 bits; `PLACEHOLDER_MANUFACTURER` 2000,
an unassigned code), 2 reserved bits (ones), industry group (3 bits, 4 = marine). A receiver ignores frames
with another manufacturer code.

65300 Autopilot status extension (autopilot -> all), priority 3, with every 127237:

| bits | field | unit |
|---|---|---|
| 0-10 | manufacturerCode | 2000 |
| 11-12 | reserved | ones |
| 13-15 | industryCode | 4 |
| 16-19 | mode | core mode code (firmware/core/io.py) |
| 20-23 | controller | active controller index of the bank, 0-based |
| 24-31 | alarms | active alarm bits (core `alarms`) |
| 32-39 | alarmsUnacked | unacknowledged alarm bits |
| 40-55 | setpoint | uint16, 0.0001 rad (reference-model heading) |
| 56-63 | switches | controller switch counter, mod 256 |

65301 Autopilot command (panel -> autopilot), priority 3: header as above; bits 16-23 command (1 =
acknowledge alarms, 2 = change heading by arg); bits 24-39 arg (int16, 0.0001 rad); bits 40-63 ones.
"""

from __future__ import annotations

STATUS_PGN = 65300
COMMAND_PGN = 65301
PRIORITY = 3
MANUFACTURER = 2000
INDUSTRY = 4
HEADER = MANUFACTURER | (0b11 << 11) | (INDUSTRY << 13)

CMD_ACK = 1
CMD_CHANGE_HEADING = 2


def encode_status(mode: int, controller: int, alarms: int, unacked: int, setpoint: int,
                  switches: int) -> bytes:
    x = (
        HEADER
        | ((mode & 0xF) << 16)
        | ((controller & 0xF) << 20)
        | ((alarms & 0xFF) << 24)
        | ((unacked & 0xFF) << 32)
        | ((setpoint & 0xFFFF) << 40)
        | ((switches & 0xFF) << 56)
    )
    return x.to_bytes(8, "little")


def decode_status(payload: bytes) -> dict[str, int] | None:
    if len(payload) < 8:
        return None
    x = int.from_bytes(payload[:8], "little")
    if x & 0xFFFF != HEADER:
        return None
    return {
        "mode": (x >> 16) & 0xF,
        "controller": (x >> 20) & 0xF,
        "alarms": (x >> 24) & 0xFF,
        "alarmsUnacked": (x >> 32) & 0xFF,
        "setpoint": (x >> 40) & 0xFFFF,
        "switches": (x >> 56) & 0xFF,
    }


def encode_command(cmd: int, arg: int = 0) -> bytes:
    if not 0 <= cmd <= 255:
        raise ValueError(f"command {cmd} outside 0..255")
    if not -32768 <= arg <= 32767:
        raise ValueError(f"argument {arg} outside int16")
    x = HEADER | (cmd << 16) | ((arg & 0xFFFF) << 24) | (0xFFFFFF << 40)
    return x.to_bytes(8, "little")


def decode_command(payload: bytes) -> tuple[int, int] | None:
    if len(payload) < 5:
        return None
    x = int.from_bytes(payload[:8].ljust(8, b"\xff"), "little")
    if x & 0xFFFF != HEADER:
        return None
    arg = (x >> 24) & 0xFFFF
    if arg & 0x8000:
        arg -= 0x10000
    return (x >> 16) & 0xFF, arg
