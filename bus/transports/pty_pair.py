"""A null-modem cable between two programs: two raw pseudo-terminals joined by a relay thread.

Each program opens one end as a serial device (``serial:/dev/pts/N``), as it would a USB-serial adapter;
bytes written to one end come out of the other, unchanged (raw mode: no echo, no CR/LF translation).
Works like ``socat pty,raw,echo=0 pty,raw,echo=0``. As a script it prints the two device names and relays
until interrupted::

    python -m bus.transports.pty_pair [--json]
"""

from __future__ import annotations

import argparse
import os
import select
import signal
import sys
import threading
from types import TracebackType

from bus.transports.nmea_ports.pty_port import _open_pty


class PtyPair:
    """Two ptys and a relay; `ends` holds the two device paths. `close()` is idempotent."""

    def __init__(self) -> None:
        self._m1, self._s1, dev1 = _open_pty()
        self._m2, self._s2, dev2 = _open_pty()
        self.ends: tuple[str, str] = (dev1, dev2)
        self.bytes_relayed = [0, 0]  # 1 -> 2, 2 -> 1
        self._stop_r, self._stop_w = os.pipe()
        self._closed = False
        self._thread = threading.Thread(target=self._relay, name="pty-pair-relay", daemon=True)
        self._thread.start()

    def _relay(self) -> None:
        route = {self._m1: (self._m2, 0), self._m2: (self._m1, 1)}
        pending = {self._m1: b"", self._m2: b""}  # bytes waiting to be written to that master
        while True:
            wfds = [fd for fd, data in pending.items() if data]
            try:
                rfds, wready, _ = select.select([self._m1, self._m2, self._stop_r], wfds, [], 1.0)
            except (OSError, ValueError):
                return
            if self._stop_r in rfds:
                return
            for fd in rfds:
                try:
                    data = os.read(fd, 65536)
                except BlockingIOError:
                    continue
                except OSError:  # EIO when the slave is not open: nothing to read
                    continue
                dst, idx = route[fd]
                pending[dst] += data
                self.bytes_relayed[idx] += len(data)
            for fd in wready:
                try:
                    n = os.write(fd, pending[fd])
                    pending[fd] = pending[fd][n:]
                except BlockingIOError:
                    pass
                except OSError:
                    pending[fd] = b""

    def close(self) -> None:
        if self._closed:
            return
        self._closed = True
        os.write(self._stop_w, b"x")
        self._thread.join(timeout=2.0)
        for fd in (self._m1, self._s1, self._m2, self._s2, self._stop_r, self._stop_w):
            try:
                os.close(fd)
            except OSError:  # pragma: no cover
                pass

    def __enter__(self) -> PtyPair:
        return self

    def __exit__(self, et: type[BaseException] | None, ev: BaseException | None,
                 tb: TracebackType | None) -> None:
        self.close()


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m bus.transports.pty_pair",
                                     description="Create two joined ptys (a virtual serial cable) and relay.")
    parser.add_argument("--json", action="store_true", help="print the two device names as one JSON object")
    args = parser.parse_args(argv)
    pair = PtyPair()
    if args.json:
        import json

        print(json.dumps({"ends": list(pair.ends)}), flush=True)
    else:
        print(f"{pair.ends[0]} <-> {pair.ends[1]}  (Ctrl-C to stop)", flush=True)
    stop = threading.Event()
    signal.signal(signal.SIGTERM, lambda *_: stop.set())
    try:
        stop.wait()
    except KeyboardInterrupt:
        pass
    pair.close()
    return 0


if __name__ == "__main__":
    sys.exit(main())
