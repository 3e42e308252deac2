"""``pty``: an NMEA 0183 port on the master side of a new raw pseudo-terminal (POSIX)."""

from __future__ import annotations

import os
import select
import time

from bus.transports.nmea_ports.base import DEFAULT_MAX_LINE, LineAssembler, NmeaPort, _wait_fds


def _open_pty() -> tuple[int, int, str]:
    """A raw pseudo-terminal: (master fd, slave fd, slave path). POSIX only."""
    import tty  # termios: not on Windows, so imported only here

    master, slave = os.openpty()
    tty.setraw(slave)
    os.set_blocking(master, False)
    return master, slave, os.ttyname(slave)


class PtyPort(NmeaPort):
    """``pty``: holds the master side of a new raw pseudo-terminal; another program opens `device`."""

    kind = "pty"

    def __init__(self, max_line: int = DEFAULT_MAX_LINE, write_timeout: float = 1.0) -> None:
        super().__init__(max_line)
        self._master, self._slave, self.device = _open_pty()
        self.write_timeout = write_timeout
        self._asm = LineAssembler(self.stats, max_line)

    @property
    def names(self) -> tuple[str, str]:
        """Both ends: this port's master (``/dev/ptmx``) and the slave device the other side opens."""
        return "/dev/ptmx", self.device

    def describe(self) -> str:
        return f"pty:{self.device}"

    def peer_spec(self) -> str:
        return f"serial:{self.device}"

    def _send(self, data: bytes) -> bool:
        view = memoryview(data)
        deadline = time.monotonic() + self.write_timeout
        try:
            while view:
                try:
                    view = view[os.write(self._master, view):]
                except BlockingIOError:
                    if time.monotonic() >= deadline:
                        raise TimeoutError("pty write timed out") from None
                    select.select([], [self._master], [], 0.01)
            return True
        except OSError as exc:
            self._error("send", exc)
            return False

    def _drain(self) -> list[str]:
        lines: list[str] = []
        while True:
            try:
                data = os.read(self._master, 65536)
            except BlockingIOError:
                break
            except OSError:  # EIO: nobody holds the slave side
                break
            if not data:
                break
            lines += self._asm.feed(data)
        return lines

    def _wait(self, timeout: float) -> None:
        _wait_fds([self._master], timeout)

    def _close(self) -> None:
        for fd in (self._master, self._slave):
            try:
                os.close(fd)
            except OSError:  # pragma: no cover
                pass
