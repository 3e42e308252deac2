"""`ObservedBus`: one python-can bus wrapper that shows the frames going through it to observers.

Every frame it sends goes to the inner bus, then to each `on_send` observer; every frame it receives comes
from the inner bus (or, for a handle that shares the inner bus with other handles, from its own `inbox`,
which a dispatcher reading the inner bus fills) and goes to each `on_recv` observer before the caller gets
it. Observers are plain callables `f(msg)` kept in lists, so they can be added after the bus is built. What
the stand and the plant use it for:

* the run folder's candump tap (`on_send`, and `on_recv` on the plant's handle with an autopilot process),
  under the fault-injecting `stand.faultbus.FaultyBus` so that the tap sees what the wire sees;
* the lockstep echo wait (`bus.echo.EchoWatch`): the panel's handle notes each frame it sends, the plant's
  ticks it off when it comes back;
* the plant's dispatcher: one handle per NMEA 2000 device on one shared bus (`shared=True`).

A frame nobody observes as a Message may leave without a `can.Message` (`send_frame`: its identifier and data,
when the inner bus has a `send_frame`, as `ZenohBus` and the stand's `InProcessBus` do): the nodes' frames
over Zenoh, with no tap on the handle. Observers of a frame's parts (`on_send_frame`, `f(arbitration_id,
data)`: the stand's candump tap) see every frame sent either way, so they do not hold a frame to the
Message path.

Sends are not filtered or changed; receive filters set on this handle are not applied (the inner bus has
its own). `shutdown()` shuts the inner bus down only when `owns_inner` (a handle that wraps a bus shared
with others leaves it open).
"""

from __future__ import annotations

from collections import deque
from collections.abc import Callable, Iterable

import can

__all__ = ["FrameObserver", "Observer", "ObservedBus"]

Observer = Callable[[can.Message], object]
#: an observer of a sent frame's parts: `f(arbitration_id, data)`
FrameObserver = Callable[[int, bytes | bytearray], object]


class ObservedBus(can.BusABC):
    """python-can bus over `inner` that shows every frame sent and received to its observers."""

    def __init__(self, inner: can.BusABC, *, on_send: Iterable[Observer] = (),
                 on_recv: Iterable[Observer] = (), shared: bool = False, owns_inner: bool = False,
                 name: str | None = None, on_send_frame: Iterable[FrameObserver] = ()) -> None:
        self.inner = inner
        self.on_send: list[Observer] = list(on_send)
        #: observers of every frame sent (by `send` or `send_frame`), given its identifier and data
        self.on_send_frame: list[FrameObserver] = list(on_send_frame)
        self.on_recv: list[Observer] = list(on_recv)
        self.shared = shared
        #: with `shared`: the frames a dispatcher has read off the inner bus for this handle
        self.inbox: deque[can.Message] = deque()
        self.owns_inner = owns_inner
        sf = getattr(inner, "send_frame", None)
        #: the inner bus's `send_frame` (an extended data frame by its parts, no `can.Message`), if it has one
        self._inner_send_frame: Callable[[int, bytes], bool] | None = sf if callable(sf) else None
        inner_info = getattr(inner, "channel_info", "?")
        super().__init__(channel=inner_info)
        self.channel_info = f"{name}({inner_info})" if name else inner_info

    def send(self, msg: can.Message, timeout: float | None = None) -> None:
        self.inner.send(msg, timeout)
        for observe in self.on_send:
            observe(msg)
        if self.on_send_frame:
            aid, data = msg.arbitration_id, msg.data
            for observe_frame in self.on_send_frame:
                observe_frame(aid, data)

    def send_frame(self, arbitration_id: int, data: bytes) -> bool:
        """An extended data frame sent by its parts, without a `can.Message`, when no `on_send` observer
        would see it and the inner bus takes frames so (`ZenohBus.send_frame`, `InProcessBus.send_frame`),
        shown to the `on_send_frame` observers; False (nothing sent): send a Message with `send`."""
        sf = self._inner_send_frame
        if sf is None or self.on_send:
            return False
        if not sf(arbitration_id, data):
            return False
        for observe_frame in self.on_send_frame:
            observe_frame(arbitration_id, data)
        return True

    def recv(self, timeout: float | None = None) -> can.Message | None:
        if self.shared:
            inbox = self.inbox
            msg = inbox.popleft() if inbox else None
        else:
            msg = self.inner.recv(timeout)
        if msg is not None:
            for observe in self.on_recv:
                observe(msg)
        return msg

    def _recv_internal(self, timeout: float | None) -> tuple[can.Message | None, bool]:
        return self.recv(timeout), True

    def shutdown(self) -> None:
        super().shutdown()
        if self.owns_inner:
            self.inner.shutdown()
