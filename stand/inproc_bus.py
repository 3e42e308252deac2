"""`InProcessBus`: a lean python-can bus for nodes that share one thread (the embedded stand).

python-can's `virtual` interface is made for threads: every `send` deep-copies the message for each
receiver and goes through a locked `queue.Queue`, and every `recv` through `BusABC.recv`'s filter and log
path. In the embedded stand all nodes run in one thread, one after the other, so this bus keeps a plain
deque per handle and hands the receivers one light copy of the frame (a new `can.Message` with its own
data, never the sender's object; receivers treat received frames as read-only, as every node here does).
It is a full `can.BusABC` (send, recv, filters, iteration, `shutdown`), so the nodes, the taps and
python-can's listeners work on it unchanged. Frames are not looped back to the sender (as on `virtual`
with `receive_own_messages=False`).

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
        self._memo: dict[int, bool] = {}  # arbitration id -> accepted (the filter is a pure function of it)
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
        aid = msg.arbitration_id
        copy: can.Message | None = None
        for p in self._peers:
            if p is not self:
                memo = p._memo
                ok = memo.get(aid)
                if ok is None:
                    ok = memo[aid] = p._accept is None or bool(p._accept(aid))
                if not ok:
                    p.filtered += 1
                    continue
                if copy is None:  # one copy of the sender's frame, shared by the receivers (read-only)
                    ts = msg.timestamp if self._clock is None else self._clock()
                    copy = can.Message(timestamp=ts, arbitration_id=aid, is_extended_id=msg.is_extended_id,
                                       data=bytes(msg.data), dlc=msg.dlc, channel=self._chan, check=False)
                p._queue.append(copy)
        self.frames_sent += 1

    def set_acceptance(self, accept: Any) -> None:
        """A hardware-style acceptance filter: `accept(arbitration_id) -> bool`, applied when a frame is
        sent, so a rejected frame never costs this receiver a copy (None: accept all)."""
        self._accept = accept
        self._memo.clear()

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
