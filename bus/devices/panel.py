"""The bridge panel: an NMEA 2000 node (NAME class 40, function 140 "mode controller") that commands the
autopilot and shows its status, exactly as `stand console` does.

Commands go over the bus, never into the firmware's memory:

* engage / standby / heading to steer / rudder limit / off-heading limit: 127237 Heading/Track control
  with only the fields that change (the others "not available", which the autopilot reads as "no change");
* acknowledge and change-heading-by: the proprietary 65301 command (`bus/n2k/proprietary.py`, DBC in
  `firmware/hal/steering_stand.dbc`); NMEA 2000 has no acknowledge in 127237;
* with an NMEA 0183 port (`via="n0183"`), the same as HTC and ACN sentences (talker II).

`service()` reads the bus and decodes the autopilot's 127237 and 65300 status into `status` (SI units) and
its 127245 orders into `rudder_order`; only frames from the address the autopilot's NAME has claimed count.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any, TypedDict

import can

from bus import nmea0183
from bus.n2k import proprietary
from bus.n2k.claim import Name, make_name
from bus.n2k.node import N2kNode, ProductInfo
from bus.n2k.pgns import PGNS, S16_NA, U16_NA

PANEL_NAME = make_name("panel", 0x0C0001)
PANEL_ADDRESS = 30
_HTC = PGNS[127237]
_RES = _HTC.field("headingToSteerCourse").resolution  # 0.0001 rad: every angle of 127237, 127245, 65300/1
_PER_RAD = round(1.0 / _RES)  # 10000 (an exact integer)


class PanelStatus(TypedDict, total=False):
    """`BridgePanel.status`: the autopilot's last 127237 in SI units (None = not available); empty before."""

    steering_mode: int
    heading_to_steer: float | None
    commanded_rudder: float | None
    rudder_limit: float | None
    rudder_limit_exceeded: bool
    off_heading_limit: float | None
    off_heading_exceeded: bool
    vessel_heading: float | None


class PanelExt(TypedDict, total=False):
    """`BridgePanel.ext`: the autopilot's last 65300 (`proprietary.StatusFields`, raw) and its setpoint in
    rad; empty before the first."""

    mode: int
    controller: int
    alarms: int
    alarmsUnacked: int
    setpoint: int
    switches: int
    setpoint_rad: float


def _wire(rad: float) -> int:
    if not math.isfinite(rad):
        raise ValueError(f"angle must be finite, got {rad!r}")
    return int(round(rad * _PER_RAD))


class BridgePanel:
    def __init__(self, can_bus: can.BusABC, clock: Callable[[], float], autopilot_name: Name | int, *,
                 port: Any = None, via: str = "n2k", name: Any = PANEL_NAME,
                 address: int = PANEL_ADDRESS) -> None:
        if via not in ("n2k", "n0183"):
            raise ValueError("via must be n2k or n0183")
        if via == "n0183" and port is None:
            raise ValueError("an NMEA 0183 panel needs a port")
        self.node = N2kNode(can_bus, name, address, clock=clock,
                            product_info=ProductInfo(model_id="steering-stand bridge panel",
                                                     product_code=140))
        self.clock = clock
        self.autopilot_name = autopilot_name
        self.port = port
        self.via = via
        self.status: PanelStatus = {}
        self.ext: PanelExt = {}
        self.rudder_order: float | None = None
        self.status_frames = 0
        self.ext_frames = 0
        self.sent = 0
        self.lines_in = 0
        self.history: list[dict[str, Any]] = []  # (t, controller, mode) at each change, from 65300
        self.keep_history = True

    @property
    def name(self) -> Any:
        return self.node.name

    def start(self) -> None:
        self.node.start()

    # ---- commands ---------------------------------------------------------------------------------------
    def _htc(self, **fields: int) -> bool:
        ok = self.node.send_payload(127237, _HTC.encode(fields))
        self.sent += 1
        return ok

    def _htc_0183(self, mode: str | None = None, *, heading_to_steer: float | None = None,
                  rudder_limit: float | None = None, off_heading_limit: float | None = None) -> bool:
        """An HTC with the steering mode and the SI values given (`bus.nmea0183.htc`), the others empty."""
        self.port.write_line(nmea0183.htc(mode=mode, turn_mode=None, heading_to_steer=heading_to_steer,
                                          rudder_limit=rudder_limit, off_heading_limit=off_heading_limit))
        self.sent += 1
        return True

    def engage(self) -> bool:
        if self.via == "n0183":
            return self._htc_0183(mode="S")
        return self._htc(steeringMode=3)

    def standby(self) -> bool:
        if self.via == "n0183":
            return self._htc_0183(mode="M")
        return self._htc(steeringMode=0)

    def set_heading(self, rad: float) -> bool:
        raw = _wire(rad % (2 * math.pi)) % 62832
        if self.via == "n0183":
            return self._htc_0183(heading_to_steer=raw * _RES)
        return self._htc(headingToSteerCourse=raw)

    def set_rudder_limit(self, rad: float) -> bool:
        if not 0 < rad <= math.radians(45):
            raise ValueError(f"rudder limit {rad!r} rad outside (0, 45 deg]")
        if self.via == "n0183":
            return self._htc_0183(rudder_limit=rad)
        return self._htc(rudderLimit=_wire(rad))

    def set_off_heading_limit(self, rad: float) -> bool:
        if not 0 < rad <= math.pi:
            raise ValueError(f"off-heading limit {rad!r} rad outside (0, 180 deg]")
        if self.via == "n0183":
            return self._htc_0183(off_heading_limit=rad)
        return self._htc(offHeadingLimit=_wire(rad))

    def change_heading(self, rad: float) -> bool:
        ok = self.node.send_payload(proprietary.COMMAND_PGN,
                                    proprietary.encode_command(proprietary.CMD_CHANGE_HEADING, _wire(rad)),
                                    prio=proprietary.PRIORITY)
        self.sent += 1
        return ok

    def ack(self) -> bool:
        if self.via == "n0183":
            self.port.write_line(nmea0183.acn(self.clock(), None, instance=None))  # every alert
            self.sent += 1
            return True
        ok = self.node.send_payload(proprietary.COMMAND_PGN, proprietary.encode_command(proprietary.CMD_ACK),
                                    prio=proprietary.PRIORITY)
        self.sent += 1
        return ok

    # ---- status -----------------------------------------------------------------------------------------
    def autopilot_address(self) -> int | None:
        return self.node.address_of(self.autopilot_name)

    def service(self, timeout: float = 0.0) -> None:
        if self.port is not None:
            self.lines_in += len(self.port.read_lines())  # the autopilot's HTD, ALR, TXT
        msgs = self.node.poll(timeout)
        if not msgs:
            return
        ap = self.autopilot_address()
        for m in msgs:
            if m.src != ap:
                continue
            pgn = m.pgn
            if pgn == 127237 and m.raw is not None:
                r = m.raw
                self.status_frames += 1
                self.status = {
                    "steering_mode": r["steeringMode"],
                    "heading_to_steer": None if r["headingToSteerCourse"] == U16_NA
                    else r["headingToSteerCourse"] * _RES,
                    "commanded_rudder": None if r["commandedRudderAngle"] == S16_NA
                    else r["commandedRudderAngle"] * _RES,
                    "rudder_limit": None if r["rudderLimit"] == U16_NA else r["rudderLimit"] * _RES,
                    "rudder_limit_exceeded": r["rudderLimitExceeded"] == 1,
                    "off_heading_limit": None if r["offHeadingLimit"] == U16_NA
                    else r["offHeadingLimit"] * _RES,
                    "off_heading_exceeded": r["offHeadingLimitExceeded"] == 1,
                    "vessel_heading": None if r["vesselHeading"] == U16_NA else r["vesselHeading"] * _RES,
                }
            elif pgn == proprietary.STATUS_PGN:
                dec = proprietary.decode_status(m.payload)
                if dec is None:
                    continue
                d: PanelExt = {**dec}
                self.ext_frames += 1
                if self.keep_history and (not self.ext or d["controller"] != self.ext.get("controller")
                                          or d["mode"] != self.ext.get("mode")):
                    self.history.append({"t": m.timestamp, "controller": d["controller"], "mode": d["mode"]})
                d["setpoint_rad"] = d["setpoint"] * _RES
                self.ext = d
            elif pgn == 127245 and m.raw is not None:
                a = m.raw["angleOrder"]
                self.rudder_order = None if a == S16_NA else a * _RES
