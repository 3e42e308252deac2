"""``serial:DEVICE[:BAUD]``: an NMEA 0183 port through pyserial."""

from __future__ import annotations

import time

from bus.transports.nmea_ports.base import DEFAULT_BAUD, DEFAULT_MAX_LINE, LineAssembler, NmeaPort, _wait_fds


class SerialPort(NmeaPort):
    """``serial:DEVICE[:BAUD]`` through pyserial (``serial_for_url``: device paths and pyserial URLs)."""

    kind = "serial"

    def __init__(self, device: str, baud: int = DEFAULT_BAUD, max_line: int = DEFAULT_MAX_LINE,
                 write_timeout: float = 1.0) -> None:
        super().__init__(max_line)
        import serial  # pyserial

        self.device, self.baud = device, baud
        try:
            self.ser = serial.serial_for_url(device, baudrate=baud, timeout=0, write_timeout=write_timeout)
        except (serial.SerialException, OSError, ValueError) as exc:
            raise ConnectionError(f"cannot open serial port {device}: {exc}") from exc
        self._asm = LineAssembler(self.stats, max_line)
        try:
            self._fd: int | None = int(self.ser.fileno())
        except Exception:
            self._fd = None

    def describe(self) -> str:
        return f"serial:{self.device}:{self.baud}"

    def _send(self, data: bytes) -> bool:
        try:
            self.ser.write(data)
            return True
        except Exception as exc:  # serial.SerialException, SerialTimeoutException, OSError
            self._error("send", exc)
            return False

    def _drain(self) -> list[str]:
        lines: list[str] = []
        try:
            while True:
                n = self.ser.in_waiting
                if not n:
                    break
                lines += self._asm.feed(self.ser.read(n))
        except Exception as exc:
            self._error("recv", exc)
        return lines

    def _wait(self, timeout: float) -> None:
        if self._fd is None:
            time.sleep(min(timeout, 0.01))
        else:
            _wait_fds([self._fd], timeout)

    def _close(self) -> None:
        try:
            self.ser.close()
        except Exception:  # pragma: no cover
            pass
