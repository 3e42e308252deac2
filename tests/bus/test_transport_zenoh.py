"""ZenohBus: the python-can interface `zenoh`, in one process, across two processes, and under can.logger."""

from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import can
import pytest

from bus.transports.zenoh_bus import HEADER_SIZE, ZenohBus, pack_frame, unpack_frame, unpack_frames
from bus.transports.zenoh_config import ZenohConfigError, open_session, parse_endpoints
from tests.bus.waiting import wait_until

TIMEOUT = 3.0


def free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def endpoint() -> str:
    return f"tcp/127.0.0.1:{free_port()}"


@pytest.fixture
def pair():
    ep = endpoint()
    a = can.Bus(interface="zenoh", channel="t", listen=ep, ignore_config=True)
    b = can.Bus(interface="zenoh", channel="t", connect=ep, ignore_config=True)
    assert a.wait_for_receivers(TIMEOUT) and b.wait_for_receivers(TIMEOUT)
    yield a, b
    a.shutdown()
    b.shutdown()


def test_entry_point_gives_zenoh_bus(pair):
    a, b = pair
    assert isinstance(a, ZenohBus) and isinstance(b, ZenohBus)
    assert a.link.mode == "router" and b.link.mode == "client"
    assert "stand/can/t" in a.channel_info


def test_frames_both_ways_and_not_own(pair):
    a, b = pair
    sent = can.Message(arbitration_id=0x09F10D23, data=bytes(range(8)))
    a.send(sent)
    got = b.recv(TIMEOUT)
    assert got is not None
    assert got.arbitration_id == 0x09F10D23 and got.is_extended_id and bytes(got.data) == bytes(range(8))
    assert got.is_rx and got.channel == "t"
    assert abs(got.timestamp - time.time()) < 5
    assert a.recv(0.1) is None  # a bus does not hear itself
    b.send(can.Message(arbitration_id=0x123, is_extended_id=False, data=b"\x01\x02"))
    back = a.recv(TIMEOUT)
    assert back is not None and back.arbitration_id == 0x123 and not back.is_extended_id
    assert bytes(back.data) == b"\x01\x02"
    assert a.stats["tx"] == 1 and a.stats["rx"] == 1


def test_order_kept_over_a_burst(pair):
    a, b = pair
    for i in range(200):
        a.send(can.Message(arbitration_id=0x18EEFF00 | (i & 0xFF), data=i.to_bytes(2, "big")))
    ids = []
    for _ in range(200):
        m = b.recv(TIMEOUT)
        assert m is not None
        ids.append(int.from_bytes(m.data, "big"))
    assert ids == list(range(200))


def test_receive_own_messages_and_channels_apart():
    ep = endpoint()
    a = ZenohBus("x", listen=ep, receive_own_messages=True)
    b = ZenohBus("x", connect=ep)
    other = ZenohBus("y", connect=ep)
    try:
        assert a.wait_for_receivers(TIMEOUT)
        a.send(can.Message(arbitration_id=0x1F, data=b"\xaa"))
        own = a.recv(TIMEOUT)
        assert own is not None and not own.is_rx and bytes(own.data) == b"\xaa"
        assert b.recv(TIMEOUT) is not None
        assert other.recv(0.2) is None  # channel y is another key
    finally:
        for bus in (a, b, other):
            bus.shutdown()


def test_software_filters(pair):
    a, b = pair
    b.set_filters([{"can_id": 0x1F10D00, "can_mask": 0x1FFFF00, "extended": True}])
    a.send(can.Message(arbitration_id=0x09F11223, data=b"\x00"))
    a.send(can.Message(arbitration_id=0x09F10D23, data=b"\x01"))
    got = b.recv(TIMEOUT)
    assert got is not None and got.arbitration_id == 0x09F10D23


def test_pack_layout_and_round_trips():
    msg = can.Message(arbitration_id=0x09F10D23, data=b"\x01\x02\x03")
    raw = pack_frame(msg)
    assert raw[:4] == (0x80000000 | 0x09F10D23).to_bytes(4, "big")
    assert raw[4] == 3 and raw[5] == 0 and raw[6:] == b"\x01\x02\x03" and HEADER_SIZE == 6
    for m in (
        can.Message(arbitration_id=0x7FF, is_extended_id=False, data=b""),
        can.Message(arbitration_id=0x1ABCDE, is_remote_frame=True, dlc=4),
        can.Message(arbitration_id=0x100, is_fd=True, bitrate_switch=True, data=bytes(64)),
        can.Message(arbitration_id=0x4, is_error_frame=True, data=bytes(8)),
    ):
        back = unpack_frame(pack_frame(m), "c")
        assert back.equals(m, timestamp_delta=None, check_channel=False, check_direction=False)


@pytest.mark.parametrize(
    "payload",
    [
        b"",
        b"\x80\x00\x00\x01\x09",
        b"\x80\x00\x00\x01\x02\x00\x01",
        b"\x80\x00\x00\x01\x09\x00" + bytes(9),
        b"\x80\x00\x00\x01\x00\x80",
    ],
)
def test_malformed_samples_rejected(payload):
    with pytest.raises(ValueError):
        unpack_frame(payload)


def _sample(payload: bytes):
    return type("S", (), {"payload": type("P", (), {"to_bytes": lambda self: payload})()})()


def test_unpack_frames_takes_a_burst_and_stops_at_a_bad_tail():
    frames = [
        can.Message(arbitration_id=0x09F10D23, data=b"\x01\x02"),
        can.Message(arbitration_id=0x7FF, is_extended_id=False, data=b""),
        can.Message(arbitration_id=0x1ABCDE, is_remote_frame=True, dlc=4),
        can.Message(arbitration_id=0x100, is_fd=True, bitrate_switch=True, data=bytes(range(64))),
        can.Message(arbitration_id=0x18EEFF00, data=bytes(8)),
    ]
    payload = b"".join(pack_frame(m) for m in frames)
    got, bad = unpack_frames(payload, "c", 5.0)
    assert not bad and len(got) == len(frames)
    for a, b in zip(got, frames, strict=True):
        assert a.equals(b, timestamp_delta=None, check_channel=False, check_direction=False)
        assert a.timestamp == 5.0 and a.is_rx
    # a truncated last frame: the ones before it are kept, the sample is flagged
    got, bad = unpack_frames(payload[:-3], "c", 5.0)
    assert bad and len(got) == len(frames) - 1
    got, bad = unpack_frames(payload + b"\x80\x00", "c", 5.0)
    assert bad and len(got) == len(frames)
    assert unpack_frames(b"", "c") == ([], True)


def test_held_frames_leave_as_one_sample_and_arrive_one_by_one(pair):
    a, b = pair
    frames = [can.Message(arbitration_id=0x09F10100 + i, data=bytes([i] * 8)) for i in range(6)]
    a.hold()
    for f in frames:
        a.send(f)
    assert b.recv(0.05) is None  # held: nothing has left yet
    a.flush()
    assert a.stats["tx"] == 6 and a.stats["tx_samples"] == 1
    got = [b.recv(TIMEOUT) for _ in frames]
    assert [m.arbitration_id for m in got] == [f.arbitration_id for f in frames]
    assert [bytes(m.data) for m in got] == [bytes(f.data) for f in frames]
    assert len({m.timestamp for m in got}) == 1  # stamped on the sample's arrival
    assert b.recv(0.05) is None and b.stats["rx"] == 6 and b.stats["rx_malformed"] == 0
    # a burst as short as one full frame (two frames without data, 12 bytes) is still two frames
    a.hold()
    a.send(can.Message(arbitration_id=0x09F10200, data=b""))
    a.send(can.Message(arbitration_id=0x09F10201, data=b""))
    a.flush()
    assert [b.recv(TIMEOUT).arbitration_id for _ in range(2)] == [0x09F10200, 0x09F10201]
    assert b.stats["rx_malformed"] == 0


def test_batch_off_sends_a_sample_per_frame(monkeypatch):
    ep = endpoint()
    a = ZenohBus("t", listen=ep, batch=False)
    b = ZenohBus("t", connect=ep)
    try:
        assert a.wait_for_receivers(TIMEOUT)
        a.hold()
        for i in range(3):
            a.send(can.Message(arbitration_id=0x100 + i, data=bytes([i])))
        a.flush()
        assert a.stats["tx_samples"] == 3
        assert [b.recv(TIMEOUT).arbitration_id for _ in range(3)] == [0x100, 0x101, 0x102]
    finally:
        a.shutdown()
        b.shutdown()
    monkeypatch.setenv("STAND_ZENOH_BATCH", "0")
    c = ZenohBus("t", listen=endpoint())
    assert c.batch is False
    c.shutdown()
    monkeypatch.setenv("STAND_ZENOH_BATCH", "maybe")
    with pytest.raises(can.CanInitializationError, match="boolean"):
        ZenohBus("t", listen=endpoint())


def test_malformed_tail_of_a_burst_counted_frames_before_it_delivered(pair):
    a, b = pair
    good = [can.Message(arbitration_id=0x09F10D23, data=b"\x01"),
            can.Message(arbitration_id=0x09F10D24, data=b"")]
    b._on_sample(_sample(b"".join(pack_frame(m) for m in good) + b"\x80\x00\x00\x01\x09"))
    got = [b.recv(TIMEOUT), b.recv(TIMEOUT)]
    assert [m.arbitration_id for m in got] == [0x09F10D23, 0x09F10D24]
    assert b.recv(0.05) is None
    assert b.stats["rx_malformed"] == 1 and b.stats["rx"] == 2


def test_malformed_sample_counted_not_delivered(pair):
    a, b = pair
    b._on_sample(type("S", (), {"payload": type("P", (), {"to_bytes": lambda self: b"\x01"})()})())
    assert b.recv(0.05) is None
    assert b.stats["rx_malformed"] == 1


def test_shutdown_idempotent_and_closed_bus_refuses():
    bus = ZenohBus("z", listen=endpoint())
    bus.shutdown()
    bus.shutdown()
    with pytest.raises(can.CanOperationError):
        bus.send(can.Message(arbitration_id=1, data=b""))


def test_auto_mode_first_listens_then_connects():
    # two sessions of their own stand for two processes (in one process the default shares one session)
    ep = endpoint()
    a = ZenohBus("auto", endpoint=ep, session="own")
    b = ZenohBus("auto", endpoint=ep, session="own")
    try:
        assert a.link.mode == "router" and a.link.listen == (ep,)
        assert b.link.mode == "client" and b.link.connect == (ep,)
        assert b.wait_for_receivers(TIMEOUT)
        b.send(can.Message(arbitration_id=5, data=b"\x05"))
        assert a.recv(TIMEOUT) is not None
    finally:
        a.shutdown()
        b.shutdown()


def test_bad_arguments_are_initialization_errors():
    with pytest.raises(can.CanInitializationError, match="mode"):
        can.Bus(interface="zenoh", channel="c", mode="bogus", ignore_config=True)
    with pytest.raises(can.CanInitializationError, match="channel"):
        can.Bus(interface="zenoh", channel="a/b", ignore_config=True)
    with pytest.raises(can.CanInitializationError, match="endpoint"):
        can.Bus(interface="zenoh", channel="c", connect="127.0.0.1:7447", ignore_config=True)
    t0 = time.monotonic()
    with pytest.raises(can.CanInitializationError, match="failed"):
        can.Bus(interface="zenoh", channel="c", connect=endpoint(), connect_timeout=0.3, ignore_config=True)
    assert time.monotonic() - t0 < 5


def test_config_helpers():
    assert parse_endpoints("tcp/127.0.0.1:1, tcp/127.0.0.1:2") == ("tcp/127.0.0.1:1", "tcp/127.0.0.1:2")
    with pytest.raises(ZenohConfigError):
        parse_endpoints("nonsense")
    with pytest.raises(ZenohConfigError):
        open_session(mode="mesh")
    session, link = open_session(listen=endpoint())
    try:
        assert link.mode == "router"
    finally:
        session.close()


ECHO = textwrap.dedent(
    """
    import sys, can
    bus = can.Bus(interface="zenoh", channel="echo", connect=sys.argv[1], ignore_config=True)
    print("ready", flush=True)
    n = 0
    while n < int(sys.argv[2]):
        m = bus.recv(10.0)
        if m is None:
            break
        bus.send(can.Message(arbitration_id=m.arbitration_id + 1, data=m.data))
        n += 1
    bus.shutdown()
    print("done", n, flush=True)
    """
)


def test_two_processes_echo():
    ep = endpoint()
    bus = ZenohBus("echo", listen=ep)
    proc = subprocess.Popen([sys.executable, "-c", ECHO, ep, "20"], stdout=subprocess.PIPE, text=True)
    try:
        assert proc.stdout is not None and proc.stdout.readline().strip() == "ready"
        assert bus.wait_for_receivers(TIMEOUT)
        for i in range(20):
            bus.send(can.Message(arbitration_id=0x0DF01000 + 2 * i, data=bytes([i] * 8)))
            m = bus.recv(TIMEOUT)
            assert m is not None, f"no echo for frame {i}"
            assert m.arbitration_id == 0x0DF01000 + 2 * i + 1 and bytes(m.data) == bytes([i] * 8)
        out, _ = proc.communicate(timeout=60)
        assert "done 20" in out
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
        bus.shutdown()


# python-can's `can.logger`, its candump-format writer flushing each line, so that the test can wait until
# every frame is in the file before it interrupts the logger (instead of sleeping and hoping)
LOGGER = textwrap.dedent(
    """
    import sys
    from can import logger
    from can.io import canutils

    _write = canutils.CanutilsLogWriter.on_message_received

    def on_message_received(self, msg):
        _write(self, msg)
        self.file.flush()

    canutils.CanutilsLogWriter.on_message_received = on_message_received
    sys.argv[0] = "can.logger"
    logger.main()
    """
)


def test_python_can_logger_sniffs_zenoh(tmp_path: Path):
    ep = endpoint()
    bus = ZenohBus("vcan0", listen=ep)
    log = tmp_path / "sniff.log"
    proc = subprocess.Popen(
        [
            sys.executable,
            "-c",
            LOGGER,
            "-i",
            "zenoh",
            "-c",
            "vcan0",
            "--bus-kwargs",
            f"connect={ep}",
            "-f",
            str(log),
        ],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
        env={**os.environ, "PYTHONUNBUFFERED": "1"},
    )
    try:
        assert bus.wait_for_receivers(15.0), "can.logger did not subscribe"
        frames = [
            can.Message(arbitration_id=0x09F11223 + i, data=bytes([i, 1, 2, 3, 4, 5, 6, 7])) for i in range(5)
        ]
        for f in frames:
            bus.send(f)
        burst = [can.Message(arbitration_id=0x09F10D20 + i, data=bytes([0xA0 + i] * (i + 1)))
                 for i in range(4)]
        bus.hold()  # a lockstep tick's burst: one sample carrying four frames
        for f in burst:
            bus.send(f)
        bus.flush()
        assert bus.stats["tx_samples"] == len(frames) + 1
        frames += burst
        wait_until(lambda: log.exists() and len(list(can.LogReader(str(log)))) == len(frames),
                   "the logger to write every frame")
        proc.send_signal(signal.SIGINT)
        proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
        bus.shutdown()
    got = list(can.LogReader(str(log)))
    assert [m.arbitration_id for m in got] == [f.arbitration_id for f in frames]
    assert [bytes(m.data) for m in got] == [bytes(f.data) for f in frames]


def test_client_survives_its_router_restarting():
    ep = endpoint()
    first = ZenohBus("r", endpoint=ep, session="own")
    client = ZenohBus("r", endpoint=ep, express=False, session="own")
    assert client.link.mode == "client"
    first.shutdown()
    second = ZenohBus("r", endpoint=ep, session="own")
    try:
        assert second.link.mode == "router"
        assert client.wait_for_receivers(10.0), "the client did not reconnect"
        client.send(can.Message(arbitration_id=0x42, data=b"\x42"))
        got = second.recv(TIMEOUT)
        assert got is not None and got.arbitration_id == 0x42
    finally:
        client.shutdown()
        second.shutdown()


def test_detect_available_configs_lists_zenoh():
    configs = can.detect_available_configs(interfaces=["zenoh"])
    assert {"interface": "zenoh", "channel": "vcan0"} in configs


def test_standalone_router_joins_two_clients():
    ep = endpoint()
    router = subprocess.Popen([sys.executable, "-m", "bus.transports.zenoh_router", "--listen", ep, "--json"],
                              stdout=subprocess.PIPE, text=True)
    try:
        assert router.stdout is not None
        info = json.loads(router.stdout.readline())
        assert info["listen"] == [ep]
        a = ZenohBus("via", connect=ep)
        b = ZenohBus("via", connect=ep)
        try:
            assert a.wait_for_receivers(TIMEOUT)
            a.send(can.Message(arbitration_id=0x77, data=b"\x77"))
            got = b.recv(TIMEOUT)
            assert got is not None and got.arbitration_id == 0x77
        finally:
            a.shutdown()
            b.shutdown()
        router.send_signal(signal.SIGTERM)
        assert router.wait(timeout=10) == 0
        busy = subprocess.run([sys.executable, "-m", "bus.transports.zenoh_router", "--listen", "nonsense"],
                              capture_output=True, text=True, timeout=30)
        assert busy.returncode == 2 and busy.stderr.count("\n") == 1
    finally:
        if router.poll() is None:
            router.kill()
            router.wait()


def test_python_can_player_replays_into_zenoh(tmp_path: Path):
    frames = [can.Message(timestamp=1700000000 + 0.01 * i, arbitration_id=0x09F10D00 | i,
                          data=bytes([i] * 8)) for i in range(10)]
    log = tmp_path / "replay.log"
    log.write_text("".join(f"({m.timestamp:.6f}) vcan0 {m.arbitration_id:08X}#{bytes(m.data).hex().upper()}\n"
                           for m in frames))
    ep = endpoint()
    bus = ZenohBus("vcan0", listen=ep)
    try:
        # python-can's player: bus options before the file (what follows the file goes to the reader)
        out = subprocess.run([sys.executable, "-m", "can.player", "-i", "zenoh",
                              "--bus-kwargs", f"connect={ep}", "-c", "vcan0", str(log)],
                             capture_output=True, text=True, timeout=60)
        assert out.returncode == 0, out.stderr
        got = []
        while (m := bus.recv(1.0)) is not None:
            got.append(m)
        assert [m.arbitration_id for m in got] == [m.arbitration_id for m in frames]
    finally:
        bus.shutdown()


def test_handles_of_one_process_keep_their_send_order_at_another_process():
    """The lockstep flake (issue 14 item 9): the panel's command and the plant's System Time, sent one
    after the other on two handles of the stand process, must reach the autopilot in that order. On a
    session per handle the panel's frame went through the router while the plant's went straight out, and
    most pairs arrived reversed; on the process's one session they leave in the order sent."""
    ep = endpoint()
    plant = ZenohBus("ord", endpoint=ep)
    panel = ZenohBus("ord", endpoint=ep)
    other = ZenohBus("ord", connect=ep, session="own")  # a session of its own: another process
    n = 300
    try:
        assert other.wait_for_receivers(TIMEOUT) and plant.wait_for_receivers(TIMEOUT)
        assert panel.wait_for_receivers(TIMEOUT)
        wait_until(lambda: plant._publisher.matching_status.matching
                   and panel._publisher.matching_status.matching, "the other session subscribed", TIMEOUT)
        for k in range(n):
            panel.send(can.Message(arbitration_id=0x19F10100, data=k.to_bytes(2, "big")))  # a command
            plant.send(can.Message(arbitration_id=0x0DF01000, data=k.to_bytes(2, "big")))  # the tick
        got = []
        for _ in range(2 * n):
            m = other.recv(TIMEOUT)
            assert m is not None, f"{len(got)} of {2 * n} frames came"
            got.append((m.arbitration_id, int.from_bytes(m.data, "big")))
        expected = [(aid, k) for k in range(n) for aid in (0x19F10100, 0x0DF01000)]
        reversed_pairs = sum(1 for k in range(n) if got.index((0x0DF01000, k)) < got.index((0x19F10100, k)))
        assert reversed_pairs == 0, f"{reversed_pairs} of {n} ticks arrived before their command"
        assert got == expected
        # the two handles of the process hear each other (as two sessions did), and not themselves
        heard_by_plant = [plant.recv(TIMEOUT) for _ in range(n)]
        assert [int.from_bytes(m.data, "big") for m in heard_by_plant] == list(range(n))
        assert {m.arbitration_id for m in heard_by_plant} == {0x19F10100}
        assert {panel.recv(TIMEOUT).arbitration_id for _ in range(n)} == {0x0DF01000}
        assert plant.recv(0.05) is None and panel.recv(0.05) is None
    finally:
        for bus in (plant, panel, other):
            bus.shutdown()


def test_shared_session_closes_with_its_last_handle_and_hands_held_bursts_over():
    ep = endpoint()
    a = ZenohBus("sh", endpoint=ep)
    b = ZenohBus("sh", endpoint=ep)
    c = ZenohBus("other-channel", endpoint=ep)
    try:
        assert a._session is b._session is c._session and a._shared.refs == 3
        a.hold()
        a.send(can.Message(arbitration_id=0x100, data=b"\x01"))
        a.send(can.Message(arbitration_id=0x101, data=b"\x02"))
        assert b.recv(0.05) is None  # held: nothing has left yet
        a.flush()
        assert [b.recv(TIMEOUT).arbitration_id for _ in range(2)] == [0x100, 0x101]
        assert c.recv(0.05) is None  # another channel is another key
        shared = a._shared
        a.shutdown()
        b.shutdown()
        assert shared.refs == 1 and c.wait_for_receivers(0.05) is False
    finally:
        for bus in (a, b, c):
            bus.shutdown()
    assert shared.refs == 0
    # a new handle opens a new session (the old one is closed)
    d = ZenohBus("sh", endpoint=ep)
    try:
        assert d._shared is not shared and d.link.mode == "router"
    finally:
        d.shutdown()
    with pytest.raises(can.CanInitializationError, match="session"):
        ZenohBus("sh", endpoint=ep, session="bogus")


def test_port_zero_listens_on_a_port_the_system_picks():
    a = ZenohBus("p0", endpoint="tcp/127.0.0.1:0")
    b = None
    try:
        assert a.link.mode == "router" and len(a.link.listen) == 1
        host, port = a.link.listen[0].rsplit(":", 1)
        assert host == "tcp/127.0.0.1" and int(port) > 0  # the port as bound, not 0
        b = ZenohBus("p0", connect=a.link.listen[0], session="own")
        assert b.wait_for_receivers(TIMEOUT)
        b.send(can.Message(arbitration_id=0x10, data=b"\x10"))
        assert a.recv(TIMEOUT) is not None
        # a second auto handle of the process shares the session (and so the port)
        c = ZenohBus("p0", endpoint="tcp/127.0.0.1:0")
        assert c._session is a._session and c.link == a.link
        c.shutdown()
    finally:
        a.shutdown()
        if b is not None:
            b.shutdown()


def test_standalone_router_takes_sigterm_from_before_it_says_it_is_up(monkeypatch, capsys):
    """The router's SIGTERM handler is in place before its "up" line: a test that signals as soon as it has
    read the line got the router killed by the signal (exit -15) when the router was descheduled between
    printing and installing the handler (seen once under stress-ng)."""
    from bus.transports import zenoh_router

    printed_before: list[str] = []

    def fake_signal(signum, handler):
        printed_before.append(capsys.readouterr().out)
        handler(signum, None)  # the SIGTERM arrives at once: the router must still stop cleanly

    monkeypatch.setattr(zenoh_router.signal, "signal", fake_signal)
    assert zenoh_router.main(["--listen", endpoint(), "--json"]) == 0
    assert printed_before == [""], "the router said it was up before it could take a SIGTERM"
    assert json.loads(capsys.readouterr().out)["listen"]


def test_received_frames_are_the_messages_pythoncan_builds_and_recv_keeps_its_contract(pair, caplog):
    """The receive path's light `Message` (`_rx_message`) equals python-can's constructor slot for slot, and
    `ZenohBus.recv` without filters (its own loop, not `BusABC.recv`'s) gives the same frames in order,
    honours the timeout, logs at python-can's level 9 when asked, and with filters is python-can's own."""
    import logging

    from bus.transports import zenoh_bus

    for data in (b"", b"\x07", bytes(range(8))):
        ref = can.Message(timestamp=4.5, arbitration_id=0x09F11210, is_extended_id=True, dlc=len(data),
                          data=data, channel="t", is_rx=True, check=False)
        m = zenoh_bus._rx_message(4.5, 0x09F11210, data, "t")
        assert type(m) is can.Message and isinstance(m.data, bytearray)
        for slot in ref.__slots__:
            if slot != "__weakref__":
                assert getattr(m, slot) == getattr(ref, slot), slot
    a, b = pair
    a.hold()
    for i in range(3):
        a.send(can.Message(arbitration_id=0x09F10100 + i, data=bytes([i] * 3)))
    a.flush()
    with caplog.at_level(9, logger="can.bus"):
        got = [b.recv(TIMEOUT) for _ in range(3)]
    assert [m.arbitration_id for m in got] == [0x09F10100, 0x09F10101, 0x09F10102]
    assert sum("Received" in r.getMessage() for r in caplog.records) == 3
    t0 = time.monotonic()
    assert b.recv(0.2) is None and time.monotonic() - t0 >= 0.19
    assert b.recv(0) is None
    b.set_filters([{"can_id": 0x09F10101, "can_mask": 0x1FFFFFFF, "extended": True}])
    a.hold()
    for i in range(3):
        a.send(can.Message(arbitration_id=0x09F10100 + i, data=b""))
    a.flush()
    assert b.recv(TIMEOUT).arbitration_id == 0x09F10101 and b.recv(0.1) is None
    caplog.set_level(logging.WARNING)


def test_send_frame_sends_the_bytes_of_send_and_recv_sample_gives_a_sample_with_its_arrival(pair):
    """`send_frame(aid, data)` (no `can.Message`) puts the same sample bytes as `send` of that frame, held
    by `hold()` alike; `recv_sample` gives a sample's bytes with the arrival time `recv` stamps."""
    a, b = pair
    frames = [(0x09F11210, bytes(range(8))), (0x1DEFFF0A, b""), (0x0DF11A14, b"\x05\x06")]
    a.hold()
    for aid, data in frames:
        a.send(can.Message(arbitration_id=aid, data=data))
    by_message = b"".join(a._held)
    a._held = []
    for aid, data in frames:
        assert a.send_frame(aid, data) is True
    assert b"".join(a._held) == by_message
    a.flush()
    assert a.stats["tx"] == 3 and a.stats["tx_samples"] == 1
    got = b.recv_sample(TIMEOUT)
    assert got is not None and got[1] == by_message and abs(got[0] - time.time()) < 60
    assert b.stats["rx_packed"] == 1 and b.recv_sample(0.05) is None
    a.send_frame(*frames[0])  # not held: a sample by itself
    m = b.recv(TIMEOUT)
    assert (m.arbitration_id, bytes(m.data), m.is_extended_id) == (frames[0][0], frames[0][1], True)
    # the rest of a sample `recv` took apart comes back packed, stamped with its arrival
    a.hold()
    for aid, data in frames:
        a.send_frame(aid, data)
    a.flush()
    first = b.recv(TIMEOUT)
    t, rest = b.recv_sample(TIMEOUT)
    assert first.arbitration_id == frames[0][0] and t == first.timestamp
    assert rest == by_message[len(pack_frame(first)):]
    assert b.rx_channel == "t"
    own = ZenohBus("t", listen=endpoint(), receive_own_messages=True)
    try:
        assert own.send_frame(*frames[0]) is False  # its own frames come back as Messages: send() them
    finally:
        own.shutdown()
    own.shutdown()
    with pytest.raises(can.CanOperationError):
        own.send_frame(*frames[0])
    with pytest.raises(can.CanOperationError):
        own.recv_sample(0.0)
