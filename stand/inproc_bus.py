"""`InProcessBus`: a lean python-can bus for nodes that share one thread (the embedded stand).

python-can's `virtual` interface is made for threads: every `send` deep-copies the message for each
receiver and goes through a locked `queue.Queue`, and every `recv` through `BusABC.recv`'s filter and log
path. In the embedded stand all nodes run in one thread, one after the other, so this bus keeps a plain
deque per handle: its receive queue holds each frame packed as a tuple (`Entry`: arrival time, identifier,
extended or not, dlc, its own bytes), never the sender's `can.Message`. `recv` makes the received
`can.Message` from it (`message_of`: a new Message with its own data, as a receiver is given it); a
receiver that takes frames packed reads them without any Message (`take_packed`: the C node's batch, the
`bus.packed_frames` layout). A sender that has no Message sends by parts (`send_frame(arbitration_id,
data)`: the nodes' frames when nothing above this bus needs the Message). It is a full `can.BusABC` (send,
recv, filters, iteration, `shutdown`), so the nodes, the taps and python-can's listeners work on it
unchanged. Frames are not looped back to the sender (as on `virtual` with `receive_own_messages=False`).

Not thread-safe by design: use python-can's `virtual` (or a real transport) across threads.
"""

from __future__ import annotations

from collections import deque
from typing import Any

import can

from bus.packed_frames import CAN_EFF_FLAG, HEADER

_CHANNELS: dict[str, list[InProcessBus]] = {}
_new_message = object.__new__
_pack_header = HEADER.pack

#: a received frame in a handle's queue: (arrival time, arbitration id, is_extended_id, dlc, data)
Entry = tuple[float, int, bool, int, bytes]


_SLOTS = {"arbitration_id", "bitrate_switch", "channel", "data", "dlc", "error_state_indicator",
          "is_error_frame", "is_extended_id", "is_fd", "is_remote_frame", "is_rx", "timestamp"}
#: this python-can's Message has the slots `light_copy` sets (else: another python-can, its constructor)
_KNOWN_SLOTS = set(getattr(can.Message, "__slots__", ())) - {"__weakref__"} == _SLOTS


def light_copy(msg: can.Message, timestamp: float, channel: Any) -> can.Message:
    """A received copy of a frame: a new `can.Message` with its own data, every slot set as
    `can.Message(timestamp=, arbitration_id=, is_extended_id=, data=, dlc=, channel=, check=False)` sets
    it, without that constructor's argument handling (a quarter of its cost; this is the hottest
    allocation of the embedded stand, one per frame)."""
    if not _KNOWN_SLOTS:  # pragma: no cover - another python-can's Message: use its constructor
        return can.Message(timestamp=timestamp, arbitration_id=msg.arbitration_id,
                           is_extended_id=msg.is_extended_id, data=bytes(msg.data), dlc=msg.dlc,
                           channel=channel, check=False)
    c: can.Message = _new_message(can.Message)
    c.timestamp = timestamp
    c.arbitration_id = msg.arbitration_id
    c.is_extended_id = msg.is_extended_id
    c.is_remote_frame = False
    c.is_error_frame = False
    c.channel = channel
    c.dlc = msg.dlc
    c.data = bytearray(msg.data)
    c.is_fd = False
    c.is_rx = True
    c.bitrate_switch = False
    c.error_state_indicator = False
    return c


def message_of(entry: Entry, channel: Any) -> can.Message:
    """The received `can.Message` of a queued frame: what `light_copy` made of the sender's Message at
    send time (every slot alike), made when the receiver reads it."""
    t, aid, ext, dlc, data = entry
    if not _KNOWN_SLOTS:  # pragma: no cover - another python-can's Message: use its constructor
        return can.Message(timestamp=t, arbitration_id=aid, is_extended_id=ext, data=data, dlc=dlc,
                           channel=channel, check=False)
    c: can.Message = _new_message(can.Message)
    c.timestamp = t
    c.arbitration_id = aid
    c.is_extended_id = ext
    c.is_remote_frame = False
    c.is_error_frame = False
    c.channel = channel
    c.dlc = dlc
    c.data = bytearray(data)
    c.is_fd = False
    c.is_rx = True
    c.bitrate_switch = False
    c.error_state_indicator = False
    return c


class InProcessBus(can.BusABC):
    def __init__(self, channel: str = "stand", clock: Any = None, **kwargs: Any) -> None:
        self._queue: deque[Entry] = deque()
        self._accept: Any = None
        # arbitration id -> (the receivers that accept it, those that filter it out); the filters are pure
        # functions of the id, so the route is computed once per id (cleared when a filter or a peer changes)
        self._routes: dict[int, tuple[tuple[deque[Entry], ...], tuple[InProcessBus, ...]]] = {}
        self.filtered = 0
        self._peers = _CHANNELS.setdefault(channel, [])
        self._peers.append(self)
        self._clock = clock
        self.frames_sent = 0
        self.frames_by_parts = 0  #: of `frames_sent`, those sent by their parts (`send_frame`)
        super().__init__(channel=channel, **kwargs)
        self.channel_info = f"inproc:{channel}"
        self._chan = channel
        self._changed()

    def _changed(self) -> None:
        for p in self._peers:
            p._routes.clear()

    def _route(self, aid: int) -> tuple[tuple[deque[Entry], ...], tuple[InProcessBus, ...]]:
        to: list[deque[Entry]] = []
        rejected: list[InProcessBus] = []
        for p in self._peers:
            if p is not self:
                if p._accept is None or bool(p._accept(aid)):
                    to.append(p._queue)
                else:
                    rejected.append(p)
        route = self._routes[aid] = (tuple(to), tuple(rejected))
        return route

    def send(self, msg: can.Message, timeout: float | None = None) -> None:
        if self._is_shutdown:
            raise can.CanOperationError("bus is shut down")
        aid = msg.arbitration_id
        route = self._routes.get(aid)
        if route is None:
            route = self._route(aid)
        queues, rejected = route
        for p in rejected:
            p.filtered += 1
        if queues:  # one packed copy of the sender's frame, shared by the receivers (read-only)
            entry: Entry = (msg.timestamp if self._clock is None else self._clock(), aid, msg.is_extended_id,
                            msg.dlc, bytes(msg.data))
            for q in queues:
                q.append(entry)
        self.frames_sent += 1

    def send_frame(self, arbitration_id: int, data: bytes) -> bool:
        """An extended data frame by its parts (no `can.Message`): what `send` does with
        `can.Message(arbitration_id=, is_extended_id=True, data=)`, its arrival time the bus's clock; True
        (sent), or False without a clock (the sender's Message has the time: `send` it)."""
        clock = self._clock
        if clock is None:
            return False
        if self._is_shutdown:
            raise can.CanOperationError("bus is shut down")
        route = self._routes.get(arbitration_id)
        if route is None:
            route = self._route(arbitration_id)
        queues, rejected = route
        for p in rejected:
            p.filtered += 1
        if queues:
            entry: Entry = (clock(), arbitration_id, True, len(data), bytes(data))
            for q in queues:
                q.append(entry)
        self.frames_sent += 1
        self.frames_by_parts += 1
        return True

    def set_acceptance(self, accept: Any) -> None:
        """A hardware-style acceptance filter: `accept(arbitration_id) -> bool`, applied when a frame is
        sent, so a rejected frame never costs this receiver a copy (None: accept all)."""
        self._accept = accept
        self._changed()

    def _check_closed(self) -> None:
        if self._is_shutdown:
            raise can.CanOperationError("bus is shut down")

    def recv(self, timeout: float | None = None) -> can.Message | None:
        q = self._queue
        chan = self._chan
        if not self._filters:
            return message_of(q.popleft(), chan) if q else None
        while q:
            m = message_of(q.popleft(), chan)
            if self._matches_filters(m):
                return m
        return None

    def _recv_internal(self, timeout: float | None) -> tuple[can.Message | None, bool]:
        q = self._queue
        return (message_of(q.popleft(), self._chan) if q else None), False

    def take_packed(self) -> tuple[bytes, int]:
        """Every frame waiting, taken off the queue packed back to back (`bus.packed_frames`' layout), and
        how many: the extended data frames (an 11-bit frame is dropped, as the C node's driver drops it);
        no `can.Message` is made. python-can's receive filters are not applied (a reader with filters
        reads with `recv`)."""
        q = self._queue
        parts: list[bytes] = []
        head = _pack_header
        while q:
            _t, aid, ext, _dlc, data = q.popleft()
            if ext:
                parts.append(head(aid | CAN_EFF_FLAG, len(data), 0))
                parts.append(data)
        return b"".join(parts), len(parts) // 2

    def pending(self) -> int:
        return len(self._queue)

    def shutdown(self) -> None:
        if self._is_shutdown:
            return
        super().shutdown()
        if self in self._peers:
            self._peers.remove(self)
            self._changed()
        if not self._peers:
            _CHANNELS.pop(self._chan, None)
