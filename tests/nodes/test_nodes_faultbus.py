"""The fault-injecting bus wrapper and the in-process bus, on their own."""

from __future__ import annotations

import can
import pytest

from stand.faultbus import FaultyBus
from stand.inproc_bus import InProcessBus


class Clock:
    t = 0.0

    def __call__(self) -> float:
        return self.t


def pair(name: str, **kw):
    clock = Clock()
    a = FaultyBus(InProcessBus(name), clock, seed=1)
    b = InProcessBus(name)
    return clock, a, b


def frame(i: int) -> can.Message:
    return can.Message(arbitration_id=0x09F11200 | (i & 0xFF), is_extended_id=True,
                       data=bytes([i & 0xFF] * 8))


def drain(bus) -> list[int]:
    out = []
    while (m := bus.recv(0.0)) is not None:
        out.append(m.data[0])
    return out


def test_pass_through_without_faults():
    _, a, b = pair("fb1")
    for i in range(5):
        a.send(frame(i))
    assert drain(b) == [0, 1, 2, 3, 4]
    a.shutdown()
    b.shutdown()


def test_loss_fraction_is_seeded_and_counted():
    _, a, b = pair("fb2")
    a.set_fault("loss", 0.25)
    for i in range(2000):
        a.send(frame(i))
    got = len(drain(b))
    assert a.counters["lost"] == 2000 - got
    assert 400 < a.counters["lost"] < 600
    a.shutdown()
    b.shutdown()


def test_delay_on_the_injected_clock():
    clock, a, b = pair("fb3")
    a.set_fault("delay", 0.3)
    a.send(frame(1))
    clock.t = 0.2
    a.pump()
    assert drain(b) == []
    clock.t = 0.31
    a.pump()
    assert drain(b) == [1]


def test_duplicate_and_reorder():
    _, a, b = pair("fb4")
    a.set_fault("duplicate", 1.0)
    a.send(frame(7))
    assert drain(b) == [7, 7]
    a.clear()
    a.set_fault("reorder", 1.0)
    a.send(frame(1))
    a.send(frame(2))
    assert drain(b) == [2, 1]
    assert a.counters["reordered"] == 1 and a.counters["duplicated"] == 1


def test_rx_direction_faults_what_this_handle_receives():
    clock = Clock()
    src = InProcessBus("fb5")
    dst = FaultyBus(InProcessBus("fb5"), clock, seed=2)
    dst.set_fault("loss", 1.0, direction="rx")
    src.send(frame(1))
    assert dst.recv(0.0) is None and dst.counters["lost"] == 1
    dst.clear()
    src.send(frame(2))
    assert dst.recv(0.0).data[0] == 2


def test_bad_fault_values():
    _, a, _ = pair("fb6")
    for kind, v in (("loss", 1.5), ("delay", -1.0), ("bogus", 0.1), ("duplicate", float("nan"))):
        with pytest.raises(ValueError):
            a.set_fault(kind, v)


def test_inproc_acceptance_filter_and_no_loopback():
    a, b, c = InProcessBus("ib1"), InProcessBus("ib1"), InProcessBus("ib1")
    b.set_acceptance(lambda aid: (aid >> 8) & 0x3FFFF == 127245)
    a.send(can.Message(arbitration_id=(2 << 26) | (127245 << 8) | 20, is_extended_id=True, data=b"\x00" * 8))
    a.send(can.Message(arbitration_id=(2 << 26) | (127250 << 8) | 20, is_extended_id=True, data=b"\x01" * 8))
    assert [m.data[0] for m in iter(lambda: b.recv(0.0), None)] == [0]
    assert [m.data[0] for m in iter(lambda: c.recv(0.0), None)] == [0, 1]
    assert a.recv(0.0) is None and b.filtered == 1
    for x in (a, b, c):
        x.shutdown()
    with pytest.raises(can.CanOperationError):
        a.send(frame(1))
