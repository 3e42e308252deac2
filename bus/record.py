"""`stand record`: a CAN channel to a candump ``-L`` log; `CandumpWriter`, the listener that writes it.

The lines are exactly ``(seconds.microseconds) iface ID#DATA`` with no trailing R/T, so can-utils' canplayer,
canboat's candump2analyzer and PyPI nmea2000 read the file as it is. python-can's own ``.log`` writer adds
R/T and cannot serve (``shared/reference/nmea2000.md`` section 7.2).

    stand record --can socketcan:vcan0 --out run.log --duration 60
    stand record -i socketcan -c vcan0 --out run.log
"""

from __future__ import annotations

import argparse
import os
import threading
import time
from pathlib import Path
from typing import Any, TextIO

import can
from can.io.generic import TextIOMessageWriter

from bus.cli_common import UsageError, can_open_error, number, print_json
from bus.logfiles import format_candump

__all__ = ["CandumpWriter", "add_parser", "run", "add_bus_arguments", "open_bus_from_args"]


class CandumpWriter(TextIOMessageWriter):
    """A python-can `Listener` writing candump ``-L`` lines (no R/T).

    `iface` is the interface name written in each line; None uses the message's channel when it is a plain
    name, else "can0". Lines are flushed at least every `flush_interval` seconds (wall clock) and on
    `flush()` / `stop()`. Error frames are skipped and counted (`skipped`). Safe to call from several threads.
    """

    def __init__(
        self,
        file: str | os.PathLike[str] | TextIO,
        iface: str | None = None,
        append: bool = False,
        flush_interval: float = 0.5,
        **kwargs: Any,
    ) -> None:
        super().__init__(file, mode="a" if append else "w", **kwargs)  # type: ignore[arg-type]
        self.iface = iface
        self.flush_interval = flush_interval
        self.lines = 0
        self.skipped = 0
        self._lock = threading.Lock()
        self._t_flush = time.monotonic()
        self._closed = False

    def _iface(self, msg: can.Message) -> str:
        if self.iface:
            return self.iface
        ch = msg.channel
        if isinstance(ch, str) and ch and not any(c.isspace() for c in ch):
            return ch
        if isinstance(ch, int):
            return f"can{ch}"
        return "can0"

    def on_message_received(self, msg: can.Message) -> None:
        if msg.is_error_frame:
            self.skipped += 1
            return
        line = format_candump(msg, self._iface(msg)) + "\n"
        with self._lock:
            if self._closed:
                return
            self.file.write(line)
            self.lines += 1
            now = time.monotonic()
            if now - self._t_flush >= self.flush_interval:
                self.file.flush()
                self._t_flush = now

    def flush(self) -> None:
        with self._lock:
            if not self._closed:
                self.file.flush()

    def stop(self) -> None:
        with self._lock:
            if self._closed:
                return
            self._closed = True
            self.file.flush()
            self.file.close()


# --- the command line --------------------------------------------------------------------------------------


def add_bus_arguments(p: argparse.ArgumentParser) -> None:
    """--can SPEC, or python-can's -i/--interface and -c/--channel."""
    p.add_argument("--can", metavar="SPEC", help="CAN bus: socketcan:vcan0 | virtual:NAME | zenoh[:ENDPOINT]")
    p.add_argument("-i", "--interface", help="python-can interface (socketcan, virtual, zenoh, ...)")
    p.add_argument("-c", "--channel", help="python-can channel (vcan0, can0, ...)")


def open_bus_from_args(args: argparse.Namespace) -> can.BusABC | None:
    """The bus the arguments name, or None when none is given. UsageError for a bad spec."""
    if getattr(args, "can", None):
        from bus.transports.can_spec import open_can

        try:
            return open_can(args.can)
        except (ValueError, can.CanError, OSError, ImportError, NotImplementedError) as exc:
            raise UsageError(can_open_error(str(args.can), exc)) from None
    if getattr(args, "interface", None) or getattr(args, "channel", None):
        if not args.interface:
            raise UsageError("--channel needs --interface (e.g. -i socketcan -c vcan0)")
        try:
            return can.Bus(interface=args.interface, channel=args.channel, ignore_config=True)
        except (can.CanError, OSError, ImportError, NotImplementedError, ValueError) as exc:
            raise UsageError(f"cannot open CAN bus {args.interface}:{args.channel}: {exc}") from None
    return None


def add_parser(subparsers: Any) -> None:
    p = subparsers.add_parser(
        "record",
        help="write a CAN bus to a candump -L log (no R/T)",
        description="Record a CAN channel to a candump -L log file (lines '(ts) iface ID#DATA', no trailing "
        "R/T), readable by canplayer, canboat's candump2analyzer and PyPI nmea2000.",
    )
    add_bus_arguments(p)
    p.add_argument("--out", "-o", required=True, metavar="FILE", help="the log file to write")
    p.add_argument("--append", action="store_true", help="append to FILE instead of replacing it")
    p.add_argument(
        "--iface",
        metavar="NAME",
        help="interface name written in each line (default: the channel the frames come from, e.g. vcan0)",
    )
    p.add_argument("--duration", type=number(0, 1e9, unit="s"), metavar="S", help="stop after S seconds")
    p.add_argument("--count", type=number(1, 10**12, integer=True), metavar="N", help="stop after N frames")
    p.add_argument("--json", action="store_true", help="print a JSON summary at the end")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    if args.duration is not None and args.duration < 0:
        raise UsageError("--duration must be >= 0")
    if args.count is not None and args.count < 1:
        raise UsageError("--count must be >= 1")
    out = Path(args.out)
    if out.parent and not out.parent.exists():
        raise UsageError(f"directory {out.parent} does not exist")
    bus = open_bus_from_args(args)
    if bus is None:
        raise UsageError("name a bus: --can SPEC or -i INTERFACE -c CHANNEL")
    # --iface, else the channel the frames come from (a socketcan interface, the Zenoh channel `vcan0`, a
    # virtual bus's name): candump and log2asc select lines by that name (`log2asc -I LOG vcan0`)
    iface = args.iface or (str(args.channel) if args.channel else None)
    t0 = time.monotonic()
    writer = CandumpWriter(out, iface=iface, append=args.append)
    try:
        while True:
            if args.duration is not None:
                left = args.duration - (time.monotonic() - t0)
                if left <= 0:
                    break
                timeout = min(0.2, left)
            else:
                timeout = 0.2
            msg = bus.recv(timeout)
            if msg is None:
                continue
            writer.on_message_received(msg)
            if args.count is not None and writer.lines >= args.count:
                break
    except KeyboardInterrupt:
        pass
    finally:
        writer.stop()
        bus.shutdown()
    elapsed = time.monotonic() - t0
    if args.json:
        print_json({"file": str(out), "frames": writer.lines, "skipped": writer.skipped, "seconds": elapsed})
    else:
        print(f"{writer.lines} frames written to {out} in {elapsed:.1f} s")
    return 0
