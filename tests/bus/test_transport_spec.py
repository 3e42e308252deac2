"""--can specs: open_can for socketcan, virtual and zenoh; one-line ValueErrors for bad specs."""

from __future__ import annotations

import socket

import can
import pytest

from bus.transports.can_spec import open_can, open_port, parse_can_spec, parse_nmea_spec
from bus.transports.zenoh_bus import ZenohBus


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


@pytest.mark.parametrize(
    "spec, kind, channel, endpoint",
    [("socketcan:vcan0", "socketcan", "vcan0", None), ("socketcan", "socketcan", "vcan0", None),
     ("virtual:stand1", "virtual", "stand1", None), ("virtual", "virtual", "stand", None),
     ("zenoh", "zenoh", None, None), ("zenoh:tcp/127.0.0.1:7447", "zenoh", None, "tcp/127.0.0.1:7447"),
     ("ZENOH", "zenoh", None, None)],
)
def test_parse_can_spec(spec, kind, channel, endpoint):
    s = parse_can_spec(spec)
    assert (s.kind, s.channel, s.endpoint) == (kind, channel, endpoint)


@pytest.mark.parametrize(
    "spec, words",
    [("", "empty"), ("udp_multicast", "unknown"), ("pcan:1", "unknown"), ("socketcan:vcan 0", "interface"),
     ("socketcan:averyveryverylongname", "interface"), ("virtual:a/b", "virtual:NAME"),
     ("zenoh:127.0.0.1:7447", "endpoint"), ("zenoh:tcp/127.0.0.1:1,tcp/127.0.0.1:2", "one endpoint")],
)
def test_bad_can_specs(spec, words):
    with pytest.raises(ValueError, match=words) as err:
        open_can(spec)
    assert "\n" not in str(err.value)


def test_virtual_buses_talk_and_do_not_hear_themselves():
    a, b = open_can("virtual:spec_test"), open_can("virtual:spec_test")
    try:
        a.send(can.Message(arbitration_id=0x09F10D23, data=b"\x01"))
        got = b.recv(1.0)
        assert got is not None and got.arbitration_id == 0x09F10D23
        assert a.recv(0.05) is None
    finally:
        a.shutdown()
        b.shutdown()


def test_zenoh_spec_endpoint_and_channel():
    ep = f"tcp/127.0.0.1:{free_port()}"
    a = open_can(f"zenoh:{ep}", channel="n2k")
    b = open_can(f"zenoh:{ep}", channel="n2k")
    try:
        assert isinstance(a, ZenohBus) and isinstance(b, ZenohBus)
        # one process: the two handles share the session the first one opened (the router)
        assert a.link.mode == "router" and b.link.mode == "router" and a._session is b._session
        assert b.wait_for_receivers(3.0)
        b.send(can.Message(arbitration_id=0x0DF01000, data=bytes(8)))
        got = a.recv(3.0)
        assert got is not None and got.channel == "n2k"
    finally:
        a.shutdown()
        b.shutdown()


def test_socketcan_missing_interface_is_an_initialization_error():
    try:
        bus = open_can("socketcan:nosuchcan9")
    except (can.CanInitializationError, OSError, can.CanInterfaceNotImplementedError) as exc:
        assert not isinstance(exc, ValueError)
    else:  # pragma: no cover - only where such an interface exists
        bus.shutdown()
        pytest.fail("socketcan:nosuchcan9 opened")


def test_nmea_helpers_reexported():
    assert parse_nmea_spec("udp").kind == "udp"
    with open_port("local:reexport") as port:
        assert port.describe() == "local:reexport"
