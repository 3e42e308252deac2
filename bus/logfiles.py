"""CAN log files: candump lines (`-L`/`-l` log format and the default text format) and python-can formats.

* `format_candump(msg, iface)`: one candump ``-L`` line such as
  ``(1700000000.010000) vcan0 09F11223#012154FF7F4CFEFC``: 29-bit ids as 8 hex digits, data upper-case,
  **no trailing R/T** (canboat's candump2analyzer and PyPI nmea2000 read such lines; python-can's own
  ``.log`` writer appends R/T, which breaks both). The project's one candump formatter: `candump_time`,
  `candump_id` and `candump_line` are its parts, for writers that build lines from cached pieces (the
  stand's run-folder tap) or from parsed frames.
* `parse_candump(line)`: a `can.Message` from a candump ``-L`` line (optional R/T suffix, as python-can
  writes it), from the default format (``  can0  09F11223   [8]  01 21 ...``) or its timestamped variant
  (``(1700000000.010000)  can0  09F11223   [8]  01 ...``, as ``log2long`` prints it, with or without the
  ASCII column); None for comments and blank lines;
  `LogFormatError` otherwise.
* `read_can_log(path)`: messages of a log file: ``.asc``, ``.blf``, ``.trc``, ``.csv``, ``.db``,
  ``.mf4`` through `can.LogReader`; anything else (``.log``, ``.txt``, no suffix) as candump lines.
  Bad lines are skipped and counted in `LogStats`. A ``.gz`` file is read through gzip (``candump.log.gz``,
  ``run.asc.gz``): the format is the suffix before ``.gz``.
* `RunLogWriter`: the run folder's log writer (``candump.log`` / ``nmea0183.log``): lines are appended to a
  list (`write`, a bound ``list.append``: the stand's tap pays one call per line), `pump()` hands full
  chunks to a writer thread that gzips them (``LOGS_GZ``, the default, at `GZIP_LEVEL`) or writes them plain
  (``LOGS_PLAIN``). The ``.gz`` file is one gzip member, so ``zcat candump.log.gz | canplayer`` and
  ``gzip -t`` read it.
* `open_log(path)` / `log_path(path)`: the log at `path`, or ``path.gz`` when only that exists (a run
  folder's ``candump.log`` may be ``candump.log.gz``): a text stream, gunzipped on the fly.
"""

from __future__ import annotations

import atexit
import gzip
import queue
import re
import threading
import weakref
import zlib
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import TextIO

import can

__all__ = [
    "LogFormatError",
    "LogStats",
    "format_candump",
    "candump_time",
    "candump_id",
    "candump_line",
    "parse_candump",
    "read_can_log",
    "PYTHON_CAN_SUFFIXES",
    "LOGS_GZ",
    "LOGS_PLAIN",
    "LOG_FORMATS",
    "GZIP_LEVEL",
    "CHUNK_LINES",
    "RunLogWriter",
    "log_path",
    "format_suffix",
    "open_log",
    "read_log_text",
]

PYTHON_CAN_SUFFIXES = frozenset({".asc", ".blf", ".trc", ".csv", ".db", ".mf4"})


class LogFormatError(ValueError):
    """A line that is no candump line."""


def candump_time(ts: float) -> str:
    """``(SSSSSSSSSS.UUUUUU)``: seconds (10 digits at least) and microseconds, as candump ``-L`` has them."""
    sec = int(ts)
    usec = int(round((ts - sec) * 1_000_000))
    if usec >= 1_000_000:
        sec += 1
        usec -= 1_000_000
    return f"({sec:010d}.{usec:06d})"


def candump_id(can_id: int, extended: bool = True) -> str:
    """A frame identifier as candump writes it: 8 hex digits (29-bit) or 3 (11-bit), upper-case."""
    return f"{can_id:08X}" if extended else f"{can_id:03X}"


def candump_line(ts: float, iface: str, can_id: int, data: bytes, *, extended: bool = True) -> str:
    """The candump ``-L`` line of a classic data frame (no trailing R/T)."""
    return f"{candump_time(ts)} {iface} {candump_id(can_id, extended)}#{bytes(data).hex().upper()}"


def format_candump(msg: can.Message, iface: str = "can0") -> str:
    head = f"{candump_time(msg.timestamp if msg.timestamp else 0.0)} {iface} "
    ident = candump_id(msg.arbitration_id, msg.is_extended_id)
    if msg.is_remote_frame:
        body = "R" if not msg.dlc else f"R{msg.dlc}"
        return f"{head}{ident}#{body}"
    data = bytes(msg.data).hex().upper()
    if msg.is_fd:
        flags = (1 if msg.bitrate_switch else 0) | (2 if msg.error_state_indicator else 0)
        return f"{head}{ident}##{flags:X}{data}"
    return f"{head}{ident}#{data}"


_LOG_RE = re.compile(
    r"^\((\d+(?:\.\d+)?)\)\s+(\S+)\s+([0-9A-Fa-f]{1,8})#(#?)([0-9A-Fa-fRr.]*)(?:\s+[RT])?\s*$"
)
_TEXT_RE = re.compile(
    r"^(?:\((\d+(?:\.\d+)?)\)\s+)?(\S+)\s+([0-9A-Fa-f]{3}|[0-9A-Fa-f]{8})\s+\[(\d{1,2})\]((?:\s+[0-9A-Fa-f]{2})*)"
    r"(?:\s+'.*')?\s*$"  # candump -a / log2long: the data as ASCII in quotes
)


def parse_candump(line: str) -> can.Message | None:
    s = line.strip()
    if not s or s[0] in "#;":
        return None
    m = _LOG_RE.match(s)
    if m:
        ts, iface, ident, fd, body = m.groups()
        ext = len(ident) > 3
        arb = int(ident, 16)
        if body[:1] in ("R", "r"):
            dlc = int(body[1:]) if body[1:].isdigit() else 0
            return can.Message(
                timestamp=float(ts),
                arbitration_id=arb,
                is_extended_id=ext,
                is_remote_frame=True,
                dlc=dlc,
                channel=iface,
            )
        if fd:
            if not body:
                raise LogFormatError(f"CAN FD line without flags: {line.strip()!r}")
            flags = int(body[0], 16)
            body = body[1:]
        body = body.replace(".", "")
        if len(body) % 2:
            raise LogFormatError(f"odd number of hex digits: {line.strip()!r}")
        data = bytes.fromhex(body)
        if fd:
            return can.Message(
                timestamp=float(ts),
                arbitration_id=arb,
                is_extended_id=ext,
                data=data,
                is_fd=True,
                bitrate_switch=bool(flags & 1),
                error_state_indicator=bool(flags & 2),
                channel=iface,
            )
        if len(data) > 8:
            raise LogFormatError(f"{len(data)} data bytes in a classic CAN frame: {line.strip()!r}")
        return can.Message(
            timestamp=float(ts), arbitration_id=arb, is_extended_id=ext, data=data, channel=iface
        )
    m = _TEXT_RE.match(s)
    if m:
        ts, iface, ident, dlc_text, body = m.groups()
        data = bytes.fromhex(body.replace(" ", "").replace("\t", "")) if body else b""
        if len(data) != int(dlc_text) or len(data) > 8:
            raise LogFormatError(f"DLC {dlc_text} but {len(data)} bytes: {line.strip()!r}")
        return can.Message(
            timestamp=float(ts) if ts else 0.0,
            arbitration_id=int(ident, 16),
            is_extended_id=len(ident) > 3,
            data=data,
            channel=iface,
        )
    raise LogFormatError(f"not a candump line: {line.strip()[:60]!r}")


@dataclass
class LogStats:
    lines: int = 0
    frames: int = 0
    bad_lines: int = 0
    first_error: str = ""


def read_can_log(path: str | Path, stats: LogStats | None = None) -> Iterator[can.Message]:
    """Frames of a CAN log file (format by suffix; see the module doc). Raises OSError if unreadable."""
    p = log_path(path)
    st = stats if stats is not None else LogStats()
    if format_suffix(p) in PYTHON_CAN_SUFFIXES:
        for msg in can.LogReader(str(p)):  # python-can gunzips FILE.asc.gz itself
            st.frames += 1
            yield msg
        return
    with open_log(p) as fh:
        for line in fh:
            st.lines += 1
            try:
                parsed = parse_candump(line)
            except (LogFormatError, ValueError) as exc:
                st.bad_lines += 1
                if not st.first_error:
                    st.first_error = f"line {st.lines}: {exc}"
                continue
            if parsed is not None:
                st.frames += 1
                yield parsed


# --- the run folder's logs: gzip by default ---------------------------------------------------------------

LOGS_GZ = "gz"
LOGS_PLAIN = "plain"
LOG_FORMATS = (LOGS_GZ, LOGS_PLAIN)
#: zlib level of the run folder's logs: chosen by bench/bench_run_folder.py (write cost against size)
GZIP_LEVEL = 3
#: lines gathered before a chunk goes to the writer thread (about 0.5-1 MB of text)
CHUNK_LINES = 16384


def format_suffix(p: Path) -> str:
    """The suffix that names the format: ``.log`` for ``candump.log.gz``."""
    sfx = [s.lower() for s in p.suffixes]
    if sfx and sfx[-1] == ".gz":
        sfx = sfx[:-1]
    return sfx[-1] if sfx else ""


def log_path(path: str | Path) -> Path:
    """`path` when it exists or ends in ``.gz``; else ``path.gz`` when that exists (a run folder's compressed
    log); else `path` (the caller's open then names the missing file)."""
    p = Path(path)
    if p.exists() or p.suffix.lower() == ".gz":
        return p
    gz = p.with_name(p.name + ".gz")
    return gz if gz.exists() else p


def open_log(path: str | Path) -> TextIO:
    """A log file as text (UTF-8, bad bytes replaced), gunzipped when it is ``.gz``; see `log_path`."""
    p = log_path(path)
    if p.suffix.lower() == ".gz":
        return gzip.open(p, "rt", encoding="utf-8", errors="replace")
    return p.open("r", encoding="utf-8", errors="replace")


def read_log_text(path: str | Path) -> str:
    """The whole text of a (possibly gzipped) log; see `log_path`."""
    with open_log(path) as fh:
        return fh.read()


_OPEN: weakref.WeakSet[RunLogWriter] = weakref.WeakSet()


@atexit.register
def _close_open_writers() -> None:
    for w in list(_OPEN):
        try:
            w.close()
        except OSError:
            pass


class RunLogWriter:
    """A run-folder log: ``DIR/NAME`` (plain) or ``DIR/NAME.gz`` (gzip, one member).

    `write(line)` appends to a list (no I/O, no lock); `pump()` (the tap calls it once per tick) hands the
    list to the writer thread once it holds `CHUNK_LINES` lines; `close()` writes the rest and waits.
    The thread compresses with zlib, which releases the GIL, so on two cores the compression runs beside the
    simulation. A failed write is raised by `close()` (OSError). A writer nobody closed is closed at exit.
    """

    def __init__(self, run_dir: Path, name: str, logs: str = LOGS_GZ, level: int = GZIP_LEVEL) -> None:
        if logs not in LOG_FORMATS:
            raise ValueError(f"logs must be one of {', '.join(LOG_FORMATS)}, not {logs!r}")
        self.logs = logs
        self.path = run_dir / (name + ".gz" if logs == LOGS_GZ else name)
        self._fh = open(self.path, "wb")  # noqa: SIM115 - closed by the writer thread
        self._buf: list[str] = []
        self.write = self._buf.append
        self._zip = zlib.compressobj(level, zlib.DEFLATED, 31) if logs == LOGS_GZ else None
        self._q: queue.Queue[bytes | None] = queue.Queue(maxsize=8)
        self._error: OSError | None = None
        self.bytes_in = 0
        self._thread = threading.Thread(target=self._drain, name=f"log-{name}", daemon=True)
        self._closed = False
        self._thread.start()
        _OPEN.add(self)

    def pump(self) -> None:
        """Hand the gathered lines to the writer thread when there are enough of them."""
        if len(self._buf) >= CHUNK_LINES:
            self._hand_over()

    def _hand_over(self) -> None:
        buf = self._buf
        if buf:
            data = "".join(buf).encode("utf-8", "replace")
            buf.clear()  # `write` stays bound to this list
            self.bytes_in += len(data)
            self._q.put(data)

    def _drain(self) -> None:
        z, fh = self._zip, self._fh
        try:
            while True:
                data = self._q.get()
                if data is None:
                    break
                if self._error is None:
                    try:
                        fh.write(z.compress(data) if z is not None else data)
                    except OSError as exc:
                        self._error = exc
            if self._error is None and z is not None:
                fh.write(z.flush())
        except OSError as exc:
            self._error = exc
        finally:
            fh.close()

    def close(self) -> None:
        if self._closed:
            return
        self._closed = True
        self._hand_over()
        self._q.put(None)
        self._thread.join()
        if self._error is not None:
            raise self._error

