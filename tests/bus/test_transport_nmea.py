"""NMEA 0183 ports: a round trip on each kind, whole lines only, bad bytes counted, bad specs refused."""

from __future__ import annotations

import os
import socket
import time

import pytest

from bus.transports.nmea_ports import (
    LineAssembler,
    LocalPort,
    NmeaPort,
    PortClosedError,
    PtyPort,
    SerialPort,
    TcpClientPort,
    TcpServerPort,
    UdpListenerPort,
    UdpTalkerPort,
    ZenohPort,
    open_port,
    parse_nmea_spec,
)
from bus.transports.pty_pair import PtyPair

HDT = "$HEHDT,274.07,T*1B"
ROT = "$HEROT,-3.4,A*1E"
TIMEOUT = 3.0


def free_port(kind: int = socket.SOCK_STREAM) -> int:
    with socket.socket(socket.AF_INET, kind) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def recv_n(port: NmeaPort, n: int, timeout: float = TIMEOUT) -> list[str]:
    lines: list[str] = []
    deadline = time.monotonic() + timeout
    while len(lines) < n and time.monotonic() < deadline:
        lines += port.recv_lines(timeout=0.2)
    return lines


def round_trip(a: NmeaPort, b: NmeaPort) -> None:
    """a sends two lines to b, b answers one (the second side learns the first from its traffic)."""
    a.send_line(HDT)
    a.send_line(ROT + "\r\n")
    assert recv_n(b, 2) == [HDT, ROT]
    b.send_line("$APHTD,V,,,,,,,,,,,,,,A,A,A,274.1*00")
    assert recv_n(a, 1) == ["$APHTD,V,,,,,,,,,,,,,,A,A,A,274.1*00"]
    assert a.stats["tx_lines"] == 2 and b.stats["rx_lines"] == 2
    assert a.stats["tx_bytes"] == len(HDT) + len(ROT) + 4


def test_udp_talker_and_listener():
    listener = open_port("udp-listen:127.0.0.1:0")
    assert isinstance(listener, UdpListenerPort)
    host, port = listener.address
    talker = open_port(f"udp:{host}:{port}")
    assert isinstance(talker, UdpTalkerPort)
    with listener, talker:
        assert listener.recv_lines() == []
        listener.send_line(HDT)  # nobody has talked yet: dropped, counted
        assert listener.stats["tx_dropped"] == 1
        round_trip(talker, listener)


def test_udp_datagram_without_crlf_and_several_sentences():
    with UdpListenerPort("127.0.0.1", 0) as listener, socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.sendto(f"{HDT}\r\n{ROT}".encode(), listener.address)
        assert recv_n(listener, 2) == [HDT, ROT]


def test_udp_talker_to_nobody_does_not_raise():
    with open_port(f"udp:127.0.0.1:{free_port(socket.SOCK_DGRAM)}") as talker:
        for _ in range(3):
            talker.send_line(HDT)
            assert talker.recv_lines(timeout=0.05) == []


def test_bind_option_takes_the_other_side():
    port = free_port()
    with open_port(f"tcp:127.0.0.1:{port}", bind=True) as server:
        assert isinstance(server, TcpServerPort)
    with open_port("udp:127.0.0.1:0", bind=True) as lis:
        assert isinstance(lis, UdpListenerPort)


def test_tcp_client_and_server():
    server = open_port("tcp-server:127.0.0.1:0")
    assert isinstance(server, TcpServerPort)
    client = open_port(f"tcp:127.0.0.1:{server.address[1]}")
    assert isinstance(client, TcpClientPort)
    with server, client:
        assert client.connected
        assert server.wait_for_client(TIMEOUT)
        round_trip(client, server)


def test_tcp_stream_split_lines_and_reconnect():
    with TcpServerPort("127.0.0.1", 0) as server:
        raw = socket.create_connection(server.address, timeout=TIMEOUT)
        assert server.wait_for_client(TIMEOUT)
        data = f"{HDT}\r\n{ROT}\r\n".encode()
        raw.sendall(data[:7])
        assert server.recv_lines(timeout=0.1) == []  # never half a sentence
        raw.sendall(data[7:25])
        assert recv_n(server, 1) == [HDT]
        raw.sendall(data[25:] + b"$GPRMC,trunc")
        assert recv_n(server, 1) == [ROT]
        raw.close()
        deadline = time.monotonic() + TIMEOUT
        while server.clients and time.monotonic() < deadline:
            server.recv_lines(timeout=0.05)
        assert not server.clients and server.stats["rx_truncated"] == 1


def test_tcp_client_without_server_drops_and_reconnects_later():
    port = free_port()
    client = TcpClientPort("127.0.0.1", port, retry_interval=0.05, connect_timeout=0.2)
    with client:
        assert not client.connected
        client.send_line(HDT)
        assert client.stats["tx_dropped"] == 1
        with TcpServerPort("127.0.0.1", port) as server:
            # the client tries again once its retry interval has passed: send until it has (a deadline)
            deadline = time.monotonic() + TIMEOUT
            client.send_line(HDT)
            while not client.connected and time.monotonic() < deadline:
                time.sleep(0.01)
                client.send_line(HDT)
            assert client.connected
            assert recv_n(server, 1) == [HDT]


def test_serial_loop_url():
    with open_port("serial:loop://:38400") as port:
        assert isinstance(port, SerialPort) and port.baud == 38400
        port.send_line(HDT)
        assert recv_n(port, 1) == [HDT]


def test_pty_port_and_serial_on_its_slave():
    with open_port("pty") as pty_port:
        assert isinstance(pty_port, PtyPort)
        assert pty_port.names[1] == pty_port.device and os.path.exists(pty_port.device)
        with open_port(f"serial:{pty_port.device}:4800") as ser:
            round_trip(pty_port, ser)


def test_pty_pair_joins_two_serial_ports():
    with PtyPair() as pair:
        a_dev, b_dev = pair.ends
        with open_port(f"serial:{a_dev}") as a, open_port(f"serial:{b_dev}:38400") as b:
            round_trip(a, b)
        assert pair.bytes_relayed[0] > 0 and pair.bytes_relayed[1] > 0
    pair.close()  # idempotent


@pytest.mark.parametrize("session", ["own", "shared"])
def test_zenoh_ports(session):
    ep = f"tcp/127.0.0.1:{free_port()}"
    a = open_port(f"zenoh:{ep}", name="n0183test", session=session)
    b = open_port(f"zenoh:{ep}", name="n0183test", session=session)
    assert isinstance(a, ZenohPort) and isinstance(b, ZenohPort)
    with a, b:
        # own sessions stand for two processes; shared: one session, the lines handed over in-process
        assert a.link.mode == "router" and b.link.mode == ("client" if session == "own" else "router")
        assert (a._session is b._session) == (session == "shared")
        assert a.wait_for_receivers(TIMEOUT) and b.wait_for_receivers(TIMEOUT)
        round_trip(a, b)
        assert a.recv_lines(timeout=0.1) == []  # own lines are not echoed


def test_local_ports_deterministic():
    a, b, c = LocalPort("t1"), LocalPort("t1"), LocalPort("t2")
    try:
        a.send_line(HDT)
        assert b.recv_lines(timeout=5.0) == [HDT]  # never waits, nothing was lost
        assert a.recv_lines() == [] and c.recv_lines() == []
        b.send_line(ROT)
        assert a.recv_lines() == [ROT]
        a.send_bytes(b"$HEHDT,1")
        assert b.recv_lines() == []
        a.send_bytes(b"00.0,T*2B\r\n")
        assert b.recv_lines() == ["$HEHDT,100.0,T*2B"]
    finally:
        for p in (a, b, c):
            p.close()
            p.close()
    with pytest.raises(PortClosedError):
        a.send_line(HDT)
    with pytest.raises(PortClosedError):
        a.recv_lines()
    lonely = open_port("local:alone")
    lonely.send_line(HDT)
    assert lonely.stats["tx_dropped"] == 1
    lonely.close()


def test_garbage_and_overlong_lines_counted():
    stats = {k: 0 for k in ("rx_bytes", "rx_lines", "rx_overlong", "rx_non_ascii", "rx_truncated")}
    asm = LineAssembler(stats, max_line=100)
    out = asm.feed(b"\xff\xfe$HEHDT,\x00\x80*00\r\n")
    assert len(out) == 1 and "\ufffd" in out[0] and stats["rx_non_ascii"] == 1
    assert asm.feed(b"A" * 60) == []
    assert asm.feed(b"B" * 60) == []  # over 100 without an end: discarded
    assert asm.feed(b"C" * 10 + b"\r\n" + HDT.encode() + b"\r\n") == [HDT]
    assert stats["rx_overlong"] == 1
    assert asm.feed(b"D" * 150 + b"\n\n\r\n") == []
    assert stats["rx_overlong"] == 2 and stats["rx_lines"] == 2


def test_send_line_rejects_embedded_newlines_and_replaces_non_ascii():
    a, b = LocalPort("t3"), LocalPort("t3")
    with a, b:
        with pytest.raises(ValueError):
            a.send_line("$HEHDT\r\n$HEROT")
        a.send_line("$HEHDT,12°,T*00")
        assert b.recv_lines() == ["$HEHDT,12?,T*00"]


@pytest.mark.parametrize(
    "spec, kind",
    [("udp", "udp"), ("udp:127.0.0.1:10110", "udp"), ("udp-listen::10111", "udp-listen"),
     ("tcp:[::1]:2000", "tcp"), ("tcp-server:0.0.0.0:10110", "tcp-server"),
     ("serial:/dev/ttyUSB0", "serial"), ("serial:/dev/ttyS1:38400", "serial"), ("pty", "pty"),
     ("zenoh", "zenoh"), ("zenoh:tcp/127.0.0.1:7447", "zenoh"), ("local:stand", "local")],
)
def test_good_specs(spec, kind):
    s = parse_nmea_spec(spec)
    assert s.kind == kind


def test_spec_details():
    assert parse_nmea_spec("udp").port == 10110 and parse_nmea_spec("udp").host == "127.0.0.1"
    assert parse_nmea_spec("serial:/dev/ttyS1:38400").baud == 38400
    assert parse_nmea_spec("serial:/dev/ttyS1").baud == 4800
    assert parse_nmea_spec("tcp:[::1]:2000").host == "::1"
    assert parse_nmea_spec("zenoh:tcp/127.0.0.1:7447").endpoint == "tcp/127.0.0.1:7447"


@pytest.mark.parametrize(
    "spec, words",
    [("", "empty"), ("bogus:1", "unknown"), ("udp:host:port", "HOST:PORT"), ("udp:1.2.3.4:70000", "range"),
     ("serial:", "DEVICE"), ("serial:/dev/ttyS0:1234", "baud"), ("pty:x", "no argument"),
     ("local:", "NAME"), ("local:a/b", "NAME"), ("zenoh:nonsense", "endpoint")],
)
def test_bad_specs_one_line_value_errors(spec, words):
    with pytest.raises(ValueError, match=words) as err:
        open_port(spec)
    assert "\n" not in str(err.value)


def test_unopenable_ports_raise_oserror():
    with pytest.raises(ConnectionError):
        open_port("serial:/dev/does-not-exist-nmea")
    with TcpServerPort("127.0.0.1", 0) as server:
        with pytest.raises(OSError):
            open_port(f"tcp-server:127.0.0.1:{server.address[1]}")


def test_peer_specs_open_the_other_side():
    with open_port("tcp-server:127.0.0.1:0") as server:
        spec = server.peer_spec()
        assert spec == f"tcp:127.0.0.1:{server.address[1]}"
        with open_port(spec) as client:
            assert client.peer_spec() == f"tcp-server:127.0.0.1:{server.address[1]}"
            assert server.wait_for_client(TIMEOUT)
            round_trip(client, server)
    with open_port("udp-listen:127.0.0.1:0") as lis, open_port(lis.peer_spec()) as talker:
        round_trip(talker, lis)
    with open_port("pty") as pty_port, open_port(pty_port.peer_spec()) as ser:
        round_trip(pty_port, ser)
    with open_port("local:peer") as a, open_port(a.peer_spec()) as b:
        round_trip(a, b)
    try:
        v6 = UdpTalkerPort("::1", 10110)
    except OSError:  # pragma: no cover - no IPv6 loopback here
        return
    with v6:
        assert parse_nmea_spec(v6.peer_spec()).host == "::1"


def test_udp_send_lines_batches_whole_sentences_into_datagrams():
    """send_lines: a tick's sentences in one datagram (up to MAX_UDP_BATCH bytes, whole sentences only);
    the reader gets every line in order; other kinds send them one by one."""
    from bus.transports.nmea_ports import MAX_UDP_BATCH

    raw = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    raw.bind(("127.0.0.1", 0))
    raw.settimeout(TIMEOUT)
    talker = UdpTalkerPort("127.0.0.1", raw.getsockname()[1])
    try:
        talker.send_lines([HDT, ROT, "$PSSTK,7*54"])
        assert raw.recv(65535) == f"{HDT}\r\n{ROT}\r\n$PSSTK,7*54\r\n".encode()
        assert talker.stats["tx_lines"] == 3
        many = [HDT] * (2 * MAX_UDP_BATCH // (len(HDT) + 2) + 3)
        talker.send_lines(many)
        got: list[bytes] = []
        while sum(d.count(b"\n") for d in got) < len(many):
            got.append(raw.recv(65535))
        assert len(got) == 3 and all(len(d) <= MAX_UDP_BATCH and d.endswith(b"\r\n") for d in got)
        assert b"".join(got) == b"".join(f"{x}\r\n".encode() for x in many)
        talker.send_lines([])
        assert talker.stats["tx_lines"] == 3 + len(many)
    finally:
        talker.close()
        raw.close()
    listener = open_port("udp-listen:127.0.0.1:0")
    talker = open_port(listener.peer_spec())
    try:
        talker.send_lines([HDT, ROT])
        talker.send_line(HDT)
        assert recv_n(listener, 3) == [HDT, ROT, HDT]
        assert listener.stats["rx_lines"] == 3
    finally:
        talker.close()
        listener.close()
    a, b = LocalPort("batch"), LocalPort("batch")
    a.send_lines([HDT, ROT])
    assert b.recv_lines() == [HDT, ROT]
