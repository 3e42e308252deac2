"""The run folder's taps: every frame a stand handle puts on the wire to `candump.log.gz` (candump `-L`, no
trailing R/T, simulated epoch timestamps), every NMEA 0183 sentence written to `nmea0183.log.gz`
(`(timestamp) port sentence`). Apart from `stand/rig.py` so that the compiled frame path (`bus/native.py`,
mypyc) builds them: two calls per frame and per sentence of every tick."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import can

from bus.can_message import extended_message
from bus.logfiles import LOGS_GZ, RunLogWriter, candump_id, candump_time


class Tap:
    """candump -L and NMEA 0183 log writers (simulated epoch timestamps)."""

    def __init__(self, run_dir: Path | None, clock: Any, channel: str = "vcan0", logs: str = LOGS_GZ,
                 every: int = 1) -> None:
        self.clock = clock
        self.channel = channel
        # `logs`: gz (candump.log.gz, nmea0183.log.gz: gzip in a writer thread) | plain (candump.log, ...);
        # `every`: the logs keep the whole of every `every`-th tick only (1: every tick)
        if every < 1:
            raise ValueError(f"log_every must be >= 1, not {every}")
        self.every = every
        self._ticks = 0
        self._tick_t = math.nan
        self._keep_tick = True
        self.can_fh: RunLogWriter | None = None
        self.nmea_fh: RunLogWriter | None = None
        self.frames = 0
        self.sentences = 0
        # the line heads, formatted once per tick (the clock moves once per tick) and once per CAN id
        self._can_t = self._nmea_t = math.nan
        self._can_head = self._nmea_head = ""
        self._ids: dict[int, str] = {}
        self.listeners: list[Any] = []  # given every frame too (`on_message_received`): a bus-load meter
        if run_dir is not None:
            run_dir.mkdir(parents=True, exist_ok=True)
            self.can_fh = RunLogWriter(run_dir, "candump.log", logs)
            self.nmea_fh = RunLogWriter(run_dir, "nmea0183.log", logs)

    def frame(self, msg: can.Message) -> None:
        """`(t) vcan0 IIIIIIII#DATA` (candump -L)."""
        self.frames += 1
        for listener in self.listeners:
            listener.on_message_received(msg)
        self._candump(msg.arbitration_id, msg.data)

    def frame_parts(self, arbitration_id: int, data: bytes | bytearray) -> None:
        """`frame` for a frame sent by its parts (`bus.observed.ObservedBus.on_send_frame`): the same line; a
        listener is given the frame's `can.Message` (an extended data frame at the tap's clock, as sent)."""
        self.frames += 1
        if self.listeners:
            msg = extended_message(arbitration_id, bytes(data), None, self.clock(), False)
            for listener in self.listeners:
                listener.on_message_received(msg)
        self._candump(arbitration_id, data)

    def _candump(self, aid: int, data: bytes | bytearray) -> None:
        fh = self.can_fh
        if fh is not None:
            now = self.clock()
            if now != self._can_t:
                self._can_t = now
                self._can_head = f"{candump_time(now)} {self.channel} " if self._keep(now) else ""
                fh.pump()
            if not self._can_head:
                return
            ident = self._ids.get(aid)
            if ident is None:
                ident = self._ids[aid] = candump_id(aid) + "#"
            fh.write(self._can_head + ident + data.hex().upper() + "\n")

    def sentence(self, port: str, line: str) -> None:
        """`(t) PORT SENTENCE`."""
        self.sentences += 1
        fh = self.nmea_fh
        if fh is not None:
            now = self.clock()
            if now != self._nmea_t:
                self._nmea_t = now
                self._nmea_head = f"({now:.6f}) " if self._keep(now) else ""
                fh.pump()
            if not self._nmea_head:
                return
            fh.write(self._nmea_head + port + " " + line + "\n")

    def _keep(self, now: float) -> bool:
        """Whether the tick at `now` goes to the logs (`every`: the 1st, the (every+1)-th, ... tick)."""
        if self.every == 1:
            return True
        if now != self._tick_t:
            self._tick_t = now
            self._keep_tick = self._ticks % self.every == 0
            self._ticks += 1
        return self._keep_tick

    def close(self) -> None:
        fhs = (self.can_fh, self.nmea_fh)
        self.can_fh = self.nmea_fh = None
        for fh in fhs:
            if fh is not None:
                fh.close()


class _TappedPort:
    """Line port wrapper that logs what this end writes."""

    def __init__(self, port: Any, tap: Tap) -> None:
        self.port = port
        self.name = port.name
        self._tap = tap
        self.read_lines = port.read_lines
        self.wait_lines = getattr(port, "wait_lines", None)

    def write_line(self, line: str) -> None:
        self.port.write_line(line)
        self._tap.sentence(self.name, line)

    def write_lines(self, lines: list[str]) -> None:
        """A tick's sentences in one write (the plant node's `write_lines`), logged in order as `write_line`
        logs them (the same `nmea0183.log`)."""
        self.port.write_lines(lines)
        sentence = self._tap.sentence
        name = self.name
        for line in lines:
            sentence(name, line)

    def close(self) -> None:
        self.port.close()
