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
             nv_tear: int | None = None) -> list[str]:
    """The image's command line (board/mps2_an386/board.c: semihosting, from QEMU's -append)."""
    args = ["--clock", clock]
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
                 timeout: float = 20.0) -> None:
        self.image = image
        self.port = free_port()
        cmd = ["qemu-system-arm", "-M", "mps2-an386", "-display", "none", "-monitor", "none",
               # semihosting's console on a stdio chardev: unbuffered (QEMU's own stdout is a buffered pipe)
               "-chardev", "stdio,id=semihost,signal=off",
               "-semihosting-config", "enable=on,target=native,chardev=semihost",
               # nodelay: the UART writes a byte at a time; Nagle's wait for the ack would add 40 ms a line
               "-serial", f"tcp:127.0.0.1:{self.port},server=on,wait=off,nodelay=on",
               "-kernel", str(image), "-append", " ".join(args)]
        if icount:
            cmd += ["-icount", "shift=0"]
        self.cmd = cmd
        self.proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                     stdin=subprocess.DEVNULL)
        self.lines: list[str] = []
        self._reader = threading.Thread(target=self._read_stdout, daemon=True)
        self._reader.start()
        self.bus: can.BusABC = self._open(timeout)
        self.closed = False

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
                return can.Bus(interface="slcan", channel=f"socket://127.0.0.1:{self.port}",
                               bitrate=250000, sleep_after_open=0.05)
            except (OSError, can.CanError) as exc:
                if time.monotonic() > deadline:
                    self.proc.kill()
                    raise PilError(f"the MCU's serial port 127.0.0.1:{self.port} did not open within "
                                   f"{timeout:g} s: {exc}") from None
                time.sleep(0.05)

    def board_report(self, wait: float = 3.0) -> dict[str, Any]:
        """The board's and the application's counters, printed on the SLCAN close (wait for them)."""
        deadline = time.monotonic() + wait
        out: dict[str, Any] = {}
        while time.monotonic() < deadline:
            for line in list(self.lines):
                for key in ("pil-board", "pil-app"):
                    if line.startswith(key + ": "):
                        try:
                            out[key] = json.loads(line[len(key) + 2:])
                        except ValueError:
                            pass
            if "pil-board" in out and ("pil-app" in out or IMAGE != self.image):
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
        try:
            self.bus.shutdown()  # sends C: the board prints its counters
            report = self.board_report()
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
        report["log"] = [ln for ln in self.lines if not ln.startswith(("pil-board: {", "pil-app: {"))]
        return report

    def __enter__(self) -> Mcu:
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()


class Bridge:
    """Every frame of `mcu` onto `bus` and back (two threads), counted; the System Time frames carried
    to the MCU are counted too (the lockstep ticks) with the wall time of the last one."""

    def __init__(self, mcu: can.BusABC, bus: can.BusABC) -> None:
        self.mcu, self.bus = mcu, bus
        self.to_bus = 0
        self.to_mcu = 0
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
            except (can.CanError, OSError, ValueError):
                if self._stop.is_set():
                    return
                self.errors += 1
                continue
            if msg is None or msg.is_error_frame or msg.is_remote_frame or not msg.is_extended_id:
                continue
            try:
                dst.send(can.Message(arbitration_id=msg.arbitration_id, is_extended_id=True,
                                     data=bytes(msg.data), timestamp=msg.timestamp))
            except (can.CanError, OSError):
                self.errors += 1
                continue
            if from_mcu:
                self.to_bus += 1
            else:
                self.to_mcu += 1
                if (msg.arbitration_id >> 8) & 0x3FFFF == SYSTEM_TIME:
                    self.time_frames += 1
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
                           "frames_from_mcu": bridge.to_bus, "time_frames": bridge.time_frames,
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
    p.add_argument("--icount", action="store_true",
                   help="count instructions (QEMU -icount shift=0): the summary's instructions per tick")
    p.add_argument("--nv-tear", type=number(1, 10**6, integer=True), metavar="K",
                   help="the K-th settings write stores half its bytes, then the MCU loses power")
    p.add_argument("--duration", type=number(0, 1e9, lo_open=True, unit="s"),
                   help="stop after this many seconds of wall clock")
    p.add_argument("--idle-timeout", type=number(0, 86400, lo_open=True, unit="s"), default=10.0,
                   help="lockstep: stop when no System Time arrives for this long, s (default 10; "
                        "before the first one at least 60)")
    # accepted for the command line of `autopilot run` (the stand passes them): the MCU's own values
    p.add_argument("--heading-from", choices=("n2k",), default="n2k",
                   help="the MCU takes the heading from NMEA 2000 (127250, 127251) only")
    p.add_argument("--speed-from", choices=("n2k",), default="n2k",
                   help="the MCU takes the speed through water from NMEA 2000 (128259) only")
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
    image = Path(args.image) if args.image else (STUB if args.stub else IMAGE)
    try:
        image = build(image)
        argv = mcu_args(args.clock, args.address, args.unique, args.accept_from, args.settings,
                        args.nv_tear)
    except PilError as exc:
        raise UsageError(str(exc)) from None
    from bus.transports.can_spec import open_can

    try:
        bus = open_can(args.can)
    except (ValueError, OSError, can.CanError) as exc:
        raise UsageError(can_open_error(args.can, exc)) from None
    stopping = [False]

    def _stop(signum: int, frame: Any) -> None:
        stopping[0] = True

    saved = signal.signal(signal.SIGTERM, _stop), signal.signal(signal.SIGINT, _stop)
    t0 = time.monotonic()
    try:
        try:
            mcu = Mcu(image, argv, icount=args.icount)
        except PilError as exc:
            raise UsageError(str(exc)) from None
        bridge = Bridge(mcu.bus, bus)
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
    finally:
        bus.shutdown()
        signal.signal(signal.SIGTERM, saved[0])  # in-process (main(argv), tests): the caller's handlers back
        signal.signal(signal.SIGINT, saved[1])
    out = summary(bridge, report, time.monotonic() - t0)
    if args.json:
        print_json(out)
    else:
        print(f"autopilot pil: {out['ticks']} ticks, {bridge.to_mcu} frames to the MCU, {bridge.to_bus} "
              f"from it", file=sys.stderr)
    if report.get("exit") not in (0, None, -15, 143) and not stopping[0]:
        print(f"autopilot pil: QEMU exited with status {report.get('exit')}", file=sys.stderr)
    return 0
