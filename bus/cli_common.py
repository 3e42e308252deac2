"""Shared pieces of the console scripts: the user-error exception and the dispatcher."""

from __future__ import annotations

import argparse
import errno
import json
import math
import os
import sys
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any


class UsageError(Exception):
    """A user's mistake: printed as one line, exit code 2, never a traceback."""


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # type: ignore[override]
        self.exit(2, f"{self.prog}: error: {message}\n")


def number(lo: float | None = None, hi: float | None = None, *, lo_open: bool = False,
           integer: bool = False, unit: str = "", base: int = 10) -> Callable[[str], Any]:
    """An argparse `type=` for a finite number in [lo, hi] (or (lo, hi] with `lo_open`): anything else is
    refused by argparse with one line (`argument --duration: must be > 0 s, not '-1'`), before any work.
    `integer`: an int (`base=0` also takes 0x... ). `unit` is shown in the message."""
    u = f" {unit}" if unit else ""

    def fmt(x: float) -> str:
        return str(x) if integer else f"{x:g}"

    if lo is not None and hi is not None:
        rng = f"in {'(' if lo_open else '['}{fmt(lo)}, {fmt(hi)}]{u}"
    elif lo is not None:
        rng = f"{'>' if lo_open else '>='} {fmt(lo)}{u}"
    elif hi is not None:
        rng = f"<= {fmt(hi)}{u}"
    else:
        rng = "finite"
    kind = "an integer" if integer else "a number"

    def parse(text: str) -> Any:
        try:
            v: float | int = int(text, base) if integer else float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"must be {kind} {rng}, not {text!r}") from None
        if not math.isfinite(v) or (lo is not None and (v <= lo if lo_open else v < lo)) or (
                hi is not None and v > hi):
            raise argparse.ArgumentTypeError(f"must be {kind} {rng}, not {text!r}")
        return v

    parse.__name__ = "int" if integer else "float"
    parse.kind = "int" if integer else "float"  # type: ignore[attr-defined]
    return parse


def writable_dir(path: str | Path, option: str) -> Path:
    """Make the output folder `path` (with its parents) and check that a file can be written in it, before
    any long work: UsageError with one line otherwise (`--out /proc/x: cannot write there: ...`)."""
    p = Path(path)
    if str(path).strip() == "":
        raise UsageError(f"{option}: an empty path")
    if p.exists() and not p.is_dir():
        raise UsageError(f"{option} {p}: exists and is not a folder")
    try:
        p.mkdir(parents=True, exist_ok=True)
        probe = p / f".write-test-{os.getpid()}"
        probe.write_bytes(b"")
        probe.unlink()
    except OSError as exc:
        raise UsageError(f"{option} {p}: cannot write there: {exc.strerror or exc}") from None
    return p


CAN_SPECS = "socketcan:CHANNEL | virtual:NAME | zenoh[:ENDPOINT]"


def can_open_error(spec: str, exc: BaseException) -> str:
    """One line for a CAN bus that could not be opened, with what to do about the usual causes."""
    text = str(exc)
    errnos = {getattr(e, "errno", None) for e in (exc, exc.__cause__, exc.__context__) if e is not None}
    socketcan = spec.startswith("socketcan")
    if socketcan and (errno.EAFNOSUPPORT in errnos or "Address family not supported" in text):
        return (f"--can {spec}: this kernel has no SocketCAN (no AF_CAN: {text}); run the vcan tests in a "
                "QEMU guest with hil_tests/run-vcan (docs/hil.md), or use --can zenoh between processes")
    if socketcan and (errno.ENODEV in errnos or "No such device" in text):
        chan = spec.partition(":")[2] or "vcan0"
        return (f"--can {spec}: no interface {chan} ({text}); create it: sudo ip link add dev {chan} "
                f"type vcan && sudo ip link set up {chan}")
    return f"--can {spec}: {text}"


def make_parser(prog: str, description: str) -> tuple[argparse.ArgumentParser, Any]:
    parser = _Parser(prog=prog, description=description)
    subparsers = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    return parser, subparsers


def dispatch(parser: argparse.ArgumentParser, argv: Sequence[str] | None) -> int:
    args = parser.parse_args(argv)
    func: Callable[[argparse.Namespace], int] | None = getattr(args, "func", None)
    if func is None:
        parser.print_help(sys.stderr)
        return 2
    try:
        return int(func(args) or 0)
    except UsageError as exc:
        print(f"{parser.prog}: error: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:  # the machine said no (a path, a permission, a full disk): the user's to fix
        where = f": {exc.filename}" if getattr(exc, "filename", None) else ""
        print(f"{parser.prog}: error: {exc.strerror or exc}{where}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return 130


def print_json(obj: Any) -> None:
    """Exactly one JSON object on stdout."""
    sys.stdout.write(json.dumps(obj, allow_nan=False, default=float) + "\n")
    sys.stdout.flush()
