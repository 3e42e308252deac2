"""NMEA 0183 ports: whole lines in and out over UDP, TCP, serial lines, ptys, Zenoh or in-process queues.

One module per transport, as python-can's ``interfaces/``: `base` (the `NmeaPort` base class, the line
assembler, the defaults), `udp`, `tcp`, `serial_port`, `pty_port`, `zenoh_port`, `local`, and `spec`
(`parse_nmea_spec`, `open_port`), and `lines` (`LinePort`, `open_line_port`: the nodes' line interface over
a port). Every public name is importable from here, ``bus.transports.nmea_ports``.

Every port has the same small API:

* ``send_line(line: str)``: writes one sentence and adds CR LF (a trailing CR/LF in ``line`` is stripped
  first; a CR or LF inside it is a caller's bug: ValueError). Characters that are not ASCII go out as ``?``.
  A line that cannot be sent (no peer, connection down, write error) is dropped and counted.
* ``send_lines(lines)``: the same for several sentences in order; a UDP port puts them into as few
  datagrams as it can (at most `MAX_UDP_BATCH` bytes each, whole sentences only: a reader splits a
  datagram into its lines), the other kinds send them one by one as ``send_line`` does.
* ``recv_lines(timeout=0.0) -> list[str]``: the whole lines received so far (without CR LF, blank lines
  skipped), waiting up to ``timeout`` seconds for the first one. Never a split sentence: a partial line
  stays buffered until its end arrives; a line longer than ``max_line`` bytes is discarded and counted in
  ``stats["rx_overlong"]``. Bytes that are not ASCII are decoded as U+FFFD (``errors="replace"``) and the
  line is counted in ``stats["rx_non_ascii"]``; the sentence parser then rejects it (checksum) and counts it.
* ``close()`` (idempotent; ports are context managers), ``stats`` (a dict of counters), ``describe()``.

Port specs (`parse_nmea_spec`, `open_port`):

* ``udp[:HOST[:PORT]]``: talker. Sends datagrams to HOST:PORT (default 127.0.0.1:10110, where OpenCPN and
  Signal K listen) from an ephemeral local port, and receives what the listener sends back to that port.
  Binds nothing on HOST:PORT.
* ``udp-listen[:HOST[:PORT]]``: listener. Binds HOST:PORT and receives; sends to every address a datagram
  came from (up to 16 peers). In a stand the autopilot (the receiver of heading and speed) listens and the
  plant talks.
* ``tcp[:HOST[:PORT]]``: client. Connects to a TCP server (reconnects by itself, every second at most).
* ``tcp-server[:HOST[:PORT]]``: server. Binds HOST:PORT, accepts any number of clients, sends to all.
* ``serial:DEVICE[:BAUD]``: pyserial (a device path or a pyserial URL such as ``loop://``); 4800 baud by
  default; 4800, 9600, 19200, 38400, 57600 and 115200 accepted.
* ``pty``: a new pseudo-terminal. This port holds its master side; another program opens ``port.device``
  (the slave, e.g. ``/dev/pts/5``) as ``serial:/dev/pts/5``. For two external programs use
  `bus.transports.pty_pair.PtyPair` (a virtual null-modem cable).
* ``zenoh[:ENDPOINT]``: one Zenoh sample per line on key ``stand/nmea0183/<name>`` (``name`` keyword,
  default ``nmea0``); the session as for the CAN bus (`bus.transports.zenoh_config`).
* ``local:NAME``: in-process, deterministic, no threads. Every other local port of that NAME gets the line;
  ``recv_lines`` never waits (nothing else could fill it meanwhile).

``open_port(spec, bind=True)`` turns ``udp`` into ``udp-listen`` and ``tcp`` into ``tcp-server``, so that
two nodes given the same ``--nmea`` spec can take the two sides. No port uses threads except Zenoh (its own
callback thread, handed over through a queue) and the optional `PtyPair` relay.
"""

from __future__ import annotations

from bus.transports.nmea_ports.base import (
    BAUD_RATES,
    DEFAULT_BAUD,
    DEFAULT_HOST,
    DEFAULT_MAX_LINE,
    DEFAULT_PORT,
    DEFAULT_ZENOH_NAME,
    DEFAULT_ZENOH_PREFIX,
    MAX_UDP_BATCH,
    MAX_UDP_PEERS,
    LineAssembler,
    NmeaPort,
    PortClosedError,
    encode_line,
)
from bus.transports.nmea_ports.lines import LinePort, open_line_port
from bus.transports.nmea_ports.local import LocalPort
from bus.transports.nmea_ports.pty_port import PtyPort
from bus.transports.nmea_ports.serial_port import SerialPort
from bus.transports.nmea_ports.spec import KINDS, NmeaSpec, open_port, parse_nmea_spec
from bus.transports.nmea_ports.tcp import TcpClientPort, TcpServerPort
from bus.transports.nmea_ports.udp import UdpListenerPort, UdpTalkerPort
from bus.transports.nmea_ports.zenoh_port import ZenohPort

__all__ = [
    "BAUD_RATES",
    "DEFAULT_BAUD",
    "DEFAULT_HOST",
    "DEFAULT_MAX_LINE",
    "DEFAULT_PORT",
    "DEFAULT_ZENOH_NAME",
    "DEFAULT_ZENOH_PREFIX",
    "KINDS",
    "MAX_UDP_BATCH",
    "MAX_UDP_PEERS",
    "LineAssembler",
    "LinePort",
    "LocalPort",
    "NmeaPort",
    "NmeaSpec",
    "PortClosedError",
    "PtyPort",
    "SerialPort",
    "TcpClientPort",
    "TcpServerPort",
    "UdpListenerPort",
    "UdpTalkerPort",
    "ZenohPort",
    "encode_line",
    "open_line_port",
    "open_port",
    "parse_nmea_spec",
]
