"""`N2kNode`: one NMEA 2000 device on a python-can bus.

It claims its address (ISO 11783-5, 250 ms wait, contention by NAME), answers ISO requests (59904) for the
address claim 60928, the product information 126996 and the PGN list 126464 (a NAK 59392 for an addressed
request of anything else), sends the heartbeat 126993, splits and joins fast packets, and hands the data
messages to the caller from `poll()`.

Time comes only from the injected `clock` callable (seconds, monotonic): lockstep runs pass simulated time
and get deterministic claims, heartbeats and fast-packet timeouts. The node never reads the wall clock.

Sending before the claim has completed (250 ms of `clock` time after `start()`), or while the node cannot
claim, is refused: `send` returns False and counts `tx_blocked` (ISO 11783-5 forbids other traffic then).
"""

from __future__ import annotations

import logging
import time
from collections import deque
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass
from typing import Protocol

import can

from bus.can_message import extended_message
from bus.n2k import ids, pgns, units
from bus.n2k.claim import CLAIM_WAIT, CLAIMING, AddressClaimer, Name
from bus.n2k.fastpacket import FastPacketSender, Reassembler

__all__ = ["FrameListener", "N2kMessage", "ProductInfo", "N2kNode", "tx_message"]

log = logging.getLogger(__name__)

PGN_ISO_ACK = 59392
PGN_ISO_REQUEST = 59904
PGN_ADDRESS_CLAIM = 60928
PGN_HEARTBEAT = 126993
PGN_PRODUCT_INFO = 126996
PGN_PGN_LIST = 126464
_NETWORK_PGNS = frozenset({PGN_ISO_ACK, PGN_ISO_REQUEST, PGN_ADDRESS_CLAIM})
_MAX_FRAMES_PER_POLL = 4096


def tx_message(aid: int, data: bytes, channel: str | None, timestamp: float) -> can.Message:
    """The `can.Message` of a frame a node sends: what ``can.Message(arbitration_id=aid, is_extended_id=True,
    data=data, channel=channel, timestamp=timestamp, is_rx=False)`` makes, every slot set directly (the
    constructor's keyword handling is most of its cost, and a stand tick sends about ten frames:
    `bus.can_message`; `tests/bus/test_claim_node.py` checks the two are equal slot for slot)."""
    return extended_message(aid, data, channel, timestamp, False)


class FrameListener(Protocol):
    """What `N2kNode.listeners` holds: a python-can `Listener`, or anything with its `on_message_received`
    (`bus.busload.LoadMeter`): shown every frame the node receives and sends."""

    def on_message_received(self, msg: can.Message) -> None: ...


@dataclass(frozen=True, slots=True)
class N2kMessage:
    """A received message: PGN, addresses, priority, payload, raw fields (None if the PGN has no layout)."""

    pgn: int
    src: int
    dst: int
    prio: int
    payload: bytes
    raw: dict[str, int] | None
    timestamp: float  #: on the node's clock, when the last frame arrived

    def si(self) -> dict[str, float | int | str | None]:
        """The fields in SI units (`bus.n2k.units.to_si`); empty for a PGN without layout."""
        if self.raw is None:
            return {}
        d = pgns.PGNS[self.pgn]
        out: dict[str, float | int | str | None] = dict(units.raw_to_si(self.pgn, self.raw))
        out.update(d.decode_text(self.payload))
        return out


@dataclass(frozen=True, slots=True)
class ProductInfo:
    model_id: str = "steering-stand"
    software_version: str = "0.1.0"
    model_version: str = ""
    serial_code: str = ""
    product_code: int = 0
    nmea2000_version: int = 2100  #: 2.100
    certification_level: int = 255  #: not certified: not available
    load_equivalency: int = 1  #: x 50 mA

    def fields(self) -> dict[str, int | str]:
        return {
            "nmea2000Version": self.nmea2000_version,
            "productCode": self.product_code,
            "modelId": self.model_id,
            "softwareVersionCode": self.software_version,
            "modelVersion": self.model_version,
            "modelSerialCode": self.serial_code,
            "certificationLevel": self.certification_level,
            "loadEquivalency": self.load_equivalency,
        }


class N2kNode:
    """One NMEA 2000 node on `can_bus` with `name`, claiming `preferred_address`."""

    def __init__(
        self,
        can_bus: can.BusABC,
        name: Name,
        preferred_address: int,
        *,
        product_info: ProductInfo | None = None,
        clock: Callable[[], float] = time.monotonic,
        heartbeat_interval: float | None = 60.0,
        claim_wait: float = CLAIM_WAIT,
        fast_packet_timeout: float = 0.75,
        promiscuous: bool = False,
        listeners: Iterable[FrameListener] = (),
        channel: str | None = None,
    ) -> None:
        self.bus = can_bus
        sf = getattr(can_bus, "send_frame", None)
        #: the bus's `send_frame(aid, data) -> bool` (`bus.observed.ObservedBus`, `ZenohBus`): a frame sent
        #: without a `can.Message` when no listener of this node looks at it
        self._send_frame_raw: Callable[[int, bytes], bool] | None = sf if callable(sf) else None
        self.name = name
        self.product_info = product_info if product_info is not None else ProductInfo()
        self.clock = clock
        self.heartbeat_interval = heartbeat_interval
        self.promiscuous = promiscuous
        self.listeners: list[FrameListener] = list(listeners)
        self.channel = channel
        #: ISO requests for other PGNs: pgn -> handler(src, dst) that answers and returns True (a chart
        #: plotter's 129285); requests for a PGN without one are NAKed when addressed to us
        self.request_handlers: dict[int, Callable[[int, int], bool]] = {}
        self.claimer = AddressClaimer(name, preferred_address, claim_wait)
        self.reassembler = Reassembler(fast_packet_timeout)
        self._fp = FastPacketSender()
        self._hb_seq = 0
        self._t_heartbeat: float | None = None
        self._started = False
        self._t_ticked: float | None = None  # clock value of the last `_tick` with nothing left to do
        self._ids: dict[tuple[int, int, int, int], int] = {}  # (prio, pgn, src, dst) -> checked identifier
        self._tx_pgns: set[int] = {PGN_ADDRESS_CLAIM, PGN_ISO_ACK, PGN_PRODUCT_INFO, PGN_PGN_LIST}
        if heartbeat_interval:
            self._tx_pgns.add(PGN_HEARTBEAT)
        self._counters: dict[str, int] = {
            "rx_frames": 0,
            "rx_messages": 0,
            "tx_frames": 0,
            "tx_messages": 0,
            "tx_blocked": 0,
            "tx_errors": 0,
            "not_for_us": 0,
            "decode_errors": 0,
            "non_n2k_frames": 0,
            "own_frames": 0,
            "requests_answered": 0,
            "naks_sent": 0,
            "acks_received": 0,
            "heartbeats_sent": 0,
        }

    # --- state ----------------------------------------------------------------------------------------

    @property
    def address(self) -> int:
        return self.claimer.address

    @property
    def claimed(self) -> bool:
        return self.claimer.claimed

    @property
    def counters(self) -> dict[str, int]:
        out = dict(self._counters)
        out.update({f"fp_{k}": v for k, v in self.reassembler.counters.items()})
        out.update(self.claimer.counters)
        return out

    @property
    def address_table(self) -> dict[int, Name]:
        """Address -> NAME of every other node whose claim this node has seen."""
        return {a: Name.from_int(v) for a, v in self.claimer.table.items()}

    def name_of(self, src: int) -> Name | None:
        if src == self.address:
            return self.name
        v = self.claimer.table.get(src)
        return None if v is None else Name.from_int(v)

    def address_of(self, name: Name | int) -> int | None:
        """The address a NAME has claimed (None if unseen)."""
        value = name.value if isinstance(name, Name) else name
        if value == self.name.value:
            return self.address
        for a, v in self.claimer.table.items():
            if v == value:
                return a
        return None

    # --- sending ----------------------------------------------------------------------------------------

    def start(self) -> None:
        """Send the address claim; the node may send data `claim_wait` seconds later."""
        self._started = True
        for src, data in self.claimer.start(self.clock()):
            self._send_frame(6, PGN_ADDRESS_CLAIM, src, ids.GLOBAL, data)

    def _send_frame(self, prio: int, pgn: int, src: int, dst: int, data: bytes) -> bool:
        key = (prio, pgn, src, dst)
        aid = self._ids.get(key)
        if aid is None:
            aid = self._ids[key] = ids.compose(prio, pgn, src, dst)  # checked once, then cached
        sf = self._send_frame_raw
        if sf is not None and not self.listeners:
            # nobody here looks at the frame: its identifier and data straight to the bus (Zenoh: packed into
            # the sample), no `can.Message` (False: the bus has an observer or cannot; the Message path)
            try:
                sent = sf(aid, data)
            except can.CanError as exc:
                self._counters["tx_errors"] += 1
                log.warning("CAN send failed for PGN %d: %s", pgn, exc)
                return False
            if sent:
                self._counters["tx_frames"] += 1
                return True
        msg = tx_message(aid, data, self.channel, self.clock())
        try:
            self.bus.send(msg)
        except can.CanError as exc:
            self._counters["tx_errors"] += 1
            log.warning("CAN send failed for PGN %d: %s", pgn, exc)
            return False
        self._counters["tx_frames"] += 1
        for listener in self.listeners:
            listener.on_message_received(msg)
        return True

    def _send_payload(self, pgn: int, payload: bytes, dst: int, prio: int, src: int | None = None) -> bool:
        src = self.address if src is None else src
        if pgn in pgns.FAST_PACKET_PGNS:
            ok = all(self._send_frame(prio, pgn, src, dst, f) for f in self._fp.frames(pgn, payload))
        else:
            if len(payload) > 8:
                raise ValueError(f"PGN {pgn} is a single frame; payload of {len(payload)} bytes")
            ok = self._send_frame(prio, pgn, src, dst, payload)
        if ok:
            self._counters["tx_messages"] += 1
        return ok

    def send_payload(self, pgn: int, payload: bytes, dst: int = ids.GLOBAL, prio: int | None = None) -> bool:
        """Send an encoded payload (fast packet if the PGN is one); False if not claimed or the bus failed."""
        self._tick()
        if not self.claimed:
            self._counters["tx_blocked"] += 1
            return False
        if prio is None:
            d = pgns.PGNS.get(pgn)
            prio = d.priority if d is not None else 6
        self._tx_pgns.add(pgn)
        return self._send_payload(pgn, payload, dst, prio)

    def send(
        self, pgn: int, raw_fields: Mapping[str, int | str], dst: int = ids.GLOBAL, prio: int | None = None
    ) -> bool:
        """Encode raw field integers (`bus.n2k.pgns.encode_raw`) and send; EncodeError for bad values."""
        return self.send_payload(pgn, pgns.encode_raw(pgn, raw_fields), dst, prio)

    def send_si(
        self, pgn: int, values: Mapping[str, object], dst: int = ids.GLOBAL, prio: int | None = None
    ) -> bool:
        """`send` with SI values (`bus.n2k.units.from_si`: None n/a, NaN error, out of range EncodeError)."""
        return self.send(pgn, units.from_si(pgn, values), dst, prio)

    def request(self, pgn: int, dst: int = ids.GLOBAL) -> bool:
        """Send an ISO request (59904) for `pgn`."""
        return self.send(PGN_ISO_REQUEST, {"pgn": pgn}, dst=dst, prio=6)

    # --- receiving --------------------------------------------------------------------------------------

    def poll(self, timeout: float = 0.0) -> list[N2kMessage]:
        """Read every frame waiting (blocking up to `timeout` s for the first); network management is
        handled here; returns the data messages (fast packets reassembled) for this node."""
        out: list[N2kMessage] = []
        self._tick()
        msg = self.bus.recv(timeout)
        n = 0
        while msg is not None:
            self.on_frame(msg, out)
            n += 1
            if n >= _MAX_FRAMES_PER_POLL:
                break
            msg = self.bus.recv(0.0)
        self._tick()
        return out

    def feed(self, frames: deque[can.Message]) -> list[N2kMessage]:
        """`poll()` for frames read elsewhere (a dispatcher sharing one bus handle between nodes): takes every
        frame out of `frames`, in order, with the same timers before and after."""
        out: list[N2kMessage] = []
        self._tick()
        on_frame = self.on_frame
        while frames:
            on_frame(frames.popleft(), out)
        self._tick()
        return out

    def on_frame(self, msg: can.Message, out: list[N2kMessage]) -> None:
        """Handle one received frame; append a data message to `out` when one completes."""
        if not msg.is_extended_id or msg.is_remote_frame or msg.is_error_frame or msg.is_fd:
            self._counters["non_n2k_frames"] += 1
            return
        self._counters["rx_frames"] += 1
        for listener in self.listeners:
            listener.on_message_received(msg)
        prio, pgn, src, dst = ids.split_plain(msg.arbitration_id)
        data = bytes(msg.data)
        now = self.clock()
        if pgn == PGN_ADDRESS_CLAIM:
            if len(data) >= 8:
                self._on_claim(src, int.from_bytes(data[:8], "little"), now)
            else:
                self._counters["decode_errors"] += 1
            return
        if src == self.address and self.claimer.state != "idle":
            self._counters["own_frames"] += 1  # our own frames echoed (receive_own_messages)
            return
        if dst != ids.GLOBAL and dst != self.address and not self.promiscuous:
            self._counters["not_for_us"] += 1
            return
        if pgn in pgns.FAST_PACKET_PGNS:
            payload = self.reassembler.push(src, pgn, data, now)
            if payload is None:
                return
        else:
            payload = data
        if pgn == PGN_ISO_REQUEST:
            if len(payload) >= 3:
                self._on_request(src, dst, int.from_bytes(payload[:3], "little"))
            else:
                self._counters["decode_errors"] += 1
            return
        if pgn == PGN_ISO_ACK:
            self._counters["acks_received"] += 1
            return
        raw: dict[str, int] | None = None
        d = pgns.PGNS.get(pgn)
        if d is not None:
            try:
                raw = d.decode(payload)
            except pgns.DecodeError:
                self._counters["decode_errors"] += 1
                return
        self._counters["rx_messages"] += 1
        out.append(N2kMessage(pgn, src, dst, prio, payload, raw, now))

    def _on_claim(self, src: int, name_value: int, now: float) -> None:
        before = self.claimer.address
        for a, data in self.claimer.on_claim(src, name_value, now):
            self._send_frame(6, PGN_ADDRESS_CLAIM, a, ids.GLOBAL, data)
        if self.claimer.address != before:
            log.info(
                "%s: lost address %d to NAME 0x%016X, now %d",
                self.name,
                before,
                name_value,
                self.claimer.address,
            )

    def _on_request(self, src: int, dst: int, requested: int) -> None:
        if requested == PGN_ADDRESS_CLAIM:
            for a, data in self.claimer.on_request():
                self._send_frame(6, PGN_ADDRESS_CLAIM, a, ids.GLOBAL, data)
            self._counters["requests_answered"] += 1
            return
        if not self.claimed:
            return
        if requested == PGN_PRODUCT_INFO:
            self._send_payload(
                PGN_PRODUCT_INFO, pgns.encode_raw(PGN_PRODUCT_INFO, self.product_info.fields()), ids.GLOBAL, 6
            )
            self._counters["requests_answered"] += 1
        elif requested == PGN_PGN_LIST:
            tx = sorted(self._tx_pgns)[:74]  # (223 - 1) / 3
            payload = bytes((0,)) + b"".join(p.to_bytes(3, "little") for p in tx)
            self._send_payload(PGN_PGN_LIST, payload, ids.GLOBAL, 6)
            self._counters["requests_answered"] += 1
        elif requested in self.request_handlers:
            if self.request_handlers[requested](src, dst):
                self._counters["requests_answered"] += 1
        elif dst == self.address and src <= ids.MAX_ADDRESS:
            nak = pgns.encode_raw(PGN_ISO_ACK, {"control": 1, "groupFunction": 255, "pgn": requested})
            self._send_payload(PGN_ISO_ACK, nak, src, 6)
            self._counters["naks_sent"] += 1

    # --- timers -----------------------------------------------------------------------------------------

    def _tick(self) -> None:
        if not self._started:
            return
        now = self.clock()
        if now == self._t_ticked and self.claimer.state != CLAIMING:
            return  # the clock has not moved since a tick that left nothing due
        if self.claimer.tick(now):
            log.debug("%s claimed address %d", self.name, self.address)
            if self.heartbeat_interval:
                self._t_heartbeat = now  # first heartbeat right after the claim
        if (
            self.claimed
            and self.heartbeat_interval
            and self._t_heartbeat is not None
            and now >= self._t_heartbeat
        ):
            self._send_heartbeat()
            self._t_heartbeat = self._t_heartbeat + self.heartbeat_interval
            if self._t_heartbeat <= now:  # the clock jumped: do not send a burst
                self._t_heartbeat = now + self.heartbeat_interval
        self.reassembler.expire(now)
        self._t_ticked = now

    def _send_heartbeat(self) -> None:
        assert self.heartbeat_interval is not None
        interval_ms = min(int(round(self.heartbeat_interval * 1000)), pgns.U16_MAX)
        payload = pgns.encode_raw(
            PGN_HEARTBEAT,
            {
                "dataTransmitOffset": interval_ms,
                "sequenceCounter": self._hb_seq,
                "controller1State": 0,
                "controller2State": 0,
                "equipmentStatus": 0,
            },
        )
        self._hb_seq = (self._hb_seq + 1) % 253
        if self._send_payload(PGN_HEARTBEAT, payload, ids.GLOBAL, 7):
            self._counters["heartbeats_sent"] += 1
