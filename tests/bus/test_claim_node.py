"""NAME, address claim (ISO 11783-5) and N2kNode on a virtual bus with an injected clock."""

from __future__ import annotations

import can
import pytest

from bus.n2k import ids, pgns
from bus.n2k.claim import (
    CANNOT_CLAIM,
    CLAIMED,
    DEVICE_PRESETS,
    AddressClaimer,
    Name,
    NameTable,
    describe_name,
    make_name,
    role_of,
)
from bus.n2k.node import N2kNode


def test_name_golden_value(golden):
    claim = [m for m in golden["messages"] if m["pgn"] == 60928][0]
    n = Name(123456, 999, 0, 0, 150, 40, 0, 4, 1)
    assert n.value == 0xC05096007CE1E240
    assert n.to_bytes().hex().upper() == claim["payload_hex"]
    assert Name.from_bytes(bytes.fromhex(claim["payload_hex"])) == n
    f = pgns.decode_raw(60928, n.to_bytes())
    assert f["uniqueNumber"] == 123456 and f["deviceClass"] == 40 and f["industryGroup"] == 4


def test_presets_and_names():
    assert DEVICE_PRESETS["autopilot"] == (40, 150)
    assert DEVICE_PRESETS["rudder"] == (40, 155)
    assert DEVICE_PRESETS["heading"] == (40, 160)
    assert DEVICE_PRESETS["speed"] == (60, 155)
    assert DEVICE_PRESETS["gnss"] == (60, 145)
    n = make_name("gnss", 77, instance=9)
    assert (n.device_class, n.device_function, n.device_instance_lower, n.device_instance_upper) == (
        60,
        145,
        1,
        1,
    )
    assert role_of(n) == "gnss" and describe_name(n) == "gnss#77.9"
    assert n.manufacturer_code not in (2045, 2046, 2047) and n.arbitrary_address_capable == 1
    with pytest.raises(ValueError):
        make_name("toaster", 1)
    with pytest.raises(ValueError):
        Name(1 << 21)


def test_contention_lower_name_wins():
    low, high = make_name("autopilot", 1), make_name("autopilot", 2)
    assert low.value < high.value
    a = AddressClaimer(low, 20)
    b = AddressClaimer(high, 20)
    ca, cb = a.start(0.0), b.start(0.0)
    # each sees the other's claim
    ra = a.on_claim(*_claim(cb), 0.01)
    rb = b.on_claim(*_claim(ca), 0.01)
    assert ra == [(20, low.to_bytes())]  # the winner claims again
    assert rb == [(21, high.to_bytes())]  # the loser moves to the next free address
    a.on_claim(*_claim(rb), 0.02)
    assert a.table == {21: high.value} and b.table == {20: low.value}
    assert a.tick(0.3) and b.tick(0.3)
    assert (a.address, a.state, b.address, b.state) == (20, CLAIMED, 21, CLAIMED)
    # a later contender with a higher NAME at our address loses against a claimed node
    assert a.on_claim(20, make_name("heading", 3).value, 1.0) == [(20, low.to_bytes())]
    assert a.state == CLAIMED


def test_cannot_claim_when_no_address_free_or_not_capable():
    me = make_name("rudder", 999)
    c = AddressClaimer(me, 5)
    c.start(0.0)
    for a in range(252):
        if a != 5:
            c.on_claim(a, make_name("rudder", a).value, 0.0)
    out = c.on_claim(5, make_name("rudder", 998).value, 0.0)  # lower than ours (999)
    assert out == [(ids.NULL, me.to_bytes())] and c.state == CANNOT_CLAIM and c.address == 254
    assert c.on_request() == [(254, me.to_bytes())]
    fixed = Name(500, arbitrary_address_capable=0)
    d = AddressClaimer(fixed, 7)
    d.start(0.0)
    assert d.on_claim(7, make_name("rudder", 1).value, 0.0) == [(7, fixed.to_bytes())]  # AAC 0 is lower
    assert d.on_claim(7, Name(400, arbitrary_address_capable=0).value, 0.0) == [(254, fixed.to_bytes())]


def _claim(out):
    (src, data) = out[0]
    return src, int.from_bytes(data, "little")


def test_name_table():
    t = NameTable()
    n = make_name("heading", 11)
    t.on_claim(30, n.value)
    assert t.node_name(30) == "heading#11" and t.address_of(n) == 30 and t.node_name(31) == "?"
    t.on_claim(31, n.value)  # it moved
    assert t.name_of(30) is None and t.address_of(n) == 31
    t.on_claim(254, n.value)  # cannot claim
    assert t.address_of(n) is None


# --- the node --------------------------------------------------------------------------------------------


def _node(new_bus, clock, role, unique, addr, **kw):
    return N2kNode(new_bus(), make_name(role, unique), addr, clock=clock, **kw)


def test_claim_then_250ms_wait_then_traffic(new_bus, clock, drain):
    spy = new_bus()
    n = _node(new_bus, clock, "heading", 1, 30, heartbeat_interval=None)
    assert not n.send(127250, {"heading": 1})  # not started
    n.start()
    assert not n.claimed and not n.send(127250, {"heading": 1})
    clock.advance(0.249)
    assert n.poll() == [] and not n.claimed
    clock.advance(0.002)
    n.poll()
    assert n.claimed and n.address == 30
    assert n.send(127250, {"heading": 1})
    frames = drain(spy)
    assert [f.arbitration_id for f in frames] == [0x18EEFF1E, 0x09F1121E]
    assert n.counters["tx_blocked"] == 2


def test_two_nodes_same_address_resolve(new_bus, clock):
    a = _node(new_bus, clock, "autopilot", 1, 40)
    b = _node(new_bus, clock, "heading", 2, 40)
    a.start()
    b.start()
    for _ in range(5):
        clock.advance(0.1)
        a.poll()
        b.poll()
    assert a.claimed and b.claimed
    assert a.address == 40 and b.address == 41  # the autopilot's NAME (function 150) is lower
    assert a.name_of(41) == b.name and b.address_of(a.name) == 40
    assert b.counters["contentions_lost"] == 1 and a.counters["contentions_won"] == 1


def test_late_joiner_with_lower_name_takes_the_address(new_bus, clock):
    b = _node(new_bus, clock, "heading", 2, 40)
    b.start()
    clock.advance(0.3)
    b.poll()
    assert b.claimed
    a = _node(new_bus, clock, "autopilot", 1, 40)
    a.start()
    for _ in range(5):
        clock.advance(0.1)
        b.poll()
        a.poll()
    assert (a.address, a.claimed) == (40, True)
    assert b.address != 40 and b.claimed


def test_requests_and_data(new_bus, clock, drain):
    ap = _node(new_bus, clock, "autopilot", 1, 10, heartbeat_interval=None)
    panel = _node(new_bus, clock, "panel", 2, 11, heartbeat_interval=None)
    spy = new_bus()
    ap.start()
    panel.start()
    clock.advance(0.3)
    ap.poll()
    panel.poll()
    drain(spy)
    panel.request(60928)  # global
    ap.poll()
    got = drain(spy)
    assert [ids.split(m.arbitration_id).pgn for m in got] == [59904, 60928]
    panel.request(129025)  # global request for something unsupported: ignored
    panel.request(129025, dst=10)  # addressed: NAK
    panel.request(126996, dst=99)  # for someone else: ignored
    ap.poll()
    got = [m for m in drain(spy) if ids.split(m.arbitration_id).pgn != 59904]
    assert len(got) == 1 and got[0].arbitration_id == ids.compose(6, 59392, 10, 11)
    assert pgns.decode_raw(59392, bytes(got[0].data)) == {"control": 1, "groupFunction": 255, "pgn": 129025}
    # data and the autopilot commands reach the other node; fast packet reassembled
    panel.send(127237, {"steeringMode": 4, "headingToSteerCourse": 12345})
    msgs = ap.poll()
    assert len(msgs) == 1 and msgs[0].pgn == 127237 and msgs[0].src == 11
    assert msgs[0].raw is not None and msgs[0].raw["headingToSteerCourse"] == 12345
    # the NAK reached the panel, which is not returned as data
    assert panel.poll() == [] and panel.counters["acks_received"] == 1


def test_addressed_messages_for_others_are_filtered(new_bus, clock):
    a = _node(new_bus, clock, "autopilot", 1, 10, heartbeat_interval=None)
    sender = new_bus()
    a.start()
    clock.advance(0.3)
    a.poll()
    sender.send(
        can.Message(
            arbitration_id=ids.compose(3, 126208, 20, 33),
            is_extended_id=True,
            data=bytes([0, 5, 1, 2, 3, 4, 5, 6]),
        )
    )
    sender.send(can.Message(arbitration_id=0x123, is_extended_id=False, data=b"\x01"))
    sender.send(can.Message(arbitration_id=ids.compose(2, 127250, 20), is_extended_id=True, data=b"\x01\x02"))
    sender.send(can.Message(arbitration_id=ids.compose(2, 130000, 20), is_extended_id=True, data=b"\x01\x02"))
    msgs = a.poll()
    c = a.counters
    assert c["not_for_us"] == 1 and c["non_n2k_frames"] == 1 and c["decode_errors"] == 1
    assert [(m.pgn, m.raw) for m in msgs] == [(130000, None)]  # unknown PGN: payload only


def test_heartbeat_on_the_injected_clock(new_bus, clock, drain):
    spy = new_bus()
    n = _node(new_bus, clock, "speed", 3, 50, heartbeat_interval=60.0)
    n.start()
    times = []
    for _ in range(1040):  # 130 s in steps of 0.125 s (exact in binary)
        clock.advance(0.125)
        n.poll()
        for m in drain(spy):
            if ids.split(m.arbitration_id).pgn == 126993:
                times.append(clock.t - 1000.0)
                assert ids.split(m.arbitration_id).prio == 7
    assert times == [0.25, 60.25, 120.25]
    assert n.counters["heartbeats_sent"] == 3


def test_node_is_deterministic(drain):
    """Same clock, same inputs: the same frames, whatever the machine's speed."""

    class Clock:
        t = 5.0

        def __call__(self) -> float:
            return self.t

    def run(channel: str) -> list[tuple[int, bytes]]:
        clk = Clock()
        buses = [can.Bus(interface="virtual", channel=channel, ignore_config=True) for _ in range(3)]
        spy = buses[0]
        a = N2kNode(buses[1], make_name("autopilot", 1), 10, clock=clk)
        b = N2kNode(buses[2], make_name("rudder", 2), 10, clock=clk)
        a.start()
        b.start()
        for k in range(20):
            clk.t += 0.05
            a.poll()
            b.poll()
            a.send(127237, {"steeringMode": 4, "commandedRudderAngle": k})
            b.send(127245, {"instance": 0, "position": -k})
        out = [(m.arbitration_id, bytes(m.data)) for m in drain(spy)]
        for bus in buses:
            bus.shutdown()
        return out

    first, second = run("determinism-1"), run("determinism-2")
    assert first == second and len(first) > 40


def test_own_claim_echoed_back_is_ignored(clock):
    bus = can.Bus(interface="virtual", channel="echo-test", receive_own_messages=True, ignore_config=True)
    try:
        n = N2kNode(bus, make_name("autopilot", 1), 10, clock=clock, heartbeat_interval=None)
        n.start()
        clock.advance(0.3)
        n.poll()
        assert n.claimed and n.address == 10 and n.counters["contentions_lost"] == 0
        n.send(127250, {"heading": 5})
        assert n.poll() == [] and n.counters["own_frames"] == 1  # the data frame echoed: not delivered
    finally:
        bus.shutdown()


def test_a_sent_frame_is_the_message_pythoncan_builds() -> None:
    """`bus.n2k.node.tx_message` (the node's frames, slots set directly) equals python-can's constructor,
    slot for slot, on both paths of the frame path."""
    import can

    from bus import native
    from bus.n2k.node import tx_message

    pure = native.load_pure("bus.n2k.node")
    for data in (b"", b"\x01", bytes(range(8)), b"\xff" * 8):
        ref = can.Message(arbitration_id=0x09F11210, is_extended_id=True, data=data, channel="vcan0",
                          timestamp=12.5, is_rx=False)
        for fn in (tx_message, pure.tx_message):
            m = fn(0x09F11210, data, "vcan0", 12.5)
            assert type(m) is can.Message
            for slot in ref.__slots__:
                if slot != "__weakref__":
                    assert getattr(m, slot) == getattr(ref, slot), slot
            assert isinstance(m.data, bytearray) and m.data is not data
            assert m.equals(ref) and repr(m) == repr(ref)
