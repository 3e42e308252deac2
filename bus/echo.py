"""`EchoWatch`: frames one bus handle has sent that another handle has not seen come back yet.

Two devices of one process on two handles of the same bus (the bridge panel and the plant's nodes, over
Zenoh or SocketCAN) are not ordered against each other by the bus. Before a lockstep tick's System Time
leaves, the panel's frames must be on the bus: the sending handle notes each frame it sends (`sent`), the
receiving handle ticks it off when it comes back (`seen`), and the tick waits while any is `pending`.
Frames are told apart by identifier and data; the same frame sent twice must come back twice.
"""

from __future__ import annotations

from collections import Counter

import can

__all__ = ["EchoWatch"]


class EchoWatch:
    """The frames sent on one handle and not yet seen on another (a multiset by identifier and data)."""

    __slots__ = ("_pending",)

    def __init__(self) -> None:
        self._pending: Counter[tuple[int, bytes]] = Counter()

    def sent(self, msg: can.Message) -> None:
        self._pending[(msg.arbitration_id, bytes(msg.data))] += 1

    def seen(self, msg: can.Message) -> None:
        pending = self._pending
        if pending:
            key = (msg.arbitration_id, bytes(msg.data))
            n = pending.get(key)
            if n:
                if n == 1:
                    del pending[key]
                else:
                    pending[key] = n - 1

    def __len__(self) -> int:
        """How many frames are still on their way back."""
        return sum(self._pending.values())

    def __bool__(self) -> bool:
        return bool(self._pending)

    def clear(self) -> None:
        """Give up waiting for the frames pending (a bus fault may have lost them)."""
        self._pending.clear()
