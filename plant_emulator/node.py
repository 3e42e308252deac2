"""`ship-plant run`: the plant process on the bus, and the lockstep time master.

`PlantNode` puts a `Plant` on a python-can bus and an NMEA 0183 line port:

| device | NMEA 2000 NAME (class / function) | address | NMEA 2000 | NMEA 0183 |
|---|---|---|---|---|
| gyro compass | 40 / 160 heading sensor | 10 | 127250, 127251 (`--heading-from n2k`) | HEHDT, HEROT |
| steering gear | 40 / 155 rudder | 11 | 127245 Position; follows 127245 Angle Order | RCRSA (1 Hz) |
| speed log | 60 / 155 speed | 12 | 128259 (`--speed-from n2k`) | VWVHW (`n0183`) |
| GNSS | 60 / 145 position | 13 | 129025, 129026, 129029, 129539; 126992 (time) | GPRMC, VTG, GGA, GSA, GSV |
| wind instrument (when the plant has one) | 85 / 130 atmospheric | 14 | 130306 apparent wind | |

Each device is its own `N2kNode` (own NAME, own claimed address, heartbeat, ISO requests answered); in one
process they share one python-can handle: frames read from it go to the nodes that need them (network
management frames and frames addressed to a node to every node, 127245 to the gear), which keeps the
per-tick path short.

Each sensor publishes at its own rate (the plant's `sensor_readings()` gives what is due); values are sent as
measured, NaN and spikes included (an NaN heading goes out as the text `nan` in HDT, as the "error"
sentinel in 127250): the autopilot's HAL must cope. RSA uses the talker RC (propulsion/steering remote
control, as seen in NAVIS manuals): there is no talker for a rudder angle sensor.

The steering gear follows 127245 Angle Orders only from the address the autopilot's NAME has claimed (the
gear's address table, from the 60928 claims; it asks for them with a 59904 request at start). Orders from any
other source are ignored and counted (`orders_ignored`).

Lockstep (the plant is the time master), tick k: publish the sensor frames and sentences due at t_k, send
System Time 126992 (SID = k mod 253, time = the simulated time), and `$PSSTK,<SID>` after the tick's
sentences when the NMEA 0183 link is not synchronous; wait for the autopilot's answer (its 127245, an order
or "no order") up to `answer_timeout`; a missing answer is a missed tick (counted, the gear keeps the last
order); step the plant to t_{k+1}.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from typing import Any

import can

from bus import nmea0183
from bus.can_message import extended_message
from bus.n2k import ids, systime
from bus.n2k.claim import Name, make_name
from bus.n2k.node import N2kNode, ProductInfo
from bus.n2k.pgns import PGNS, Field, error_value, max_valid, min_valid, na_value
from bus.nmea0183_text import hdt_measured, rot_measured
from bus.observed import ObservedBus
from bus.packed_frames import CAN_EFF_FLAG, CAN_EFF_MASK, CAN_KIND_MASK, HEADER

from .plant import Plant
from .sensors import Gnss

# the autopilot's default NAME (firmware.node.DEFAULT_NAME; a test checks they agree: no import across)
AUTOPILOT_NAME = make_name("autopilot", 0x0A0001).value
AUTOPILOT_ADDRESS = 20

DEVICES: dict[str, tuple[str, int, int]] = {  # kind -> (role, unique number, preferred address)
    "gyro": ("heading", 0x0B0001, 10),
    "gear": ("rudder", 0x0B0002, 11),
    "log": ("speed", 0x0B0003, 12),
    "gnss": ("gnss", 0x0B0004, 13),
}
WIND_DEVICE = ("wind", 0x0B0005, 14)  # only with a wind instrument (`PlantConfig.wind_instrument`)
EPOCH0 = 1_780_272_000.0  # 2026-06-01T00:00:00Z: simulated time 0 of a run
PGN_RUDDER = 127245
PGN_TIME = 126992

_HEADING = PGNS[127250]
_ROT = PGNS[127251]
_SPEED = PGNS[128259]
_RUDDER = PGNS[127245]
_POS = PGNS[129025]
_COGSOG = PGNS[129026]
_TIME = PGNS[126992]
_WIND = PGNS[130306]

_Quant = tuple[float, int, int, int]  # a field's resolution, valid range and error sentinel


def _quant(f: Field) -> _Quant:
    err = error_value(f)
    assert err is not None, f.name
    return f.resolution, min_valid(f), max_valid(f), err


def _raw(x: float, q: _Quant) -> int:
    """The raw value of a measured physical value in the field `q` describes (`_quant`, from the PGN table):
    NaN or infinite -> the error sentinel, out of the valid range -> the error sentinel."""
    res, lo, hi, err = q
    if x != x or x in (math.inf, -math.inf):
        return err
    r = round(x / res)
    return r if lo <= r <= hi else err


_Q_HEADING = _quant(_HEADING.field("heading"))
_Q_ROT = _quant(_ROT.field("rate"))
_Q_STW = _quant(_SPEED.field("speedWaterReferenced"))
_Q_LAT = _quant(_POS.field("latitude"))
_Q_LON = _quant(_POS.field("longitude"))
_Q_COG = _quant(_COGSOG.field("cog"))
_Q_SOG = _quant(_COGSOG.field("sog"))
_Q_RUDDER = _quant(_RUDDER.field("position"))
_Q_WSPEED = _quant(_WIND.field("windSpeed"))
_Q_WANGLE = _quant(_WIND.field("windAngle"))
WIND_APPARENT = 2  # 130306 reference: apparent
_GNSS_POS = PGNS[129029]
_DOPS = PGNS[129539]
_Q_GLAT = _quant(_GNSS_POS.field("latitude"))
_Q_GLON = _quant(_GNSS_POS.field("longitude"))
_Q_GALT = _quant(_GNSS_POS.field("altitude"))
_Q_GSEP = _quant(_GNSS_POS.field("geoidalSeparation"))
_Q_HDOP = _quant(_DOPS.field("hdop"))
_Q_VDOP = _quant(_DOPS.field("vdop"))
_Q_PDOP = _quant(_GNSS_POS.field("pdop"))
_ORDER = _RUDDER.field("angleOrder")
_ORDER_NA = na_value(_ORDER)  # "no order"
_ORDER_MAX = max_valid(_ORDER)
_ORDER_RES = _ORDER.resolution
_DIRECTION_NA = na_value(_RUDDER.field("directionOrder"))
# a received Zenoh sample (frames back to back in `bus.packed_frames`' layout): what `dispatch` reads itself
_unpack_sample_header = HEADER.unpack_from


class PlantNode:
    """The plant's devices on a CAN bus and an NMEA 0183 port."""

    def __init__(
        self,
        plant: Plant,
        can_bus: can.BusABC,
        port: Any = None,
        *,
        clock: Callable[[], float] | None = None,
        ts: float = 0.1,
        heading_from: str = "n0183",
        speed_from: str = "n0183",
        autopilot_name: int = AUTOPILOT_NAME,
        marker: bool = False,
        nmea_rudder: bool = True,
        gnss_nmea: bool = True,
        answer_timeout: float = 1.0,
        lockstep: bool = True,
    ) -> None:
        if heading_from not in ("n0183", "n2k") or speed_from not in ("n0183", "n2k"):
            raise ValueError("heading_from / speed_from must be n0183 or n2k")
        self.plant = plant
        self.bus = can_bus
        self.port = port
        self.ts = ts
        n = ts / plant.h
        self.substeps = max(1, int(round(n)))
        if abs(self.substeps * plant.h - ts) > 1e-9:
            raise ValueError(f"task period {ts} s is not a multiple of the plant step {plant.h} s")
        self.k = 0  # tick
        self.sim_t = 0.0  # simulated time of tick k (s from the start of the run)
        self.clock: Callable[[], float] = clock if clock is not None else (lambda: EPOCH0 + self.sim_t)
        self.heading_n2k = heading_from == "n2k"
        self.speed_n2k = speed_from == "n2k"
        self.marker = marker and port is not None
        self.nmea_rudder = nmea_rudder and port is not None
        self._rsa_every = max(1, int(round(1.0 / ts)))  # RSA for displays and the VDR at 1 Hz
        self._rsa_n = 0
        self.gnss_nmea = gnss_nmea and port is not None
        self.autopilot_name = autopilot_name
        self.answer_timeout = answer_timeout
        self.lockstep = lockstep  # False: System Time at its default 1 s interval, no handshake
        self._t_time = -1e18
        self.handles: dict[str, ObservedBus] = {}
        self.nodes: dict[str, N2kNode] = {}
        devices = dict(DEVICES)
        if plant.sensors.get("wind") is not None:
            devices["wind"] = WIND_DEVICE
        for kind, (role, unique, addr) in devices.items():
            h = ObservedBus(can_bus, shared=True, name="shared")  # its inbox: what dispatch() gives it
            self.handles[kind] = h
            self.nodes[kind] = N2kNode(h, make_name(role, unique), addr, clock=self.clock,
                                       product_info=ProductInfo(model_id=f"steering-stand {role}",
                                                                product_code=unique & 0xFFFF))
        self.gear = self.nodes["gear"]
        self._sid = {"gyro": 0, "log": 0, "gnss": 0, "wind": 0}
        self._pub = {"gyro": self._pub_gyro, "log": self._pub_log, "gnss": self._pub_gnss,
                     "rudder": self._pub_rudder, "wind": self._pub_wind}
        self.order: float | None = None  # last accepted order, rad
        self._new_order: float | None = None
        self.answered = False
        self.pending_speed: float | None = None
        self.pending_rpm: float | None = None
        self.pending_stw: float | None = None  # speed-through-water order (the engine's speed governor)
        self.counters = {"ticks": 0, "missed_ticks": 0, "orders": 0, "no_orders": 0, "orders_ignored": 0,
                         "orders_invalid": 0, "frames_in": 0, "sentences_out": 0, "sentences_in": 0}
        self._ap_addr: int | None = None
        rs = getattr(can_bus, "recv_sample", None)
        # a bus that hands over whole samples (`ZenohBus.recv_sample`) and filters nothing: `dispatch` takes
        # them apart itself and makes a `can.Message` only of the frames a device reads
        self._recv_sample: Callable[[float], tuple[float, bytes] | None] | None = (
            rs if callable(rs) and getattr(can_bus, "filters", None) is None else None)
        self._rx_channel: str | None = getattr(can_bus, "rx_channel", None) if self._recv_sample else None
        hold = getattr(can_bus, "hold", None)
        self._hold: Callable[[], None] | None = hold if callable(hold) else None
        self._flush: Callable[[], None] = getattr(can_bus, "flush", lambda: None)
        # a port that takes several lines at once gets a tick's sentences (and the marker) in one call
        wl = getattr(port, "write_lines", None) if port is not None else None
        self._write_lines: Callable[[list[str]], None] | None = wl if callable(wl) else None
        self._said: list[str] | None = None  # the tick's sentences not sent yet (with `_write_lines`)
        self._fix_key: tuple[object, ...] | None = None  # `_fix_sentences`: the fix they were made for
        self._fix_text: tuple[str, ...] = ()

    # ---- start ------------------------------------------------------------------------------------------
    def start(self) -> None:
        for node in self.nodes.values():
            node.start()

    def request_claims(self) -> None:
        """Ask every node for its address claim (the gear learns where the autopilot is)."""
        self.gear.request(60928)

    def autopilot_address(self) -> int | None:
        a = self.gear.address_of(self.autopilot_name)
        self._ap_addr = a
        return a

    # ---- NMEA 0183 --------------------------------------------------------------------------------------
    def _say(self, line: str) -> None:
        said = self._said
        if said is not None:
            said.append(line)
        else:
            self.port.write_line(line)
        self.counters["sentences_out"] += 1

    def _send_said(self) -> None:
        said = self._said
        if said:
            self._said = []
            self._write_lines(said)  # type: ignore[misc]

    # ---- publishers ---------------------------------------------------------------------------------------
    def _next_sid(self, kind: str) -> int:
        s = self._sid[kind]
        self._sid[kind] = (s + 1) % 253
        return s

    def _pub_gyro(self, v: dict[str, float]) -> None:
        hdg = v["heading"]
        rot = v["rot"]
        if self.heading_n2k:
            sid = self._next_sid("gyro")
            node = self.nodes["gyro"]
            node.send_payload(127250, _HEADING.encode({"sid": sid, "heading": _raw(hdg, _Q_HEADING),
                                                       "reference": 0}))
            node.send_payload(127251, _ROT.encode({"sid": sid, "rate": _raw(rot, _Q_ROT)}))
        if self.port is not None and not self.heading_n2k:  # nmea0183.hdt / rot(..., measured=True)
            self._say(hdt_measured(hdg))
            self._say(rot_measured(rot))

    def _pub_log(self, v: dict[str, float]) -> None:
        stw = v["stw"]
        if self.speed_n2k:
            self.nodes["log"].send_payload(128259, _SPEED.encode(
                {"sid": self._next_sid("log"), "speedWaterReferenced": _raw(stw, _Q_STW),
                 "speedWaterReferencedType": 0}))
        if self.port is not None and not self.speed_n2k:
            self._say(nmea0183.vhw(stw, measured=True))

    def _pub_gnss(self, v: dict[str, float]) -> None:
        lat, lon, cog, sog = v["lat"], v["lon"], v["cog"], v["sog"]
        node = self.nodes["gnss"]
        node.send_payload(129025, _POS.encode({"latitude": _raw(lat, _Q_LAT),
                                               "longitude": _raw(lon, _Q_LON)}))
        sid = self._next_sid("gnss")
        node.send_payload(129026, _COGSOG.encode({"sid": sid, "cogReference": 0,
                                                 "cog": _raw(cog, _Q_COG), "sog": _raw(sog, _Q_SOG)}))
        g = self.plant.sensors.get("gnss")
        if isinstance(g, Gnss):  # the fix as the receiver reports it (GGA/GSA's NMEA 2000 twins)
            fixed = math.isfinite(lat) and math.isfinite(lon)
            days, tod = systime.to_raw(self.clock())
            node.send_payload(129029, _GNSS_POS.encode({
                "sid": sid, "date": days, "time": tod,
                "latitude": _raw(lat, _Q_GLAT), "longitude": _raw(lon, _Q_GLON),
                "altitude": _raw(g.altitude + g.geoid_separation, _Q_GALT),
                "gnssType": 0, "method": 1 if fixed else 0, "integrity": 0,
                "numberOfSvs": len(g.prns) if fixed else 0,
                "hdop": _raw(g.hdop, _Q_HDOP), "pdop": _raw(g.pdop, _Q_PDOP),
                "geoidalSeparation": _raw(g.geoid_separation, _Q_GSEP), "referenceStations": 0}))
            node.send_payload(129539, _DOPS.encode({
                "sid": sid, "desiredMode": 3, "actualMode": 2 if fixed else 7,
                "hdop": _raw(g.hdop, _Q_HDOP), "vdop": _raw(g.vdop, _Q_VDOP)}))
        if self.gnss_nmea:
            t = self.clock()
            day = time.gmtime(t)
            date = (day.tm_year, day.tm_mon, day.tm_mday)
            self._say(nmea0183.rmc(t, lat, lon, sog, cog, date, mode="A", measured=True))
            self._say(nmea0183.vtg(cog, sog, measured=True))
            # the fix: quality, satellites, DOPs, altitude (gpsd reports a 3D fix from GSA, HDOP from GGA)
            g = self.plant.sensors.get("gnss")
            if isinstance(g, Gnss):
                fixed = math.isfinite(lat) and math.isfinite(lon)
                self._say(nmea0183.gga(t, lat, lon, g.quality if fixed else 0, len(g.prns), g.hdop,
                                       g.altitude, g.geoid_separation))
                for line in self._fix_sentences(g, fixed):
                    self._say(line)

    def _fix_sentences(self, g: Gnss, fixed: bool) -> tuple[str, ...]:
        """GSA and GSV: the receiver's constants (fix type, satellites, DOPs), not readings: formatted again
        only when they or the fix's presence change."""
        key = (fixed, g.fix, g.prns, g.pdop, g.hdop, g.vdop, g.sky)
        if key != self._fix_key:
            self._fix_key = key
            self._fix_text = (nmea0183.gsa(g.fix if fixed else 1, g.prns, g.pdop, g.hdop, g.vdop),
                              *nmea0183.gsv(g.sky if fixed else ()))
        return self._fix_text

    def _pub_rudder(self, v: dict[str, float]) -> None:
        a = v["angle"]
        self.gear.send_payload(PGN_RUDDER, _RUDDER.encode({"instance": 0, "position": _raw(a, _Q_RUDDER)}))
        if self.nmea_rudder:
            n = self._rsa_n
            self._rsa_n = n + 1
            if n % self._rsa_every == 0:
                self._say(nmea0183.rsa(a, talker="RC", measured=True))

    def _pub_wind(self, v: dict[str, float]) -> None:
        self.nodes["wind"].send_payload(130306, _WIND.encode(
            {"sid": self._next_sid("wind"), "windSpeed": _raw(v["speed"], _Q_WSPEED),
             "windAngle": _raw(v["angle"], _Q_WANGLE), "reference": WIND_APPARENT}))

    def publish(self) -> None:
        """Tick k: the sensor frames and sentences due now, System Time 126992, the tick marker.

        On a bus that can hold frames (Zenoh: `hold()` / `flush()`) the tick's CAN frames leave back to
        back after the last one is encoded (the same frames, in the same order; over Zenoh one sample).

        In lockstep with an answer wait, an answer already waiting belongs to an earlier tick (it came after
        that tick was closed: late, or a duplicate): its order is taken, but it does not answer tick k.
        Without this, one late answer leaves the plant closing every later tick with the answer to the
        tick before."""
        if self.lockstep and self.answer_timeout > 0.0:
            self.dispatch(0.0)
            self.answered = False
        hold = self._hold
        if self._write_lines is not None:
            self._said = []
        try:
            if hold is not None:
                hold()
            try:
                for r in self.plant.sensor_readings():
                    self._pub[r.kind](r.values)
                self._send_time()
            finally:
                if hold is not None:
                    self._flush()
        finally:
            self._send_said()
            self._said = None

    def _send_time(self) -> None:
        t = self.clock()
        if not self.lockstep:
            if t - self._t_time < 1.0 - 1e-6:
                return
            self._t_time = t
        day = int(t // 86400.0)
        tod = round((t - day * 86400.0) * 1e4)
        sid = self.k % 253
        payload = _TIME.encode({"sid": sid, "source": 0, "date": day, "time": tod})
        if self._hold is None:
            self._send_said()  # a bus that sends at once: the sentences before the 126992, as they were
        self.nodes["gnss"].send_payload(PGN_TIME, payload)
        if self.marker:
            # after the tick's sentences (all it vouches for); with the CAN frames held, before they leave,
            # so that it is in when the autopilot has the 126992 (no wait on the NMEA port)
            self._say(nmea0183.tick_marker(sid))
        self._send_said()  # the tick's sentences and the marker, before the held CAN frames leave (publish)

    # ---- receiving ----------------------------------------------------------------------------------------
    def dispatch(self, timeout: float = 0.0) -> None:
        """Read the shared handle; hand each frame to the nodes that need it."""
        if self._recv_sample is not None:
            n = self._dispatch_samples(self._recv_sample, timeout)
        else:
            bus = self.bus
            msg = bus.recv(timeout)
            n = 0
            while msg is not None:
                n += 1
                self._route(msg)
                msg = bus.recv(0.0)
        self.counters["frames_in"] += n
        if n:
            for kind, h in self.handles.items():
                if h.inbox:
                    msgs = self.nodes[kind].feed(h.inbox)  # poll() without the python-can round trip
                    if kind == "gear":
                        for m in msgs:
                            if m.pgn == PGN_RUDDER:
                                self._on_rudder(m)

    def _route(self, msg: can.Message) -> None:
        """A frame read off the bus to the devices' inboxes: 127245 to the gear, PDU1 frames to every device
        (requests, claims, acknowledgements, addressed messages), the rest to none."""
        pgn = ids.pgn_of(msg.arbitration_id)
        if pgn == PGN_RUDDER:
            self.handles["gear"].inbox.append(msg)
        elif ids.is_pdu1(pgn):
            for h in self.handles.values():
                h.inbox.append(msg)

    def _dispatch_samples(self, recv_sample: Callable[[float], tuple[float, bytes] | None],
                          timeout: float) -> int:
        """`dispatch`'s reading on a bus of whole samples (Zenoh): every sample waiting (up to `timeout` s
        for the first) taken apart here; a `can.Message` (the one `recv` would have given: arrival time,
        channel) only of the frames `_route` hands to a device. A frame that is not a plain extended data
        frame (remote, error, FD, 11-bit, malformed) and the rest of its sample go through the bus's own
        parser (`bus.transports.zenoh_bus.unpack_frames`), as `recv` would. The frames read."""
        gear_in = self.handles["gear"].inbox
        channel = self._rx_channel
        n = 0
        got = recv_sample(timeout)
        while got is not None:
            t, payload = got
            size = len(payload)
            off = 0
            while off < size:
                if size - off >= 6:
                    can_id, length, flags = _unpack_sample_header(payload, off)
                    end = off + 6 + length
                    if (not flags and can_id & CAN_KIND_MASK == CAN_EFF_FLAG and length <= 8
                            and end <= size):
                        n += 1
                        aid = can_id & CAN_EFF_MASK
                        pgn = ids.pgn_of(aid)
                        if pgn == PGN_RUDDER:
                            gear_in.append(extended_message(aid, payload[off + 6:end], channel, t, True))
                        elif ids.is_pdu1(pgn):
                            msg = extended_message(aid, payload[off + 6:end], channel, t, True)
                            for h in self.handles.values():
                                h.inbox.append(msg)
                        off = end
                        continue
                n += self._route_rest(payload[off:], channel, t)
                break
            got = recv_sample(0.0)
        return n

    def _route_rest(self, payload: bytes, channel: str | None, t: float) -> int:
        """The part of a sample `_dispatch_samples` does not read itself, through the bus's own parser."""
        from bus.transports.zenoh_bus import unpack_frames

        msgs, bad = unpack_frames(payload, channel, t)
        stats = getattr(self.bus, "stats", None)
        if bad and isinstance(stats, dict):
            stats["rx_malformed"] = stats.get("rx_malformed", 0) + 1
        for msg in msgs:
            self._route(msg)
        return len(msgs)

    def _on_rudder(self, m: Any) -> None:
        raw = m.raw
        if raw is None or raw["instance"] != 0:
            return
        ap = self._ap_addr
        if ap is None or m.src != ap:
            ap = self.autopilot_address()
        if m.src != ap:
            if raw["angleOrder"] != _ORDER_NA:
                self.counters["orders_ignored"] += 1
            return
        self.answered = True
        a = raw["angleOrder"]
        if a == _ORDER_NA:
            self.counters["no_orders"] += 1
            return
        if a > _ORDER_MAX or raw["directionOrder"] == _DIRECTION_NA:
            self.counters["orders_invalid"] += 1
            return
        self.counters["orders"] += 1
        self._new_order = a * _ORDER_RES

    # ---- stepping -----------------------------------------------------------------------------------------
    def wait_answer(self, timeout: float) -> bool:
        """Poll until the autopilot's 127245 for this tick arrives or `timeout` (wall) s pass."""
        self.dispatch(0.0)
        if self.answered or timeout <= 0.0:
            return self.answered
        deadline = time.monotonic() + timeout
        while not self.answered:
            left = deadline - time.monotonic()
            if left <= 0:
                break
            self.dispatch(min(left, 0.05))
        return self.answered

    def advance(self) -> None:
        """Close tick k (count a missing answer) and step the plant to t_{k+1}."""
        if not self.answered:
            self.counters["missed_ticks"] += 1
        self.answered = False
        order = self._new_order
        self._new_order = None
        if order is not None:
            self.order = order
        plant = self.plant
        sp, rpm, stw = self.pending_speed, self.pending_rpm, self.pending_stw
        self.pending_speed = self.pending_rpm = self.pending_stw = None
        plant.step(order, rpm_order=rpm, speed_order=sp, stw_order=stw)
        for _ in range(self.substeps - 1):
            plant.step(None)
        self.k += 1
        self.sim_t = self.k * self.ts
        self.counters["ticks"] += 1
        if self.port is not None and self.k % 10 == 0:  # what the autopilot sends back (HTD, ALR, TXT)
            self.counters["sentences_in"] += len(self.port.read_lines())

    def lockstep_tick(self) -> bool:
        self.publish()
        ok = self.wait_answer(self.answer_timeout)
        self.advance()
        return ok

    def close(self) -> None:
        for h in self.handles.values():
            h.shutdown()

    def summary(self) -> dict[str, Any]:
        s = self.plant.state
        return {
            **self.counters,
            "sim_time": self.sim_t,
            "autopilot_address": self._ap_addr,
            "addresses": {k: n.address for k, n in self.nodes.items()},
            "state": {"heading": s.heading, "rot": s.rot, "stw": s.stw, "rudder": s.rudder, "lat": s.lat,
                      "lon": s.lon, "rpm": s.rpm},
        }


__all__ = ["PlantNode", "DEVICES", "AUTOPILOT_NAME", "EPOCH0", "Name"]
