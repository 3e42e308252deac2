"""A fault-injecting python-can bus wrapper: frame loss, delay, duplication and reordering.

`FaultyBus(inner, clock, seed)` wraps any python-can bus (virtual, socketcan, zenoh). With no fault set it
passes every call straight through. Faults apply to the frames this handle sends (`tx`), receives (`rx`) or
both. Delays are measured on the injected `clock` (simulated time in a lockstep run, so a lockstep run with
faults stays reproducible); delayed frames are released by the next `send`/`recv` call or by `pump()`,
which the stand calls once per tick. Random decisions come from a seeded `random.Random`.
"""

from __future__ import annotations

import heapq
import random
from collections.abc import Callable
from typing import Any

import can

FAULT_KINDS = ("loss", "delay", "duplicate", "reorder")


class FaultyBus(can.BusABC):
    """python-can bus wrapper that loses, delays, duplicates and reorders frames on demand."""

    def __init__(self, inner: can.BusABC, clock: Callable[[], float], seed: int = 0, **kwargs: Any) -> None:
        self.inner = inner
        self.clock = clock
        self.rng = random.Random(seed)
        self.loss = 0.0  # probability 0..1
        self.delay = 0.0  # seconds
        self.duplicate = 0.0  # probability 0..1
        self.reorder = 0.0  # probability 0..1
        self.direction = "both"  # tx | rx | both
        self.active = False
        self.counters = {"lost": 0, "delayed": 0, "duplicated": 0, "reordered": 0}
        self._seq = 0
        self._tx_delayed: list[tuple[float, int, can.Message]] = []
        self._rx_delayed: list[tuple[float, int, can.Message]] = []
        self._tx_held: can.Message | None = None
        self._rx_held: can.Message | None = None
        self._rx_ready: list[can.Message] = []
        sf = getattr(inner, "send_frame", None)
        #: the inner bus's `send_frame(aid, data) -> bool`, if it has one (`send_frame` passes through to it)
        self._inner_send_frame: Callable[[int, bytes], bool] | None = sf if callable(sf) else None
        super().__init__(channel=getattr(inner, "channel_info", "faulty"), **kwargs)
        self.channel_info = f"faulty({getattr(inner, 'channel_info', '?')})"

    # ---- configuration ----------------------------------------------------------------------------
    def set_fault(self, kind: str, value: float, direction: str | None = None) -> None:
        if kind not in FAULT_KINDS:
            raise ValueError(f"unknown bus fault {kind!r} (one of {', '.join(FAULT_KINDS)})")
        value = float(value)
        if kind == "delay":
            if not value >= 0.0:
                raise ValueError(f"delay must be >= 0 s, got {value}")
        elif not 0.0 <= value <= 1.0:
            raise ValueError(f"{kind} must be a fraction 0..1, got {value}")
        if direction is not None:
            if direction not in ("tx", "rx", "both"):
                raise ValueError(f"direction must be tx, rx or both, got {direction!r}")
            self.direction = direction
        setattr(self, kind, value)
        self.active = bool(self.loss or self.delay or self.duplicate or self.reorder)

    def clear(self, kind: str | None = None) -> None:
        for k in FAULT_KINDS if kind is None else (kind,):
            self.set_fault(k, 0.0)
        self.pump()
        # release anything still held for reordering
        if self._tx_held is not None:
            self.inner.send(self._tx_held)
            self._tx_held = None
        if self._rx_held is not None:
            self._rx_ready.append(self._rx_held)
            self._rx_held = None

    # ---- fault pipeline -----------------------------------------------------------------------------
    def _apply(self, msg: can.Message, delayed: list[tuple[float, int, can.Message]],
               rx: bool) -> list[can.Message]:
        """Frames to pass on now for one frame entering the faulty section."""
        rng = self.rng
        if self.loss and rng.random() < self.loss:
            self.counters["lost"] += 1
            return []
        out = [msg]
        if self.duplicate and rng.random() < self.duplicate:
            self.counters["duplicated"] += 1
            out.append(_copy(msg))
        if self.delay:
            due = self.clock() + self.delay
            for m in out:
                self._seq += 1
                heapq.heappush(delayed, (due, self._seq, m))
                self.counters["delayed"] += 1
            return []
        if self.reorder:
            held_attr = "_rx_held" if rx else "_tx_held"
            held = getattr(self, held_attr)
            if held is not None:
                setattr(self, held_attr, None)
                out.append(held)  # the held frame goes out after the newer one
            elif rng.random() < self.reorder:
                setattr(self, held_attr, out.pop(0))
                self.counters["reordered"] += 1
        return out

    def pump(self) -> None:
        """Release delayed frames that are due (call once per tick)."""
        now = self.clock()
        while self._tx_delayed and self._tx_delayed[0][0] <= now:
            self.inner.send(heapq.heappop(self._tx_delayed)[2])
        while self._rx_delayed and self._rx_delayed[0][0] <= now:
            self._rx_ready.append(heapq.heappop(self._rx_delayed)[2])

    # ---- python-can API -----------------------------------------------------------------------------
    def send(self, msg: can.Message, timeout: float | None = None) -> None:
        if not self.active or self.direction == "rx":
            if self._tx_delayed:
                self.pump()
            self.inner.send(msg, timeout)
            return
        self.pump()
        for m in self._apply(msg, self._tx_delayed, rx=False):
            self.inner.send(m, timeout)

    def send_frame(self, arbitration_id: int, data: bytes) -> bool:
        """An extended data frame by its parts (`bus.observed.ObservedBus.send_frame`), passed through to the
        inner bus's `send_frame` while no fault acts on what this handle sends (`send`'s pass-through: no
        random number is drawn for it either way); False (nothing sent): send a Message with `send`."""
        sf = self._inner_send_frame
        if sf is None or (self.active and self.direction != "rx"):
            return False
        if self._tx_delayed:
            self.pump()
        return sf(arbitration_id, data)

    def recv(self, timeout: float | None = None) -> can.Message | None:
        if not self.active and not self._rx_ready and not self._rx_delayed and not self._filters:
            return self.inner.recv(timeout)  # pass-through: no extra layer on the per-tick path
        return super().recv(timeout)

    def _recv_internal(self, timeout: float | None) -> tuple[can.Message | None, bool]:
        if self._rx_delayed:
            self.pump()
        if self._rx_ready:
            return self._rx_ready.pop(0), False
        while True:
            msg = self.inner.recv(timeout)
            if msg is None:
                return None, False
            if not self.active or self.direction == "tx":
                return msg, False
            out = self._apply(msg, self._rx_delayed, rx=True)
            if out:
                self._rx_ready.extend(out[1:])
                return out[0], False
            if self._rx_ready:
                return self._rx_ready.pop(0), False
            timeout = 0.0  # this frame went into the fault section: look for another without waiting

    def shutdown(self) -> None:
        super().shutdown()
        self.inner.shutdown()


def _copy(msg: can.Message) -> can.Message:
    return can.Message(
        timestamp=msg.timestamp,
        arbitration_id=msg.arbitration_id,
        is_extended_id=msg.is_extended_id,
        data=bytes(msg.data),
        dlc=msg.dlc,
        channel=msg.channel,
    )
