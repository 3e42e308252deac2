"""`InProcessBus`: a lean python-can bus for nodes that share one thread (the embedded stand).

python-can's `virtual` interface is made for threads: every `send` deep-copies the message for each
receiver and goes through a locked `queue.Queue`, and every `recv` through `BusABC.recv`'s filter and log
path. In the embedded stand all nodes run in one thread, one after the other, so this bus keeps a plain
deque per handle and hands each receiver its own light copy of the frame (a new `can.Message` with its own
`bytearray`, never a shared mutable object). It is a full `can.BusABC` (send, recv, filters, iteration,
`shutdown`), so the nodes, the taps and python-can's listeners work on it unchanged. Frames are not
looped back to the sender (as on `virtual` with `receive_own_messages=False`).

Not thread-safe by design: use python-can's `virtual` (or a real transport) across threads.
"""

from __future__ import annotations

from collections import deque
from typing import Any

import can

_CHANNELS: dict[str, list[InProcessBus]] = {}


class InProcessBus(can.BusABC):
    def __init__(self, channel: str = "stand", clock: Any = None, **kwargs: Any) -> None:
        self._queue: deque[can.Message] = deque()
        self._accept: Any = None
        self.filtered = 0
        self._peers = _CHANNELS.setdefault(channel, [])
        self._peers.append(self)
        self._clock = clock
        self.frames_sent = 0
        super().__init__(channel=channel, **kwargs)
        self.channel_info = f"inproc:{channel}"
        self._chan = channel

    def send(self, msg: can.Message, timeout: float | None = None) -> None:
        self._check_closed()
        ts = msg.timestamp if self._clock is None else self._clock()
        data = bytes(msg.data)
        aid = msg.arbitration_id
        ext = msg.is_extended_id
        dlc = msg.dlc
        for p in self._peers:
            if p is not self:
                acc = p._accept
                if acc is not None and not acc(aid):
                    p.filtered += 1
                    continue
                p._queue.append(can.Message(timestamp=ts, arbitration_id=aid, is_extended_id=ext, data=data,
                                            dlc=dlc, channel=self._chan, check=False))
        self.frames_sent += 1

    def set_acceptance(self, accept: Any) -> None:
        """A hardware-style acceptance filter: `accept(arbitration_id) -> bool`, applied when a frame is
        sent, so a rejected frame never costs this receiver a copy (None: accept all)."""
        self._accept = accept

    def _check_closed(self) -> None:
        if self._is_shutdown:
            raise can.CanOperationError("bus is shut down")

    def recv(self, timeout: float | None = None) -> can.Message | None:
        q = self._queue
        if not self._filters:
            return q.popleft() if q else None
        while q:
            m = q.popleft()
            if self._matches_filters(m):
                return m
        return None

    def _recv_internal(self, timeout: float | None) -> tuple[can.Message | None, bool]:
        q = self._queue
        return (q.popleft() if q else None), False

    def pending(self) -> int:
        return len(self._queue)

    def shutdown(self) -> None:
        if self._is_shutdown:
            return
        super().shutdown()
        if self in self._peers:
            self._peers.remove(self)
        if not self._peers:
            _CHANNELS.pop(self._chan, None)
