"""Processor in the loop: the firmware image (firmware/c: the node in C on the board support of
`firmware/c/board/mps2_an386/`) on QEMU's mps2-an386 Cortex-M4, on a python-can bus through SLCAN.

What runs where::

    this process                                     qemu-system-arm -M mps2-an386 (the MCU)
    python-can bus (--can: zenoh, socketcan, ...)    firmware/c/build/pil/autopilot.elf
        ^  Bridge: two threads copy every frame          ^ board/slcan.c: Lawicel S5/O/C/V/N/F/T
        v                                                 v CMSDK UART0 (receive interrupt, rings)
    python-can `slcan` on socket://127.0.0.1:PORT  <-- TCP (-serial tcp:...,server=on,nodelay=on) -->

The host side is python-can's own `slcan` interface (pyserial's `socket://`), exactly what a CANable or
USBtin adapter is opened with; the stand talks to the MCU as it would to a USB-CAN adapter. In lockstep
the MCU steps on each System Time 126992 that the bridge carries to it, as the Python node does.

`Mcu(image, args)` starts QEMU on a free port and opens the SLCAN bus; `Mcu.close()` closes the channel
(the board then prints its counters on QEMU's stdout: `pil-board: {...}` and `pil-app: {...}`), stops
QEMU and returns them. `Bridge(mcu.bus, bus)` forwards both ways. `autopilot pil` (`run_cli`) is the
command line: `autopilot run`'s options that the MCU takes, the MCU on the bus named by `--can`."""

from __future__ import annotations

import argparse
import fcntl
import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import threading
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import can

from bus.cli_common import UsageError, can_open_error, number, print_json
from bus.n2k import ids

C_DIR = Path(__file__).resolve().parent / "c"
BUILD = C_DIR / "build"
IMAGE = BUILD / "pil" / "autopilot.elf"  # make pil: the node (app/) on the board
STUB = BUILD / "pil" / "stub.elf"  # make pil-stub: the board with board/stub_app.c (echo + heartbeat)
TARGETS = {IMAGE: "pil", STUB: "pil-stub"}

#: the tools and the Debian package that has each
TOOLS = {"qemu-system-arm": "qemu-system-arm", "arm-none-eabi-gcc": "gcc-arm-none-eabi", "make": "make"}
#: one mps2-an386 SysTick count is this many instructions under `-icount shift=0` (1 ns per instruction,
#: SysTick at 25 MHz)
INSTRUCTIONS_PER_COUNT = 40
SYSTEM_TIME = 126992
#: the PDU2 PGNs the firmware reads (firmware/c/app/ap_app_int.h): with every PDU1 frame (address claims,
#: ISO requests and acknowledgements, group functions) what the bridge passes to the MCU, as the stand's
#: in-process handles filter (stand/rig.py `_ACCEPT`) and a CAN controller's acceptance filters would: the
#: serial line carries what the node needs, not the GNSS's fast packets
MCU_PGNS = frozenset({126992, 127237, 127245, 127250, 127251, 128259, 129283, 129284, 129285, 65301})


#: the mps2-an386 board's counters, in the order it prints them on the SLCAN close (board.c slcan_on_close)
BOARD_COUNTERS = ("busy_counts", "max_wake_counts", "counts_per_ms", "wakes", "timer_ticks", "rx_frames",
                  "tx_frames", "rx_dropped", "tx_dropped", "not_extended", "bad_lines", "uart_overruns",
                  "nv_writes", "app_ticks")


def app_counter_names(n: int) -> list[str]:
    """The names of the C node's n counters, in the order of AP_APP_COUNTERS (firmware/c/app/ap_app.h; the
    NMEA 0183 port's among them when the image has the port, AP_N0183): ValueError when neither count is n."""
    import re

    text = (C_DIR / "app" / "ap_app.h").read_text()
    pair = re.compile(r'X\((\w+), "([^"]+)"\)')
    at = text.index("#define AP_N0183_COUNTERS(X)")
    port = [m[1] for m in pair.findall(text[at:text.index("#else", at)])]
    body = text[text.index("#define AP_APP_COUNTERS(X)"):text.index("#define AP_APP_COUNTER_ENUM")]
    head, tail = ([m[1] for m in pair.findall(part)] for part in body.split("AP_N0183_COUNTERS(X)"))
    names = head, port, tail
    for with_port in (False, True):
        got = head + (port if with_port else []) + tail
        if len(got) == n:
            return got
    raise ValueError(f"{n} counters: not the C node's ({len(names[0]) + len(names[2])} or "
                     f"{sum(map(len, names))})")


class PilError(Exception):
    """The image cannot be built or run here (one line: what is missing and how to get it)."""


def check_tools(build: bool = True) -> None:
    """Raise PilError naming the Debian package of the first missing tool (the compiler only when
    `build`)."""
    for tool, package in TOOLS.items():
        if not build and tool != "qemu-system-arm":
            continue
        if shutil.which(tool) is None:
            raise PilError(f"{tool} not found: install the Debian package {package} "
                           f"(apt-get install {package})")


def build(image: Path = IMAGE) -> Path:
    """The image, built (or brought up to date) by `make -C firmware/c pil|pil-stub` under a file lock.
    Raises PilError."""
    target = TARGETS.get(image)
    if target is None:  # an image of the user's: used as it is
        if not image.is_file():
            raise PilError(f"{image}: no such image")
        with open(image, "rb") as fh:
            if fh.read(4) != b"\x7fELF":
                raise PilError(f"{image}: not an ELF image (make -C firmware/c pil builds one)")
        check_tools(build=False)
        return image
    check_tools()
    BUILD.mkdir(parents=True, exist_ok=True)
    with open(BUILD / ".lock-pil", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        proc = subprocess.run(["make", "-s", "-C", str(C_DIR), target], capture_output=True, text=True,
                              check=False)
    if proc.returncode != 0:
        last = (proc.stderr or proc.stdout).strip().splitlines()
        raise PilError(f"make {target} failed: {last[-1] if last else 'no output'}")
    return image


def free_port() -> int:
    with socket.socket() as so:
        so.bind(("127.0.0.1", 0))
        return int(so.getsockname()[1])


def mcu_args(clock: str = "realtime", address: int | None = None, unique: int | None = None,
             accept_from: Sequence[str] = (), nv: str | Path | None = None,
             nv_tear: int | None = None, n0183: bool = False) -> list[str]:
    """The image's command line (board/mps2_an386/board.c: semihosting, from QEMU's -append); `n0183`:
    heading, rate of turn and speed from NMEA 0183 on UART1 (`Mcu(nmea=True)`), in lockstep with the
    `$PSSTK` marker wait (the Python node's --marker)."""
    args = ["--clock", clock]
    if n0183:
        args += ["--n0183", "on"] + (["--marker", "on"] if clock == "lockstep" else [])
    if address is not None:
        args += ["--address", str(address)]
    if unique is not None:
        args += ["--unique", f"0x{unique:X}"]
    for a in accept_from:
        args += ["--accept-from", a]
    if nv is not None:
        args += ["--nv", str(Path(nv).resolve())]
    if nv_tear is not None:
        args += ["--nv-tear", str(nv_tear)]
    for a in args:
        if any(c.isspace() for c in a):
            raise PilError(f"{a!r}: the image's command line takes no spaces (a path without them)")
    if len(" ".join(args)) > 200:
        raise PilError("the image's command line is longer than 200 characters (a shorter --settings path)")
    return args


class Mcu:
    """QEMU mps2-an386 running `image`, its UART0 on a TCP port, opened as python-can's `slcan` bus
    (`.bus`). `icount=True` runs QEMU with `-icount shift=0` (an instruction per nanosecond of virtual
    time: the board's SysTick counts instructions / 40)."""

    def __init__(self, image: Path = IMAGE, args: Sequence[str] = (), icount: bool = False,
                 timeout: float = 60.0, nodelay: bool = True, qemu_extra: Sequence[str] = (),
                 host_nodelay: bool = True, single_thread: bool = True, nmea: bool = False) -> None:
        self.image = image
        self.host_nodelay = host_nodelay
        self.port = free_port()
        #: UART1 (QEMU's second -serial): NMEA 0183 lines in (`send_lines`), the image's --n0183 on
        self.nmea_port = free_port() if nmea else None
        self.nmea: socket.socket | None = None
        cmd = ["qemu-system-arm", "-M", "mps2-an386", "-display", "none", "-monitor", "none",
               # semihosting's console on a stdio chardev: unbuffered (QEMU's own stdout is a buffered pipe)
               "-chardev", "stdio,id=semihost,signal=off",
               "-semihosting-config", "enable=on,target=native,chardev=semihost",
               # nodelay: the UART writes a byte at a time; Nagle's wait for the ack would add 40 ms a line
               "-serial",
               f"tcp:127.0.0.1:{self.port},server=on,wait=off,nodelay={'on' if nodelay else 'off'}",
               "-kernel", str(image), "-append", " ".join(args)]
        if self.nmea_port is not None:
            cmd += ["-serial", f"tcp:127.0.0.1:{self.nmea_port},server=on,wait=off,nodelay=on"]
        # one TCG thread for the one core: multi-threaded TCG hands the I/O lock between the vCPU and the main
        # loop once a byte of the line (bench/bench_pil.py: fewer ticks/s, more of QEMU's CPU a tick)
        if single_thread:
            cmd += ["-accel", "tcg,thread=single"]
        if icount:
            cmd += ["-icount", "shift=0"]
        cmd += list(qemu_extra)
        self.cmd = cmd
        self.proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                     stdin=subprocess.DEVNULL)
        self.lines: list[str] = []
        self._reader = threading.Thread(target=self._read_stdout, daemon=True)
        self._reader.start()
        self.bus: can.BusABC = self._open(timeout)
        self.closed = False
        if self.nmea_port is not None:
            deadline = time.monotonic() + timeout
            while self.nmea is None:
                try:
                    self.nmea = socket.create_connection(("127.0.0.1", self.nmea_port), timeout=5.0)
                    self.nmea.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
                except OSError as exc:
                    if time.monotonic() > deadline:
                        self.close()
                        raise PilError(f"the MCU's NMEA 0183 port 127.0.0.1:{self.nmea_port} did not open "
                                       f"within {timeout:g} s: {exc}") from None
                    time.sleep(0.05)

    def send_lines(self, lines: Sequence[str]) -> None:
        """NMEA 0183 sentences to UART1, each with CR LF, in one write."""
        if self.nmea is None:
            raise PilError("this MCU has no NMEA 0183 port (Mcu(nmea=True))")
        if lines:
            self.nmea.sendall("".join(f"{ln}\r\n" for ln in lines).encode("ascii", "replace"))

    def _read_stdout(self) -> None:
        assert self.proc.stdout is not None
        for raw in self.proc.stdout:
            self.lines.append(raw.decode(errors="replace").rstrip("\n"))

    def _open(self, timeout: float) -> can.BusABC:
        deadline = time.monotonic() + timeout
        while True:
            if self.proc.poll() is not None:
                err = self.proc.stderr.read().decode(errors="replace").strip() if self.proc.stderr else ""
                raise PilError(f"qemu-system-arm exited ({self.proc.returncode}): "
                               f"{err.splitlines()[-1] if err else 'no message'}")
            try:
                bus = can.Bus(interface="slcan", channel=f"socket://127.0.0.1:{self.port}",
                              bitrate=250000, sleep_after_open=0.05)
                if self.host_nodelay:
                    set_nodelay(bus)
                return bus
            except (OSError, can.CanError) as exc:
                if time.monotonic() > deadline:
                    self.proc.kill()
                    raise PilError(f"the MCU's serial port 127.0.0.1:{self.port} did not open within "
                                   f"{timeout:g} s: {exc}") from None
                time.sleep(0.05)

    def board_report(self, wait: float = 3.0) -> dict[str, Any]:
        """The board's and the application's counters, printed on the SLCAN close (wait for them); the
        image prints the application's as values in the order of its counters (no names in its flash):
        named here from firmware/c/app/ap_app.h (`app_counter_names`)."""
        deadline = time.monotonic() + wait
        out: dict[str, Any] = {}
        while time.monotonic() < deadline:
            for line in list(self.lines):
                for key in ("pil-board", "pil-app"):
                    if line.startswith(key + ": "):
                        try:
                            v = json.loads(line[len(key) + 2:])
                        except ValueError:
                            continue
                        if isinstance(v, list):
                            names = BOARD_COUNTERS if key == "pil-board" else app_counter_names(len(v))
                            v = dict(zip(names, v, strict=True))
                        out[key] = v
            if "pil-board" in out and ("pil-app" in out or self.image.name == STUB.name):
                break
            time.sleep(0.02)
        return out

    def close(self) -> dict[str, Any]:
        """Close the SLCAN channel (C), collect the counters, stop QEMU. Returns {"pil-board": {...},
        "pil-app": {...}, "exit": status} (the counters when the board printed them)."""
        if self.closed:
            return {}
        self.closed = True
        report: dict[str, Any] = {}
        if self.nmea is not None:
            self.nmea.close()
        try:
            # C on the line with the socket still open, the counters collected, then the socket closed:
            # python-can's shutdown writes C and closes at once, and a socket closed with unread bytes in
            # its receive queue (the MCU's frames, always in real time) resets the connection, so that
            # QEMU's queue loses the bytes the UART has not yet taken (a byte at a time: the C's CR)
            if not send_close(self.bus):
                self.bus.shutdown()
            report = self.board_report(10.0)  # a deadline: back at once when the counters are
            self.bus.shutdown()  # its C answered BEL: the line is closed already
        except (OSError, can.CanError):
            pass
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGTERM)
        try:
            self.proc.wait(5)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait(5)
        self._reader.join(2)
        report["exit"] = self.proc.returncode
        report["log"] = [ln for ln in self.lines
                         if not ln.startswith(("pil-board: {", "pil-app: {", "pil-board: [", "pil-app: ["))]
        return report

    def send_many(self, msgs: Sequence[can.Message]) -> None:
        """Send frames as python-can's slcan formats them, in one write to the line (`send_many`)."""
        send_many(self.bus, msgs)

    def __enter__(self) -> Mcu:
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()


def send_close(bus: can.BusABC) -> bool:
    """The SLCAN close (C) on python-can's slcan `bus`, its socket left open (Mcu.close). False: not an
    slcan bus (nothing sent)."""
    port = getattr(bus, "serialPortOrig", None)
    if port is None:
        return False
    with _send_lock:
        port.write(b"C\r")
        port.flush()
    return True


def set_nodelay(bus: can.BusABC) -> bool:
    """TCP_NODELAY on the host's end of the line (pyserial's `socket://` leaves Nagle on: a second line
    written before the first is acknowledged waits for the acknowledgement, which the MCU's side delays
    until it has something to send). True when set."""
    so = getattr(getattr(bus, "serialPortOrig", None), "_socket", None)
    if so is None:
        return False
    so.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
    return True


class _Collect:
    """Stands in for python-can's serial port while it formats frames: keeps what it writes."""

    def __init__(self, port: Any) -> None:
        self._port = port
        self.data = bytearray()

    def write(self, data: bytes) -> int:
        self.data += data
        return len(data)

    def flush(self) -> None:
        pass

    def __getattr__(self, name: str) -> Any:
        return getattr(self._port, name)


_send_lock = threading.Lock()


def send_many(bus: can.BusABC, msgs: Sequence[can.Message]) -> None:
    """Send `msgs` on python-can's slcan `bus` in one write to its port: python-can formats each line as
    `send` does, the lines go out together (one system call, one TCP segment instead of one a frame).
    Other buses: a send a frame."""
    port = getattr(bus, "serialPortOrig", None)
    if port is None or len(msgs) < 2:
        for m in msgs:
            bus.send(m)
        return
    with _send_lock:
        collect = _Collect(port)
        bus.serialPortOrig = collect  # type: ignore[attr-defined]
        try:
            for m in msgs:
                bus.send(m)
        finally:
            bus.serialPortOrig = port  # type: ignore[attr-defined]
        port.write(bytes(collect.data))
        port.flush()


#: frames the bridge writes to the MCU's line at once at most
BATCH_MAX = 32


class Bridge:
    """Every frame of `mcu` onto `bus`, and the frames of `bus` that pass the acceptance filter (every
    PDU1 frame and the PDU2 PGNs of `accept`; None: all) onto `mcu` (two threads), counted; the System
    Time frames carried to the MCU are counted too (the lockstep ticks) with the wall time of the last
    one."""

    def __init__(self, mcu: can.BusABC, bus: can.BusABC, accept: frozenset[int] | None = MCU_PGNS) -> None:
        self.mcu, self.bus = mcu, bus
        self.accept = accept
        self.to_bus = 0
        self.to_mcu = 0
        self.filtered = 0
        self.time_frames = 0
        self.errors = 0
        self.last_time_frame = time.monotonic()
        self._stop = threading.Event()
        self._threads = [threading.Thread(target=self._pump, args=(mcu, bus, True), daemon=True),
                         threading.Thread(target=self._pump, args=(bus, mcu, False), daemon=True)]
        for t in self._threads:
            t.start()

    def _pump(self, src: can.BusABC, dst: can.BusABC, from_mcu: bool) -> None:
        while not self._stop.is_set():
            try:
                msg = src.recv(0.05)
                got = [msg] if msg is not None else []
                # to the MCU: what the bus has ready goes in one write to the line (send_many)
                while not from_mcu and msg is not None and len(got) < BATCH_MAX:
                    msg = src.recv(0.0)
                    if msg is not None:
                        got.append(msg)
            except (can.CanError, OSError, ValueError):
                if self._stop.is_set():
                    return
                self.errors += 1
                continue
            out = []
            for m in got:
                if m.is_error_frame or m.is_remote_frame or not m.is_extended_id:
                    continue
                if not from_mcu and self.accept is not None:
                    pgn = ids.pgn_of(m.arbitration_id)
                    if not (ids.is_pdu1(pgn) or pgn in self.accept):
                        self.filtered += 1
                        continue
                out.append(can.Message(arbitration_id=m.arbitration_id, is_extended_id=True,
                                       data=bytes(m.data), timestamp=m.timestamp))
            if not out:
                continue
            try:
                if from_mcu:
                    for m in out:
                        dst.send(m)
                else:
                    send_many(dst, out)
            except (can.CanError, OSError):
                self.errors += 1
                continue
            if from_mcu:
                self.to_bus += len(out)
            else:
                self.to_mcu += len(out)
                times = sum(1 for m in out if ids.pgn_of(m.arbitration_id) == SYSTEM_TIME)
                if times:
                    self.time_frames += times
                    self.last_time_frame = time.monotonic()

    def stop(self) -> None:
        self._stop.set()
        for t in self._threads:
            t.join(2)


def summary(bridge: Bridge, report: dict[str, Any], wall: float) -> dict[str, Any]:
    """`autopilot pil --json`: the bridge's counts, the board's and the application's counters, and the
    instructions (under -icount: the board's busy SysTick counts x 40)."""
    board = report.get("pil-board") or {}
    app = report.get("pil-app") or {}
    out: dict[str, Any] = {"autopilot": "pil", "frames_to_mcu": bridge.to_mcu,
                           "frames_from_mcu": bridge.to_bus, "frames_filtered": bridge.filtered,
                           "time_frames": bridge.time_frames,
                           "bridge_errors": bridge.errors, "wall_s": round(wall, 3),
                           "ticks": app.get("node.ticks", board.get("app_ticks", 0)),
                           "board": board, "app": app, "qemu_exit": report.get("exit")}
    return out


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--can", default="zenoh", metavar="SPEC",
                   help="the bus the MCU's SLCAN line is put on: socketcan:vcan0 | zenoh[:ENDPOINT] "
                        "(default zenoh: tcp/127.0.0.1:7447, where `ship-plant run` meets it)")
    p.add_argument("--clock", choices=("lockstep", "realtime"), default="realtime",
                   help="realtime: the MCU steps on its SysTick every --ts (default); lockstep: one step "
                        "per System Time 126992 from a `ship-plant run --clock lockstep`")
    p.add_argument("--settings", metavar="FILE",
                   help="the settings store: the MCU's emulated flash, the same file format as `autopilot "
                        "run --settings` (firmware/settings.py), kept across restarts of QEMU")
    p.add_argument("--accept-from", action="append", default=[], metavar="SRC",
                   help="command source (repeatable): name:0xNAME | addr:N | any")
    p.add_argument("--address", type=number(0, 251, integer=True),
                   help="preferred NMEA 2000 address, 0..251 (default 20, the firmware's)")
    p.add_argument("--unique", type=number(0, 0x1FFFFF, integer=True, base=0),
                   help="NAME unique number, 0..0x1FFFFF (default 0x0A0001)")
    p.add_argument("--image", metavar="ELF", help="the firmware image (default firmware/c/build/pil/"
                   "autopilot.elf, built by `make -C firmware/c pil` when stale)")
    p.add_argument("--stub", action="store_true",
                   help="the board with its stub application (echo + heartbeat) instead of the node")
    p.add_argument("--all-frames", action="store_true",
                   help="pass every frame of the bus to the MCU (default: every PDU1 frame and the PGNs the "
                        "firmware reads, as a CAN controller's acceptance filters would)")
    p.add_argument("--icount", action="store_true",
                   help="count instructions (QEMU -icount shift=0): the summary's instructions per tick")
    p.add_argument("--nv-tear", type=number(1, 10**6, integer=True), metavar="K",
                   help="the K-th settings write stores half its bytes, then the MCU loses power")
    p.add_argument("--duration", type=number(0, 1e9, lo_open=True, unit="s"),
                   help="stop after this many seconds of wall clock")
    p.add_argument("--idle-timeout", type=number(0, 86400, lo_open=True, unit="s"), default=10.0,
                   help="lockstep: stop when no System Time arrives for this long, s (default 10; "
                        "before the first one at least 60)")
    # as `autopilot run`'s: the NMEA 0183 port is the image's UART1 (QEMU's second -serial), fed from --nmea
    p.add_argument("--nmea", metavar="SPEC",
                   help="the NMEA 0183 port whose sentences go to the MCU's UART1 (with --heading-from n0183 "
                        "--speed-from n0183): udp:HOST:PORT | tcp:HOST:PORT | tcp-server:HOST:PORT | "
                        "zenoh[:ENDPOINT] | ... as `autopilot run --nmea` (default udp:127.0.0.1:10110)")
    p.add_argument("--heading-from", choices=("n0183", "n2k"), default="n2k",
                   help="n2k: 127250 and 127251 (default); n0183: HDT/THS and ROT on --nmea (UART1)")
    p.add_argument("--speed-from", choices=("n0183", "n2k"), default="n2k",
                   help="n2k: 128259 (default); n0183: VHW on --nmea (the MCU takes both from one source)")
    p.add_argument("--ts", type=number(0, 86400, lo_open=True, unit="s"), default=0.1,
                   help="task period, s: the image's (0.1, the generated tables'); another value is refused")
    p.add_argument("--json", action="store_true", help="print a JSON summary at exit")


def run_cli(args: argparse.Namespace) -> int:
    if abs(args.ts - 0.1) > 1e-9:
        raise UsageError(f"--ts {args.ts:g}: the MCU's image runs the generated tables' 0.1 s")
    from firmware.hal.accept import AcceptPolicy

    AcceptPolicy.parse(args.accept_from)  # refused as `autopilot run` refuses it (UsageError)
    if any(a.startswith("port:") for a in args.accept_from):
        raise UsageError("--accept-from port:SPEC: the MCU has no NMEA 0183 port (name:0xNAME, addr:N, any)")
    if args.settings is not None:
        store = Path(args.settings)
        if store.is_dir():
            raise UsageError(f"--settings {store}: is a folder (the store is a file)")
        if not store.parent.is_dir():
            raise UsageError(f"--settings {store}: no folder {store.parent}")
    if args.heading_from != args.speed_from:
        raise UsageError(f"--heading-from {args.heading_from} --speed-from {args.speed_from}: the MCU takes "
                         "the heading and the speed from one source (both n0183 or both n2k)")
    n0183 = args.heading_from == "n0183"
    if args.nmea is not None and not n0183:
        raise UsageError(f"--nmea {args.nmea}: needs --heading-from n0183 --speed-from n0183")
    image = Path(args.image) if args.image else (STUB if args.stub else IMAGE)
    try:
        image = build(image)
        argv = mcu_args(args.clock, args.address, args.unique, args.accept_from, args.settings,
                        args.nv_tear, n0183=n0183)
    except PilError as exc:
        raise UsageError(str(exc)) from None
    from bus.transports.can_spec import open_can
    from bus.transports.nmea_ports import open_line_port

    port = None
    if n0183:
        spec = args.nmea or "udp:127.0.0.1:10110"
        try:
            port = open_line_port(spec, bind=True)
        except (ValueError, OSError) as exc:
            raise UsageError(f"--nmea {spec}: {exc}") from None

    try:
        bus = open_can(args.can)
    except (ValueError, OSError, can.CanError) as exc:
        if port is not None:
            port.close()
        raise UsageError(can_open_error(args.can, exc)) from None
    stopping = [False]

    def _stop(signum: int, frame: Any) -> None:
        stopping[0] = True

    saved = signal.signal(signal.SIGTERM, _stop), signal.signal(signal.SIGINT, _stop)
    t0 = time.monotonic()
    try:
        try:
            mcu = Mcu(image, argv, icount=args.icount, nmea=port is not None)
        except PilError as exc:
            raise UsageError(str(exc)) from None
        bridge = Bridge(mcu.bus, bus, None if args.all_frames else MCU_PGNS)
        if port is not None:  # the port's sentences to UART1 as they come (the plant's tick marker with them)
            line_port = port

            def _lines() -> None:
                while not stopping[0] and not mcu.closed:
                    try:
                        got = line_port.wait_lines(0.05)
                        if got:
                            mcu.send_lines(got)
                    except (OSError, ValueError):
                        return

            threading.Thread(target=_lines, name="pil-nmea", daemon=True).start()
        lockstep = args.clock == "lockstep"
        try:
            while not stopping[0]:
                now = time.monotonic()
                if args.duration is not None and now - t0 >= args.duration:
                    break
                if lockstep:
                    idle = args.idle_timeout if bridge.time_frames else max(60.0, args.idle_timeout)
                    if now - bridge.last_time_frame > idle:
                        break
                if mcu.proc.poll() is not None:
                    break
                time.sleep(0.05)
        finally:
            bridge.stop()
            report = mcu.close()
        # the summary leaves before the bus closes (as `autopilot run`'s: a transport slow to shut down must
        # not cost it when a supervisor kills the process)
        out = summary(bridge, report, time.monotonic() - t0)
        if args.json:
            print_json(out)
        else:
            print(f"autopilot pil: {out['ticks']} ticks, {bridge.to_mcu} frames to the MCU, {bridge.to_bus} "
                  f"from it", file=sys.stderr, flush=True)
    finally:
        bus.shutdown()
        if port is not None:
            port.close()
        signal.signal(signal.SIGTERM, saved[0])  # in-process (main(argv), tests): the caller's handlers back
        signal.signal(signal.SIGINT, saved[1])
    if report.get("exit") not in (0, None, -15, 143) and not stopping[0]:
        print(f"autopilot pil: QEMU exited with status {report.get('exit')}", file=sys.stderr)
    return 0


# ---- replaying a recorded lockstep run into the MCU (firmware/c/run-pil, tests/firmware/test_pil.py) ----

Frame = tuple[int, bytes]
RUDDER = 127245


def run_frames(run_dir: Path, autopilot: int = 20) -> tuple[list[list[Frame]], list[Frame]]:
    """A recorded lockstep run folder: the batches the autopilot saw (`firmware.hal.c_node.candump_batches`:
    the others' frames, cut after each System Time) and every frame the autopilot sent, in order."""
    from bus.logfiles import parse_candump, read_log_text
    from firmware.hal.c_node import candump_batches

    text = read_log_text(run_dir / "candump.log")
    sent: list[Frame] = []
    for line in text.splitlines():
        msg = parse_candump(line)
        if msg is not None and msg.is_extended_id and msg.arbitration_id & 0xFF == autopilot:
            sent.append((msg.arbitration_id, bytes(msg.data)))
    return candump_batches(text, autopilot), sent


def run_lines(run_dir: Path, batches: Sequence[Sequence[Frame]]) -> list[list[str]]:
    """A recorded lockstep run folder of the default wiring: per batch of `run_frames`, the plant's NMEA
    0183 sentences of its tick (the sensor line's, stamped with the batch's System Time; the autopilot's
    own, talker AG, left out) and then the tick marker `$PSSTK,<sid>` that the plant sends after them over
    a link of their own (the in-process stand sends none): the MCU's marker wait steps on it."""
    from bus.logfiles import read_log_text

    by_t: dict[int, list[str]] = {}
    for raw in read_log_text(run_dir / "nmea0183.log").splitlines():
        parts = raw.split(" ", 2)
        if len(parts) < 3 or not parts[1].endswith("-sensors") or parts[2].startswith("$AG"):
            continue
        try:
            t = round(float(parts[0].strip("()")) * 1e4)
        except ValueError:
            continue
        by_t.setdefault(t, []).append(parts[2])
    out: list[list[str]] = []
    for b in batches:
        times = [d for aid, d in b if ids.pgn_of(aid) == SYSTEM_TIME and len(d) >= 8]
        if not times:
            out.append([])
            continue
        d = times[-1]
        t = int.from_bytes(d[2:4], "little") * 864_000_000 + int.from_bytes(d[4:8], "little")
        body = f"PSSTK,{d[0]}"
        x = 0
        for c in body.encode():
            x ^= c
        out.append(by_t.pop(t, []) + [f"${body}*{x:02X}"])
    return out


class Replay:
    """What the MCU sent while a recorded run was replayed into it, in order, and its figures."""

    def __init__(self) -> None:
        self.sent: list[Frame] = []
        self.ticks = 0
        self.frames_in = 0
        self.wall_s = 0.0
        self.loop_s = 0.0  # the batches alone: from the first sent to the last tick's answer
        self.qemu_cpu_s: float | None = None  # QEMU's CPU time over the batches (Linux /proc)
        self.host_cpu_s = 0.0  # this process's CPU time over the batches
        self.report: dict[str, Any] = {}
        self.timeouts = 0
        self.error: str | None = None  # the MCU stopped answering: the replay ended there

    @property
    def orders(self) -> list[Frame]:
        return [f for f in self.sent if ids.pgn_of(f[0]) == RUDDER]

    def instructions_per_tick(self) -> float | None:
        """Under -icount: the board's busy SysTick counts x 40 per tick (the bus work included)."""
        board = self.report.get("pil-board") or {}
        if not self.ticks or "busy_counts" not in board:
            return None
        return float(board["busy_counts"]) * INSTRUCTIONS_PER_COUNT / self.ticks


def _cpu_of(pid: int) -> float | None:
    """A process's CPU time (user + system), s, from /proc; None elsewhere."""
    try:
        fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
        return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")
    except (OSError, ValueError, IndexError):
        return None


def replay(batches: Sequence[Sequence[Frame]], *, image: Path = IMAGE, args: Sequence[str] = (),
           icount: bool = False, timeout: float = 60.0, accept: frozenset[int] | None = MCU_PGNS,
           progress: Any = None, qemu_extra: Sequence[str] = (), batch: bool = True,
           host_nodelay: bool = True, single_thread: bool = True,
           lines: Sequence[Sequence[str]] | None = None) -> Replay:
    """Boot the MCU in lockstep, send it each batch over SLCAN (the frames its acceptance filter passes),
    and after each batch that ends with a System Time wait for its answer (the tick's 127245) before the
    next: the lockstep of the stand, with the recorded plant in the plant's place. When the MCU does not
    answer within `timeout` s the replay ends there (`Replay.error`). `lines`: per batch, the NMEA 0183
    sentences sent to UART1 before its frames (`run_lines`; the image then runs with --n0183 on and the
    marker wait: the step waits for the tick's $PSSTK however the two links interleave)."""
    res = Replay()
    t0 = time.monotonic()
    if lines is not None and "--n0183" not in args:
        args = [*args, "--n0183", "on", "--marker", "on"]
    with Mcu(build(image), ["--clock", "lockstep", *args], icount=icount, qemu_extra=qemu_extra,
             host_nodelay=host_nodelay, single_thread=single_thread, nmea=lines is not None) as mcu:
        bus = mcu.bus

        def take(block_until_order: bool) -> bool:
            deadline = time.monotonic() + timeout
            while True:
                msg = bus.recv(0.02 if not block_until_order else max(0.0, deadline - time.monotonic()))
                if msg is None:
                    return not block_until_order
                res.sent.append((msg.arbitration_id, bytes(msg.data)))
                if block_until_order and ids.pgn_of(msg.arbitration_id) == RUDDER:
                    return True
                if time.monotonic() > deadline:
                    return not block_until_order

        t_loop = time.monotonic()
        q0, h0 = _cpu_of(mcu.proc.pid), time.process_time()
        for i, frames in enumerate(batches):
            ticked = False
            out = []
            if lines is not None and i < len(lines):
                mcu.send_lines(lines[i])
            for aid, data in frames:
                pgn = ids.pgn_of(aid)
                if accept is not None and not (ids.is_pdu1(pgn) or pgn in accept):
                    continue
                out.append(can.Message(arbitration_id=aid, is_extended_id=True, data=data))
                ticked = ticked or pgn == SYSTEM_TIME
            if batch:
                send_many(bus, out)  # the tick's frames in one write, as a bridge batches them
            else:
                for m in out:
                    bus.send(m)
            res.frames_in += len(out)
            if ticked:
                if not take(True):
                    res.timeouts += 1
                    res.error = f"the MCU did not answer the System Time of batch {i} within {timeout:g} s"
                    break
                res.ticks += 1
            else:
                take(False)
            if progress is not None:
                progress(i + 1, len(batches))
        res.loop_s = time.monotonic() - t_loop
        q1, res.host_cpu_s = _cpu_of(mcu.proc.pid), time.process_time() - h0
        res.qemu_cpu_s = None if q0 is None or q1 is None else q1 - q0
        # the rest: whatever the last tick still sends
        quiet = time.monotonic() + 0.5
        while time.monotonic() < quiet:
            msg = bus.recv(0.1)
            if msg is not None:
                res.sent.append((msg.arbitration_id, bytes(msg.data)))
                quiet = time.monotonic() + 0.5
        res.wall_s = time.monotonic() - t0
        res.report = mcu.close()
    return res


def run_pil(run: Path, out: Path, icount: bool = True, image: Path = IMAGE, batch: bool = True,
            host_nodelay: bool = True, single_thread: bool = True) -> dict[str, Any]:
    """`firmware/c/run-pil`: a recorded lockstep run folder of the PIL scenario with the Python node (the
    script makes it with `stand run hil_tests/pil.toml`), replayed into the MCU, every 127245 compared
    byte for byte. Returns the figures."""
    from bus.devices.panel import PANEL_NAME

    batches, py_sent = run_frames(run)
    nv = out / "mcu.eeprom"
    shutil.copy(run / "settings.eeprom", nv)
    args = mcu_args("lockstep", accept_from=[f"name:0x{PANEL_NAME.value:016X}"], nv=nv)[2:]
    rep = replay(batches, image=image, args=args, icount=icount, batch=batch, host_nodelay=host_nodelay,
                 single_thread=single_thread)
    py_orders = [f for f in py_sent if ids.pgn_of(f[0]) == RUDDER]
    mism = sum(1 for a, b in zip(rep.orders, py_orders, strict=False) if a != b)
    mism += abs(len(rep.orders) - len(py_orders))
    flash, ram = image_size(image)
    ipt = rep.instructions_per_tick()
    board = rep.report.get("pil-board") or {}
    try:
        node_wall = float(json.loads((run / "metrics.json").read_text())["wall_time_s"])
    except (OSError, ValueError, KeyError):
        node_wall = float("nan")
    return {"ticks": rep.ticks, "orders": len(py_orders), "mismatches": mism, "error": rep.error,
            "flash_b": flash, "ram_b": ram,
            "instructions_per_tick": None if ipt is None else round(ipt),
            "max_wake_instructions": (board.get("max_wake_counts", 0) * INSTRUCTIONS_PER_COUNT
                                      if icount else None),
            "pil_wall_s": round(rep.wall_s, 2), "node_wall_s": round(node_wall, 2),
            "pil_ticks_per_s": round(rep.ticks / rep.wall_s, 1) if rep.wall_s else None,
            "loop_ticks_per_s": round(rep.ticks / rep.loop_s, 1) if rep.loop_s else None,
            "qemu_cpu_ms_per_tick": (round(1e3 * rep.qemu_cpu_s / rep.ticks, 2)
                                     if rep.qemu_cpu_s is not None and rep.ticks else None),
            "host_cpu_ms_per_tick": round(1e3 * rep.host_cpu_s / rep.ticks, 2) if rep.ticks else None,
            "frames_in": rep.frames_in, "frames_out": len(rep.sent)}


def image_size(elf: Path) -> tuple[int, int]:
    """(flash, RAM) bytes of an image: text + data, data + bss (the stack is a region of .bss's kind)."""
    out = subprocess.run(["arm-none-eabi-size", "-A", str(elf)], capture_output=True, text=True,
                         check=True).stdout
    rows = (ln.split() for ln in out.splitlines())
    sec = {p[0]: int(p[1]) for p in rows if len(p) >= 2 and p[1].isdigit()}
    flash = sec.get(".text", 0) + sec.get(".ARM.exidx", 0) + sec.get(".data", 0)
    ram = sec.get(".data", 0) + sec.get(".bss", 0) + sec.get(".stack", 0)
    return flash, ram


def run_pil_main(argv: Sequence[str] | None = None) -> int:
    import tempfile

    ap = argparse.ArgumentParser(
        prog="firmware/c/run-pil",
        description="Build the PIL image, run the PIL scenario with the Python node, replay it into the MCU "
        "on QEMU, compare every rudder order. Last line: pil: N ticks, M orders, K mismatches; flash F B, "
        "ram R B, I instructions per tick.")
    ap.add_argument("run", type=Path, help="the run folder of hil_tests/pil.toml with the Python node")
    ap.add_argument("--no-icount", action="store_true", help="real-time QEMU (faster; no instruction count)")
    ap.add_argument("--json", action="store_true", help="print one JSON object")
    args = ap.parse_args(argv)
    try:
        build(IMAGE)
        with tempfile.TemporaryDirectory(prefix="run-pil-") as tmp:
            fig = run_pil(args.run, Path(tmp), icount=not args.no_icount)
    except PilError as exc:
        print(f"run-pil: {exc}", file=sys.stderr)
        return 2
    if args.json:
        print_json(fig)
    else:
        ipt = fig["instructions_per_tick"]
        print(f"PIL wall {fig['pil_wall_s']} s ({fig['pil_ticks_per_s']} ticks/s), the Python node in "
              f"process {fig['node_wall_s']} s (the stand run's wall time)")
        if fig["error"]:
            print(f"run-pil: {fig['error']}")
        print(f"pil: {fig['ticks']} ticks, {fig['orders']} orders, {fig['mismatches']} mismatches; "
              f"flash {fig['flash_b']} B, ram {fig['ram_b']} B, "
              + (f"{ipt} instructions per tick" if ipt is not None else "instructions not counted"))
    return 0 if fig["mismatches"] == 0 and not fig["error"] else 1
