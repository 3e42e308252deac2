"""`bus.observed.ObservedBus`, the one bus wrapper that shows frames to observers (issue 13 item 6), and
the rule it serves: no bus or node method is swapped on a live object any more."""

from __future__ import annotations

import ast
from pathlib import Path

import can

from bus.n2k.claim import make_name
from bus.n2k.node import N2kNode
from bus.observed import ObservedBus

ROOT = Path(__file__).resolve().parents[2]


def _frame(i: int) -> can.Message:
    return can.Message(arbitration_id=0x18FF0000 | i, is_extended_id=True, data=bytes([i]))


def _pair(channel: str) -> tuple[can.BusABC, can.BusABC]:
    return (can.Bus(interface="virtual", channel=channel, receive_own_messages=False),
            can.Bus(interface="virtual", channel=channel, receive_own_messages=False))


def test_observers_see_what_is_sent_and_received_in_order() -> None:
    a, b = _pair("observed-1")
    sent: list[int] = []
    got: list[int] = []
    oa = ObservedBus(a, on_send=[lambda m: sent.append(m.data[0])], owns_inner=True)
    ob = ObservedBus(b, owns_inner=True)
    ob.on_recv.append(lambda m: got.append(m.data[0]))  # added after the bus is built
    for i in range(3):
        oa.send(_frame(i))
    rx = [ob.recv(1.0) for _ in range(3)]
    assert sent == [0, 1, 2] and got == [0, 1, 2]
    assert [m.data[0] for m in rx if m is not None] == [0, 1, 2]
    assert ob.recv(0.0) is None and got == [0, 1, 2]  # nothing received, nothing shown
    oa.shutdown()
    ob.shutdown()


def test_a_shared_handle_receives_only_its_inbox_and_leaves_the_bus_open() -> None:
    a, b = _pair("observed-2")
    h = ObservedBus(b, shared=True, name="shared")
    a.send(_frame(7))
    assert h.recv(0.0) is None  # the frame waits on the inner bus for the dispatcher
    msg = b.recv(1.0)
    assert msg is not None
    h.inbox.append(msg)
    assert h.recv(0.0) is msg and h.recv(0.0) is None
    h.send(_frame(8))
    assert a.recv(1.0).data[0] == 8  # sends go straight to the inner bus
    assert h.channel_info.startswith("shared(")
    h.shutdown()
    b.send(_frame(9))  # the inner bus is still open: the handle did not own it
    assert a.recv(1.0).data[0] == 9
    a.shutdown()
    b.shutdown()


def test_a_node_on_an_observed_handle_claims_and_is_seen() -> None:
    a, b = _pair("observed-3")
    t = [0.0]
    seen: list[int] = []
    node = N2kNode(ObservedBus(a, on_send=[lambda m: seen.append(m.arbitration_id)], owns_inner=True),
                   make_name("panel", 0x0C0009), 30, clock=lambda: t[0])
    node.start()
    assert seen and (seen[0] >> 8) & 0x3FFFF == 0xEEFF  # the address claim went through the observer
    node.bus.shutdown()
    b.shutdown()


_SWAPPED = {"send", "recv", "poll", "write_line", "write_lines", "read_lines", "_recv_internal"}


def swapped_methods(path: Path) -> list[str]:
    """`obj.send = ...` (a bus or node method replaced on a live object that is not `self`)."""
    bad = []
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"), str(path))):
        if isinstance(node, (ast.Assign, ast.AnnAssign)):
            targets = node.targets if isinstance(node, ast.Assign) else [node.target]
            for t in targets:
                if (isinstance(t, ast.Attribute) and t.attr in _SWAPPED
                        and not (isinstance(t.value, ast.Name) and t.value.id == "self")):
                    bad.append(f"{path.relative_to(ROOT)}:{node.lineno}: {ast.unparse(t)} =")
    return bad


def test_no_bus_or_node_method_is_swapped_on_a_live_object() -> None:
    bad = [b for part in ("bus", "firmware", "plant_emulator", "stand")
           for p in sorted((ROOT / part).rglob("*.py")) for b in swapped_methods(p)]
    assert bad == []


class _FrameBus(can.BusABC):
    """A bus with `send_frame`: what a node sends by its parts and what it sends as Messages."""

    def __init__(self) -> None:
        super().__init__(channel="frames")
        self.parts: list[tuple[int, bytes]] = []
        self.messages: list[can.Message] = []

    def send_frame(self, arbitration_id: int, data: bytes) -> bool:
        self.parts.append((arbitration_id, data))
        return True

    def send(self, msg: can.Message, timeout: float | None = None) -> None:
        self.messages.append(msg)

    def _recv_internal(self, timeout: float | None) -> tuple[can.Message | None, bool]:
        return None, False


def test_a_frame_nobody_observes_goes_by_its_parts_an_observed_one_as_a_message() -> None:
    """`ObservedBus.send_frame` and `N2kNode`: with no `on_send` observer and no node listener the frame
    leaves as (identifier, data) through the inner bus's `send_frame`; with either, as a `can.Message`
    (the observers see it); the same identifier and bytes both ways."""
    t = [0.0]
    inner = _FrameBus()
    handle = ObservedBus(inner)
    node = N2kNode(handle, make_name("panel", 0x0C0010), 30, clock=lambda: t[0], heartbeat_interval=None)
    node.start()
    t[0] = 1.0
    node.poll(0.0)
    assert node.claimed and inner.parts and not inner.messages  # the claim went by its parts
    claim = inner.parts[-1]
    inner.parts.clear()
    assert node.send_payload(127245, b"\x00\x01\x02\x03\x04\x05\x06\x07")
    assert len(inner.parts) == 1 and not inner.messages
    parts = inner.parts.pop()
    seen: list[can.Message] = []
    handle.on_send.append(seen.append)
    assert node.send_payload(127245, b"\x00\x01\x02\x03\x04\x05\x06\x07")
    assert not inner.parts and len(inner.messages) == 1 and seen == inner.messages
    m = inner.messages.pop()
    assert (m.arbitration_id, bytes(m.data), m.is_extended_id) == (*parts, True)
    handle.on_send.clear()
    heard: list[can.Message] = []
    node.listeners.append(type("L", (), {"on_message_received": lambda self, msg: heard.append(msg)})())
    assert node.send_payload(127245, b"\x00\x01\x02\x03\x04\x05\x06\x07")
    assert not inner.parts and len(heard) == 1 and heard == inner.messages
    assert node.counters["tx_frames"] == 4 and claim[0] >> 8 & 0x3FFFF == 0xEEFF
    plain = ObservedBus(can.Bus(interface="virtual", channel="no-parts"), owns_inner=True)
    assert plain.send_frame(1, b"") is False
    plain.shutdown()
    handle.shutdown()
    inner.shutdown()
