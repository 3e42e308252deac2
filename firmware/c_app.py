"""The C node as the autopilot process: `autopilot run --firmware c`.

The production firmware in C (`firmware/c/app/`: HAL, NMEA 2000, fast packet, address claim, settings
store, the core) on the host test board (`firmware/c/build/host/libapapp.so`, `firmware.hal.c_node.CNode`),
driven by a python-can bus: every frame received is handed to the C node as it came, the node's
`ap_app_poll` runs (in lockstep a step on each System Time 126992, exactly as `firmware.node.AutopilotNode`),
and every frame it sent goes out on the bus, in order. The Python side does no decoding and no encoding:
it is the board's CAN driver.

* **The bank.** The C image's generated tables hold the paper bank at 0.1 s (`gen/ap_tables.h`). For another
  bank (the stand's container `linearized` bank, a bank file, another `--ts` or `--beta`) the Python side
  builds the configuration as `autopilot run` does (`firmware.node.build_design`), packs it into the C
  record from the library's own descriptor (`CNode.set_config`) and the host board hands it to the node at
  boot (`ap_app_params_t.config`); the node applies its settings store over it, as it does over the
  generated table. So one build serves every bank: no table per bank.
* **The settings store.** `--settings FILE` is the node's non-volatile memory: its bytes are loaded into the
  board's store before boot; each write of the node (a changed rudder limit, ...) is written back to the
  file (the bytes that changed, fsync'd), so the Python node reads the same file after it.
* **The bus.** On a `ZenohBus` a tick's frames leave as one sample and a received sample goes to the C node
  in one call (`ZenohBus.recv_packed` / `send_packed`: the sample's bytes, no `can.Message` per frame); on
  any other python-can bus (socketcan, virtual, ...) frame by frame.
* **What it supports.** As its own process the all-NMEA 2000 wiring (heading, rate of turn and speed from
  127250, 127251, 128259). In the stand's process also heading and speed as NMEA 0183 (`ports`: the
  in-process line ports it reads, the board's second UART, `ap_app_params_t.n0183_sensors`,
  `app/ap_n0183.c`): every line waiting is handed to the node before its poll, as `AutopilotNode.service`
  reads its ports before the bus. The C node sends no NMEA 0183 (no HTD, TXT or ALR). Commands accepted by
  NAME (up to 4), by address (up to 4) or from any source.
"""

from __future__ import annotations

import ctypes
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import can

from bus.can_message import extended_message
from bus.cli_common import UsageError
from bus.packed_frames import CAN_EFF_FLAG, CAN_EFF_MASK, HEADER
from firmware.core import io as core_io
from firmware.hal.accept import AcceptPolicy
from firmware.hal.c_node import RX_FN, TX_FN, CNode, build
from firmware.settings import SLOT_SIZE

#: what `autopilot run --firmware` takes: the Python node (`firmware/node.py`, the default) or the C node
FIRMWARES = ("python", "c")
FIRMWARE_HELP = ("the autopilot firmware: python (the Python node, firmware/node.py: default) | c (the C "
                 "node, firmware/c/app on the host board through ctypes: all-NMEA 2000 wiring only)")
ACCEPT_MAX = 4
#: a packed frame's head (`host_push_packed` / `host_take_packed`: `bus.packed_frames`, the Zenoh sample's
#: layout): the SocketCAN id with bit 31 = extended, the data length, the flags
_HEAD = HEADER
_EFF = CAN_EFF_FLAG
#: the most frames handed to the node in one batch: fewer than its message queue per poll (`MSGQ_LEN` 16
#: in app/ap_app.c), so that it takes every one of them in this poll, as it would have through its driver
BATCH_MAX = 15


class CAppUnavailable(RuntimeError):
    """The C node's host library did not build or load (the message is one line)."""


def load_lib() -> Path:
    """Build the C node's host library (`make -C firmware/c app-lib`); CAppUnavailable on failure."""
    try:
        return build()
    except (RuntimeError, OSError) as exc:
        lines = [ln for ln in str(exc).strip().splitlines() if ln.strip()]
        err = next((ln for ln in lines if "error" in ln.lower() and not ln.startswith("make")),
                   lines[-1] if lines else str(exc))
        raise CAppUnavailable(f"the C node did not build ({err.strip()[:200]})") from None


def check_supported(heading_from: str, speed_from: str, policy: AcceptPolicy, nmea: list[str] | None) -> None:
    """UsageError (one line) for what the C node cannot do."""
    if heading_from != "n2k" or speed_from != "n2k":
        raise UsageError("--firmware c: the C node has no NMEA 0183 port: the all-NMEA 2000 wiring only "
                         "(--heading-from n2k --speed-from n2k)")
    if nmea and nmea != ["none"]:
        raise UsageError("--firmware c: the C node has no NMEA 0183 port (--nmea none, or leave it out)")
    if policy.ports:
        raise UsageError("--firmware c: --accept-from port:... is an NMEA 0183 port; the C node accepts "
                         "name:, addr: and any")
    if len(policy.names) > ACCEPT_MAX or len(policy.addresses) > ACCEPT_MAX:
        raise UsageError(f"--firmware c: at most {ACCEPT_MAX} --accept-from names and {ACCEPT_MAX} addresses")


def defaults_image() -> bytes:
    """A settings store holding the defaults (`firmware.settings.DEFAULTS`) in one valid slot."""
    from firmware.settings import DEFAULTS, MemEeprom, SettingsStore

    ram = MemEeprom()
    SettingsStore(ram).save(DEFAULTS)
    return bytes(ram.data)


class SettingsMirror:
    """The node's non-volatile store mirrored to a settings file (`firmware.settings.FileEeprom`'s image)."""

    def __init__(self, path: str | Path) -> None:
        from firmware.settings import FileEeprom

        self.eeprom = FileEeprom(path)
        self.image = self.eeprom.read(0, 2 * SLOT_SIZE)

    def sync(self, node: CNode) -> int:
        """Write the bytes the node changed since the last sync; the number of bytes written."""
        new = node.nv(2 * SLOT_SIZE)
        old = self.image
        if new == old:
            return 0
        lo = next(i for i in range(len(new)) if new[i] != old[i])
        hi = next(i for i in range(len(new) - 1, -1, -1) if new[i] != old[i]) + 1
        self.eeprom.write(lo, new[lo:hi])
        self.image = new
        return hi - lo


class CAppNode:
    """The C node on a python-can bus (the autopilot process of `autopilot run --firmware c`)."""

    def __init__(self, bus: can.BusABC, cfg: core_io.Config | None, *, lockstep: bool = True,
                 policy: AcceptPolicy | None = None, address: int = 20, unique: int = 0x0A0001,
                 settings_path: str | Path | None = None, lib: Path | None = None,
                 clock: Callable[[], float] | None = None, board_clock: bool = False,
                 direct: bool = False, ports: Sequence[Any] = ()) -> None:
        pol = policy or AcceptPolicy()
        self.bus = bus
        self.lockstep = lockstep
        self.policy = pol
        self.settings: SettingsMirror | None = None
        if settings_path is not None:
            self.settings = SettingsMirror(settings_path)
            nv = self.settings.image
        else:  # no store: the defaults, as the Python node without --settings (no settings alarm)
            nv = defaults_image()
        #: NMEA 0183 line ports (`read_lines`) of heading and speed: the board's second UART
        self.ports = list(ports)
        self.c = CNode(lockstep=lockstep, address=address, unique=unique, accept_any=pol.any,
                       names=sorted(pol.names), addrs=sorted(pol.addresses), nv=nv, lib=lib,
                       n0183=bool(self.ports))
        self._push_line = self.c.lib.host_push_line
        self.lines_in = 0
        self.c.set_config(cfg)
        #: lockstep on `clock` (the stand's simulated clock, as its in-process Python node), not System Time
        self.board_clock = bool(board_clock and lockstep and clock is not None)
        if self.board_clock:
            self.c.use_clock(True)
        self.ticks = 0
        self.frames_in = 0
        self.frames_out = 0
        self.rx_malformed = 0
        self.settings_saves = 0
        self._nv_writes = 0
        #: real time: the board's milliseconds from this clock (s; default the monotonic clock)
        self.clock: Callable[[], float] = clock if clock is not None else time.monotonic
        self._t0 = self.clock()
        # the Zenoh bus's sample path (no can.Message per frame), else python-can's frame by frame
        self._recv_packed: Callable[[float], bytes | None] | None = getattr(bus, "recv_packed", None)
        self._send_packed: Callable[[bytes, int], None] | None = getattr(bus, "send_packed", None)
        if getattr(bus, "filters", None) or getattr(bus, "receive_own_messages", False):
            self._recv_packed = None  # python-can's filtering (and own frames) only on its own path
        #: `direct`: this side is the board's CAN driver, called by the node as it reads and writes (the
        #: Python node's order of bus operations: the stand in process, whose fault injector draws a random
        #: number per frame), instead of frames handed in before a poll and taken after it
        self.direct = direct
        self._io_error: BaseException | None = None
        #: with `direct`: `batch()` True when the bus under the node does nothing to a frame and holds few
        #: (the stand's fault injector idle, at most `BATCH_MAX` frames waiting): then the frames waiting go
        #: to the node in one call before its poll and the frames it sent leave after it, in order (the
        #: board's queue and log) instead of one driver callback each: the same frames in the same order
        #: on the wire and into the node, with no fault to draw a random number in between
        self.batch: Callable[[], bool] | None = None
        #: with `batch`: the frames waiting under the bus's pass-through layers, taken packed (the in-process
        #: bus's `take_packed`: `bus.packed_frames`' layout and their number), else None (`bus.recv`)
        self.batch_take: Callable[[], tuple[bytes, int]] | None = None
        self._io_on = False
        self._batched = False
        self.batches = 0  #: services run batched (`batch`)
        if direct:
            self._io = (RX_FN(self._rx_cb), TX_FN(self._tx_cb))
            self._set_io(True)

    def close(self) -> None:
        self.c.close()

    def start(self) -> None:
        """Power on: the node boots (settings, configuration, reset, its address claim) and sends."""
        self.c.set_millis(0)
        self._t0 = self.clock()
        if self.board_clock:
            self.c.set_now(self._t0)
        self.c.boot()
        if self._io_error is not None:
            exc, self._io_error = self._io_error, None
            raise exc
        self._send()

    # ---- the driver ---------------------------------------------------------------------------------
    def _set_io(self, on: bool) -> None:
        """The board's CAN driver: this side's callbacks (on) or the board's queue and log (off)."""
        if on != self._io_on:
            self._io_on = on
            if on:
                self.c.set_io(*self._io)
            else:
                self.c.lib.host_set_io(None, None)

    def _push_batch(self) -> None:
        """Every frame waiting on the bus into the board's queue, packed, in one call."""
        take = self.batch_take
        if take is not None:
            data, k = take()
        else:
            head = _HEAD.pack
            parts: list[bytes | bytearray] = []
            recv = self.bus.recv
            m = recv(0.0)
            while m is not None:
                if m.is_extended_id and not (m.is_remote_frame or m.is_error_frame or m.is_fd):
                    d = m.data
                    parts.append(head(m.arbitration_id | _EFF, len(d), 0))
                    parts.append(d)
                m = recv(0.0)
            data, k = b"".join(parts), len(parts) // 2
        if k:
            if self.c.push_packed(data) < 0:
                raise RuntimeError("the host board's receive queue is full")
            self.frames_in += k

    def _send_batch(self) -> None:
        """The frames the node sent in its poll (the board's log), onto the bus in order: by their parts
        where the bus takes them so (`send_frame`: the stand's idle handle), else as `can.Message`s."""
        data, k = self.c.take_packed()
        if k:
            bus = self.bus
            send = bus.send
            sf = getattr(bus, "send_frame", None)
            unpack = _HEAD.unpack_from
            off = 0
            for _ in range(k):
                aid, n, _flags = unpack(data, off)
                off += 6
                frame = data[off:off + n]
                # what `_tx_cb` sends: can.Message(arbitration_id=, is_extended_id=True, data=)
                if sf is None or not sf(aid & CAN_EFF_MASK, frame):
                    send(extended_message(aid & CAN_EFF_MASK, frame, None, 0.0, True))
                off += n
            self.frames_out += k

    def _rx_cb(self, fp: Any) -> int:
        try:
            recv = self.bus.recv
            while True:
                m = recv(0.0)
                if m is None:
                    return 0
                if m.is_extended_id and not (m.is_remote_frame or m.is_error_frame or m.is_fd):
                    break
            d = bytes(m.data)
            f = fp.contents
            f.id = m.arbitration_id
            f.len = len(d)
            ctypes.memmove(f.data, d, len(d))
            self.frames_in += 1
            return 1
        except BaseException as exc:  # never through C: raised again after the poll
            self._io_error = exc
            return 0

    def _tx_cb(self, fp: Any) -> int:
        try:
            f = fp.contents
            self.bus.send(can.Message(arbitration_id=f.id, is_extended_id=True, data=bytes(f.data[:f.len])))
            self.frames_out += 1
            return 0
        except BaseException as exc:
            self._io_error = exc
            return -1

    def _receive(self, timeout: float) -> int:
        """Hand the node what the bus has (waiting up to `timeout` s for the first); the frames handed."""
        n = 0
        rp = self._recv_packed
        c = self.c
        if rp is not None:
            sample = rp(timeout)
            while sample is not None:
                got = c.push_packed(sample)
                if got < 0:
                    if got == -2:
                        raise RuntimeError("the host board's receive queue is full")
                    self.rx_malformed += 1
                else:
                    n += got
                sample = rp(0.0)
            self.frames_in += n
            return n
        recv = self.bus.recv
        msg = recv(timeout)
        push = c.lib.host_push
        while msg is not None:
            if msg.is_extended_id and not (msg.is_remote_frame or msg.is_error_frame or msg.is_fd):
                d = bytes(msg.data)
                if push(msg.arbitration_id, len(d), d) != 0:
                    raise RuntimeError("the host board's receive queue is full")
                n += 1
            msg = recv(0.0)
        self.frames_in += n
        return n

    def _send(self) -> None:
        c = self.c
        sp = self._send_packed
        if self._batched:
            self._send_batch()
        elif sp is not None:
            data, k = c.take_packed()
            if k:
                sp(data, k)
                self.frames_out += k
        else:
            frames = c.take_tx()
            if frames:
                send = self.bus.send
                hold = getattr(self.bus, "hold", None)
                flush = getattr(self.bus, "flush", None)
                held = callable(hold) and callable(flush)
                if held:
                    hold()  # type: ignore[misc]
                try:
                    for aid, d in frames:
                        send(can.Message(arbitration_id=aid, is_extended_id=True, data=d))
                finally:
                    if held:
                        flush()  # type: ignore[misc]
                self.frames_out += len(frames)
        if self.settings is not None:
            w = c.nv_writes()
            if w != self._nv_writes:
                self._nv_writes = w
                if self.settings.sync(c):
                    self.settings_saves += 1

    def _read_lines(self) -> None:
        """Every line waiting on the NMEA 0183 ports into the board's line queue (the node reads them at
        the start of its poll, before the bus)."""
        push = self._push_line
        for p in self.ports:
            lines = p.read_lines()
            for line in lines:
                b = line.encode("latin-1", "replace")
                if push(b, len(b)) != 0:
                    raise RuntimeError("the host board's NMEA 0183 line queue is full")
            self.lines_in += len(lines)

    def service(self, timeout: float = 0.0) -> int:
        """Read what waits on the NMEA 0183 ports and on the bus (up to `timeout` s for the first frame),
        poll the node, send what it sent; the ticks it stepped."""
        if self.ports:
            self._read_lines()
        batch = self.batch
        self._batched = self.direct and timeout <= 0 and batch is not None and batch()
        if self._batched:
            self.batches += 1
            self._set_io(False)
            self._push_batch()
        elif self.direct:
            self._set_io(True)
            if timeout > 0:  # wait for the first frame, which then waits in the board's queue
                m = self.bus.recv(timeout)
                if m is not None and m.is_extended_id and not (m.is_remote_frame or m.is_error_frame
                                                               or m.is_fd):
                    self.c.push([(m.arbitration_id, bytes(m.data))])
                    self.frames_in += 1
        else:
            self._receive(timeout)
        if self.board_clock:
            self.c.set_now(self.clock())
        elif not self.lockstep:
            self.c.set_millis(int((self.clock() - self._t0) * 1000.0))
        n = self.c.poll()
        if self._io_error is not None:
            exc, self._io_error = self._io_error, None
            raise exc
        self._send()
        self.ticks += n
        return n

    def step(self) -> None:
        """Real time: the board's timer fires (`ap_task_tick`) and the node runs the tick at once."""
        self.c.tick()
        self.service(0.0)

    def run_lockstep(self, idle_timeout: float, max_ticks: int | None, stop: Callable[[], bool]) -> None:
        """A step per System Time until `stop()`, `max_ticks` steps, or `idle_timeout` s without one (before
        the first at least 60 s), as `AutopilotNode.run_lockstep`."""
        last = time.monotonic()
        while not stop():
            n = self.service(0.01)
            now = time.monotonic()
            if n:
                last = now
                if max_ticks is not None and self.ticks >= max_ticks:
                    break
            elif now - last > (idle_timeout if self.ticks else max(idle_timeout, 60.0)):
                break

    def run_realtime(self, duration: float | None, stop: Callable[[], bool], ts: float) -> None:
        """Real time: the board's timer (`ap_task_tick`) every `ts` s of the monotonic clock, deadline based
        (the next deadline is the previous one plus ts); the node runs the tick in its next poll."""
        t_start = time.monotonic()
        next_t = t_start + ts
        while not stop():
            now = time.monotonic()
            if duration is not None and now - t_start >= duration:
                break
            if now < next_t:
                self.service(min(next_t - now, 0.05))
                continue
            self.c.tick()
            self.service(0.0)
            next_t += ts
            if time.monotonic() > next_t:  # late: the node counts the overrun (a tick marked due twice)
                next_t = time.monotonic() + ts

    def summary(self) -> dict[str, Any]:
        """The run's figures, under the Python node's names where it has them (`AutopilotNode.summary`)."""
        cnt = self.c.counters()
        out = self.c.outputs()
        hal = {k: v for k, v in cnt.items() if not k.startswith(("n2k.", "node.", "accepted.", "ignored."))}
        res: dict[str, Any] = {
            "firmware": "c",
            "ticks": self.ticks,
            "core": "c",
            "clock": "lockstep" if self.lockstep else "realtime",
            "address": self.c.address,
            "time_frames": cnt.get("node.time_frames", 0),
            "settings_saves": self.settings_saves,
            "hal": {"dropped_total": sum(hal.values()), "dropped": {k: v for k, v in hal.items() if v}},
            "n2k": {k[4:]: v for k, v in cnt.items() if k.startswith("n2k.")},
            "frames_in": self.frames_in,
            "frames_out": self.frames_out,
            "rx_malformed": self.rx_malformed,
            "lines_in": self.lines_in,
            "accept_from": self.policy.describe(),
        }
        res.update(out)
        return res
