"""The C node (firmware/c/app/, the whole autopilot firmware in C) on the host test board, and the Python
node (`firmware.node.AutopilotNode`) beside it, fed the same frames.

`CNode` loads `firmware/c/build/host/libapapp.so` (`make -C firmware/c app-lib`: the core, the application
and `app/host/host_board.c`, a HAL on plain memory) from a private copy, so that each node starts from its
own static RAM (a power-on); `PyNode` is `AutopilotNode` (all-NMEA 2000 wiring, lockstep) on a bus that
hands it the frames given and keeps the frames it sends. Both take the same batches of frames (`push`,
then `poll`: one `AutopilotNode.service`), and both show their frames sent (`take_tx`), their counters
under one set of names (the HAL's drop keys, `accepted.*`, `ignored.*`, `n2k.*`, `node.*`) and their
settings store's bytes. `candump_batches` cuts a recorded stand run into the batches a lockstep autopilot
sees (every frame up to and including each System Time, without the autopilot's own); `compare` runs
both on them and returns the differences (tests/firmware/test_c_node.py; `python -m firmware.hal.c_node
CANDUMP` prints the comparison of a run folder's log).
"""

from __future__ import annotations

import argparse
import ctypes
import os
import shutil
import subprocess
import sys
import tempfile
from collections import deque
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, cast

import can

from bus.cli_common import UsageError
from bus.logfiles import parse_candump, read_log_text
from bus.n2k.claim import make_name
from firmware.core import io as core_io
from firmware.hal.accept import AcceptPolicy
from firmware.settings import SLOT_SIZE

C_DIR = Path(__file__).resolve().parent.parent / "c"
LIB = C_DIR / "build" / "host" / "libapapp.so"
PGN_TIME = 126992
Frame = tuple[int, bytes]
_TX_BUF = 14 * 512  #: bytes of the packed transmit buffer (512 frames of 14 bytes)


def build(target: str = "app-lib") -> Path:
    """Build the host library (make -s -C firmware/c app-lib); its path."""
    r = subprocess.run(["make", "-s", "-C", str(C_DIR), target], capture_output=True, text=True)
    if r.returncode != 0:
        raise RuntimeError(f"make {target} failed: {(r.stderr or r.stdout).strip()[-2000:]}")
    return LIB


class _CanFrame(ctypes.Structure):
    _fields_ = [("id", ctypes.c_uint32), ("len", ctypes.c_uint8), ("data", ctypes.c_uint8 * 8)]


#: the host board's CAN driver callbacks (`host_set_io`)
RX_FN = ctypes.CFUNCTYPE(ctypes.c_int, ctypes.POINTER(_CanFrame))
TX_FN = ctypes.CFUNCTYPE(ctypes.c_int, ctypes.POINTER(_CanFrame))


class CNode:
    """The C node on the host test board (a private copy of the library: its own static RAM)."""

    def __init__(self, *, lockstep: bool = True, address: int = 20, unique: int = 0x0A0001,
                 accept_any: bool = False, names: Sequence[int] = (), addrs: Sequence[int] = (),
                 nv: bytes | None = None, lib: Path | None = None, n0183: bool = False) -> None:
        src = lib if lib is not None else LIB
        self._dir = tempfile.mkdtemp(prefix="apapp-")
        path = os.path.join(self._dir, "libapapp.so")
        shutil.copyfile(src, path)
        self.lib = lib_ = ctypes.CDLL(path)
        lib_.host_tx_frame.restype = ctypes.POINTER(_CanFrame)
        lib_.host_counter.restype = ctypes.c_uint32
        lib_.host_counter_name.restype = ctypes.c_char_p
        lib_.host_nv.restype = ctypes.POINTER(ctypes.c_uint8)
        lib_.host_address.restype = ctypes.c_uint8
        lib_.host_push.argtypes = [ctypes.c_uint32, ctypes.c_uint8, ctypes.c_char_p]
        lib_.host_reset()
        n_names = (ctypes.c_uint64 * 4)(*list(names)[:4])
        n_addrs = (ctypes.c_uint8 * 4)(*list(addrs)[:4])
        lib_.host_set_params(ctypes.c_uint8(1 if lockstep else 0), ctypes.c_uint8(address),
                             ctypes.c_uint32(unique), ctypes.c_uint8(1 if accept_any else 0),
                             ctypes.c_uint8(min(4, len(names))), n_names, ctypes.c_uint8(min(4, len(addrs))),
                             n_addrs)
        if n0183:  # heading and speed from the NMEA 0183 port (the host board's line queue)
            lib_.host_set_n0183(ctypes.c_uint8(1))
        if hasattr(lib_, "host_push_line"):  # (a library built before the NMEA 0183 input has none)
            lib_.host_push_line.argtypes = [ctypes.c_char_p, ctypes.c_uint]
        if nv is not None:
            self.set_nv(nv)
        self._names = [lib_.host_counter_name(i).decode() for i in range(lib_.host_counter_count())]
        lib_.ap_app_poll.restype = ctypes.c_int
        lib_.host_push_packed.argtypes = [ctypes.c_char_p, ctypes.c_uint, ctypes.c_void_p]
        lib_.host_push_packed.restype = ctypes.c_int
        lib_.host_take_packed.argtypes = [ctypes.c_void_p, ctypes.c_uint, ctypes.c_void_p]
        lib_.host_take_packed.restype = ctypes.c_uint
        lib_.host_set_now.argtypes = [ctypes.c_double]
        lib_.host_set_now.restype = None
        lib_.host_use_clock.argtypes = [ctypes.c_int]
        lib_.host_set_config.argtypes = [ctypes.c_char_p, ctypes.c_uint]
        lib_.host_set_config.restype = ctypes.c_int
        self._txbuf = ctypes.create_string_buffer(_TX_BUF)
        self._txbuf_addr = ctypes.addressof(self._txbuf)
        self._n_out = ctypes.c_uint(0)
        self._n_out_addr = ctypes.addressof(self._n_out)
        self._skipped = ctypes.c_uint(0)
        self._skipped_addr = ctypes.addressof(self._skipped)

    # ---- the configuration (a bank other than the image's) --------------------------------------------
    def config_record(self) -> Any:
        """The C configuration record (`firmware.c.harness.Record`), from the library's own descriptor."""
        from firmware.c.harness import records_of

        return records_of(self.lib)["config"]

    def set_config(self, cfg: core_io.Config | None) -> None:
        """The configuration the settings store is applied over at the next boot: `cfg` (a bank's, built by
        `firmware.design.config.build_design`) packed into the C record, or None for the image's generated
        table (`gen/ap_tables.h`)."""
        if cfg is None:
            self.lib.host_set_config(None, 0)
            return
        from firmware.c.equivalence import out_of_type, py_values

        rec = self.config_record()
        vals = py_values(rec, cfg)
        bad = out_of_type(rec, vals)
        if bad:
            raise ValueError(f"the configuration does not fit the C record: {', '.join(bad[:3])}")
        blob = bytes(rec.from_values(vals))
        if self.lib.host_set_config(blob, len(blob)) != 0:
            raise ValueError(f"the C record is {self.lib.host_config_size()} bytes, not {len(blob)}")

    def config_in_use(self) -> tuple[int, ...]:
        """The configuration the node runs (after `boot`), as the record's values in wire order."""
        rec = self.config_record()
        self.lib.host_config_in_use.restype = ctypes.POINTER(rec.ctype)
        return tuple(rec.to_values(self.lib.host_config_in_use().contents))

    # ---- frames packed as a Zenoh CAN sample (bus/transports/zenoh_bus.py) ---------------------------------
    def push_packed(self, payload: bytes) -> int:
        """Queue every frame of one packed sample; the frames queued (-1: a part did not parse, the frames
        before it queued; -2: the receive queue is full). Frames that are not NMEA 2000 (standard, remote,
        error, FD) are skipped: `skipped`."""
        n: int = self.lib.host_push_packed(payload, len(payload), self._skipped_addr)
        return n

    @property
    def skipped(self) -> int:
        return int(self._skipped.value)

    def take_packed(self) -> tuple[bytes, int]:
        """The frames sent since the last take, packed as one sample, and their number (the log cleared)."""
        lib = self.lib
        n_bytes = lib.host_take_packed(self._txbuf_addr, _TX_BUF, self._n_out_addr)
        frames = self._n_out.value
        if not frames:
            return b"", 0
        data = self._txbuf.raw[:n_bytes]
        while lib.host_tx_count():  # more than a buffer's worth (never in a tick; a boot's burst at most)
            more = lib.host_take_packed(self._txbuf_addr, _TX_BUF, self._n_out_addr)
            data += self._txbuf.raw[:more]
            frames += self._n_out.value
        return data, frames

    def outputs(self) -> dict[str, int]:
        """The core's outputs the Python node's summary shows (mode, controller, ...), from the C record."""
        from firmware.c.harness import records_of

        rec = records_of(self.lib)["outputs"]
        self.lib.host_outputs.restype = ctypes.POINTER(rec.ctype)
        o = self.lib.host_outputs().contents
        return {k: int(getattr(o, k)) for k in ("mode", "controller", "switches", "alarms", "alarms_unacked",
                                                "heading_to_steer", "rudder_order")}

    def nv_writes(self) -> int:
        return int(self.lib.host_nv_writes())

    def close(self) -> None:
        shutil.rmtree(self._dir, ignore_errors=True)

    def set_nv(self, data: bytes) -> None:
        p = self.lib.host_nv()
        for i, b in enumerate(data[:256]):
            p[i] = b

    def nv(self, n: int = 2 * SLOT_SIZE) -> bytes:
        p = self.lib.host_nv()
        return bytes(p[i] for i in range(n))

    def tear_next_write(self, keep: int) -> None:
        """The next settings write keeps only its first `keep` bytes (a power cut mid-write)."""
        self.lib.host_nv_tear(ctypes.c_int(keep))

    def set_io(self, rx: Any, tx: Any) -> None:
        """This side as the board's CAN driver (`RX_FN` / `TX_FN` callbacks, kept here), or None, None."""
        self._io = (rx, tx)  # the callbacks must outlive every call into the node
        self.lib.host_set_io(rx, tx)

    def use_clock(self, on: bool = True) -> None:
        """Lockstep on this side's clock (`set_now`, s) from the next boot instead of the System Time's (the
        Python node given a `clock`, as the stand's in-process node is)."""
        self.lib.host_use_clock(1 if on else 0)

    def set_now(self, t: float) -> None:
        self.lib.host_set_now(t)

    def set_millis(self, ms: int) -> None:
        self.lib.host_set_millis(ctypes.c_uint32(ms & 0xFFFFFFFF))

    def boot(self) -> None:
        self.lib.ap_app_boot()

    def push(self, frames: Iterable[Frame | str]) -> None:
        """Frames onto the CAN queue; a str is an NMEA 0183 line for the second UART."""
        for item in frames:
            if isinstance(item, str):
                b = item.encode("latin-1", "replace")
                if self.lib.host_push_line(b, len(b)) != 0:
                    raise RuntimeError("the host board's line queue is full")
                continue
            aid, data = item
            if self.lib.host_push(aid, len(data), bytes(data)) != 0:
                raise RuntimeError("the host board's receive queue is full")

    def poll(self) -> int:
        n: int = self.lib.ap_app_poll()
        return n

    def tick(self) -> None:
        """The timer interrupt (real time)."""
        self.lib.ap_task_tick()

    def take_tx(self) -> list[Frame]:
        lib = self.lib
        out = []
        for i in range(lib.host_tx_count()):
            f = lib.host_tx_frame(i).contents
            out.append((int(f.id), bytes(f.data[: f.len])))
        lib.host_tx_clear()
        return out

    def counters(self) -> dict[str, int]:
        return {n: int(self.lib.host_counter(i)) for i, n in enumerate(self._names)}

    @property
    def address(self) -> int:
        return int(self.lib.host_address())


class _QueueBus:
    """What `N2kNode` needs of a python-can bus: frames handed in (`inbox`), frames sent kept (`sent`)."""

    def __init__(self) -> None:
        self.inbox: deque[can.Message] = deque()
        self.sent: list[Frame] = []

    def send(self, msg: can.Message, timeout: float | None = None) -> None:
        self.sent.append((msg.arbitration_id, bytes(msg.data)))

    def recv(self, timeout: float | None = None) -> can.Message | None:
        return self.inbox.popleft() if self.inbox else None


class _LineQueue:
    """What `AutopilotNode` needs of an NMEA 0183 port: lines handed in, lines written kept."""

    name = "local:sensors"

    def __init__(self) -> None:
        self.inbox: list[str] = []
        self.written: list[str] = []

    def read_lines(self) -> list[str]:
        out, self.inbox = self.inbox, []
        return out

    def wait_lines(self, timeout: float) -> list[str]:
        return self.read_lines()

    def write_line(self, line: str) -> None:
        self.written.append(line)


class PyNode:
    """The Python node as `autopilot run --heading-from n2k --speed-from n2k` builds it (the paper bank at
    0.1 s, the settings from `nv`), on a queue bus; `n0183`: `--heading-from n0183 --speed-from n0183` with
    one NMEA 0183 port (a queue of lines)."""

    def __init__(self, *, lockstep: bool = True, address: int = 20, unique: int = 0x0A0001,
                 accept_any: bool = False, names: Sequence[int] = (), addrs: Sequence[int] = (),
                 nv: bytes | None = None, clock: Callable[[], float] | None = None,
                 n0183: bool = False) -> None:
        from firmware.hal.settings_file import SettingsFile
        from firmware.node import AutopilotNode, build_config

        self._dir = tempfile.mkdtemp(prefix="appy-")
        path = Path(self._dir) / "settings.eeprom"
        path.write_bytes((nv if nv is not None else b"\xff" * (2 * SLOT_SIZE))[: 2 * SLOT_SIZE])
        self.store = SettingsFile(path)
        self.path = path
        cfg = build_config("paper", None, 0.1, self.store.settings)
        specs = (["any"] if accept_any else []) + [f"name:0x{n:016X}" for n in names] + \
            [f"addr:{a}" for a in addrs]
        self.bus = _QueueBus()
        self.port = _LineQueue()
        wiring = "n0183" if n0183 else "n2k"
        self.node = AutopilotNode(
            cast(can.BusABC, self.bus), [self.port] if n0183 else [], cfg, lockstep=lockstep,
            heading_from=wiring, speed_from=wiring,
            policy=AcceptPolicy.parse(specs), name=make_name("autopilot", unique), address=address,
            boot_alarms=core_io.ALARM_SETTINGS_CORRUPT if self.store.corrupt else 0, settings=self.store,
            clock=clock)

    def close(self) -> None:
        shutil.rmtree(self._dir, ignore_errors=True)

    def boot(self) -> None:
        self.node.start()

    def push(self, frames: Iterable[Frame | str]) -> None:
        for item in frames:
            if isinstance(item, str):
                self.port.inbox.append(item)
                continue
            aid, data = item
            self.bus.inbox.append(can.Message(arbitration_id=aid, is_extended_id=True, data=data))

    def poll(self) -> int:
        return self.node.service(0.0)

    def take_tx(self) -> list[Frame]:
        out, self.bus.sent = self.bus.sent, []
        return out

    def counters(self) -> dict[str, int]:
        n = self.node
        latch = n.latch
        c: dict[str, int] = dict(latch.drops)
        c.update({f"accepted.{k}": v for k, v in latch.accepted.items()})
        c.update({f"ignored.{k}": v for k, v in latch.ignored.items()})
        c.update({f"n2k.{k}": v for k, v in n.n2k.counters.items()})
        c.update({"node.ticks": n.ticks, "node.time_frames": n.time_frames,
                  "node.settings_saves": n.settings_saves})
        unread = sum(latch.skipped.values())  # well-formed sentences the node does not use
        if unread:
            c["n0183.unread"] = unread
        return c

    def nv(self) -> bytes:
        return self.path.read_bytes()[: 2 * SLOT_SIZE].ljust(2 * SLOT_SIZE, b"\xff")

    @property
    def address(self) -> int:
        return int(self.node.n2k.address)


def candump_batches(text: str, autopilot: int = 20) -> list[list[Frame]]:
    """A recorded lockstep run as the autopilot saw it: the frames of the others (source != `autopilot`),
    cut after each System Time 126992 (one batch per tick; the frames before the first tick and after the
    last one are batches too)."""
    batches: list[list[Frame]] = [[]]
    for line in text.splitlines():
        msg = parse_candump(line)
        if msg is None or not msg.is_extended_id or msg.is_remote_frame:
            continue
        aid = msg.arbitration_id
        if aid & 0xFF == autopilot:
            continue
        batches[-1].append((aid, bytes(msg.data)))
        if ((aid >> 8) & 0x3FFFF) == PGN_TIME and (aid >> 16) & 0xFF >= 240:
            batches.append([])
    return [b for b in batches if b]


@dataclass
class Comparison:
    batches: int = 0
    ticks: int = 0
    frames: int = 0
    orders: int = 0
    mismatches: list[str] = field(default_factory=list)
    counters_c: dict[str, int] = field(default_factory=dict)
    counters_py: dict[str, int] = field(default_factory=dict)
    pgns: dict[int, int] = field(default_factory=dict)  # frames per PGN the Python node sent

    def counter_mismatches(self) -> list[str]:
        """Counters that differ (each C counter against the Python one of its name, and every Python
        counter the C node does not have)."""
        out = []
        for k in sorted(set(self.counters_c) | set(self.counters_py)):
            a, b = self.counters_c.get(k), self.counters_py.get(k, 0)
            if a is None:
                if b:
                    out.append(f"{k}: the C node has no such counter (Python {b})")
            elif a != b:
                out.append(f"{k}: C {a}, Python {b}")
        return out


def compare(batches: Sequence[Sequence[Frame]], c: Any, py: Any, *, limit: int = 20) -> Comparison:
    """Boot both, feed both every batch, compare the frames each sends after each batch byte for byte."""
    res = Comparison()
    c.boot()
    py.boot()
    _cmp(res, -1, c.take_tx(), py.take_tx(), limit)
    for i, b in enumerate(batches):
        c.push(b)
        py.push(b)
        n_c, n_py = c.poll(), py.poll()
        if n_c != n_py:
            res.mismatches.append(f"batch {i}: C stepped {n_c} times, Python {n_py}")
        res.ticks += n_py
        res.batches += 1
        _cmp(res, i, c.take_tx(), py.take_tx(), limit)
    res.counters_c = c.counters()
    res.counters_py = py.counters()
    return res


def _cmp(res: Comparison, i: int, tc: list[Frame], tp: list[Frame], limit: int) -> None:
    res.frames += len(tp)
    for aid, _ in tp:
        pgn = (aid >> 8) & 0x3FFFF
        res.pgns[pgn] = res.pgns.get(pgn, 0) + 1
    res.orders += sum(1 for aid, _ in tp if (aid >> 8) & 0x3FFFF == 127245)
    if tc == tp:
        return
    for k in range(max(len(tc), len(tp))):
        a = tc[k] if k < len(tc) else None
        b = tp[k] if k < len(tp) else None
        if a != b and len(res.mismatches) < limit:
            fa = "-" if a is None else f"{a[0]:08X}#{a[1].hex().upper()}"
            fb = "-" if b is None else f"{b[0]:08X}#{b[1].hex().upper()}"
            res.mismatches.append(f"batch {i} frame {k}: C {fa}, Python {fb}")


M4_REPLAY = C_DIR / "build" / "m4" / "app_replay.elf"


@dataclass
class M4Replay:
    """What the node sent on the Cortex-M4 (QEMU) after its boot and after each batch, and its instruction
    counts (QEMU -icount shift=0, SysTick)."""

    sent: list[list[Frame]]
    stats: dict[str, int]


def replay_input(batches: Sequence[Sequence[Frame]], *, lockstep: bool = True, accept_any: bool = False,
                 names: Sequence[int] = ()) -> bytes:
    b = bytearray(b"APRPL01\n") + bytes([(1 if lockstep else 0) | (2 if accept_any else 0), len(names[:4])])
    for n in names[:4]:
        b += n.to_bytes(8, "little")
    for batch in batches:
        for k, (aid, data) in enumerate(batch):
            end = 0x80 if k == len(batch) - 1 else 0
            b += aid.to_bytes(4, "little") + bytes([len(data) | end]) + bytes(data).ljust(8, b"\xff")
    return bytes(b)


def m4_replay(batches: Sequence[Sequence[Frame]], *, lockstep: bool = True, accept_any: bool = False,
              names: Sequence[int] = (), timeout: float = 600.0, elf: Path | None = None) -> M4Replay:
    """Run the node on the M4 under QEMU over `batches` (every batch non-empty); needs qemu-system-arm and
    the arm-none-eabi toolchain (`make -C firmware/c app-replay-m4`); `elf`: another tree's app_replay.elf
    (a baseline: bench/bench_pil.py), not rebuilt."""
    import json

    if elf is None:
        build("app-replay-m4")
    with tempfile.TemporaryDirectory(prefix="apm4-") as tmp:
        fin, fout = Path(tmp) / "in.bin", Path(tmp) / "out.bin"
        fin.write_bytes(replay_input(batches, lockstep=lockstep, accept_any=accept_any, names=names))
        args = f"arg=app_replay,arg={fin},arg={fout}"
        cmd = ["qemu-system-arm", "-M", "mps2-an386", "-nographic", "-monitor", "none", "-serial", "none",
               "-icount", "shift=0", "-semihosting-config", f"enable=on,target=native,{args}",
               "-kernel", str(elf or M4_REPLAY)]
        r = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout)
        if r.returncode != 0:
            raise RuntimeError(f"app_replay on QEMU failed ({r.returncode}): {(r.stdout + r.stderr)[-800:]}")
        out = fout.read_bytes()
    sent: list[list[Frame]] = []
    pos = 0
    while pos + 2 <= len(out):
        n = out[pos] | (out[pos + 1] << 8)
        pos += 2
        frames = []
        for _ in range(n):
            rec = out[pos : pos + 13]
            pos += 13
            frames.append((int.from_bytes(rec[:4], "little"), bytes(rec[5 : 5 + rec[4]])))
        sent.append(frames)
    stats = json.loads(r.stdout.strip().splitlines()[-1])
    return M4Replay(sent, stats)


def route_burst_batches(n_waypoints: int = 48, *, before: int = 10,
                        after: int = 5) -> tuple[list[list[Frame]], int]:
    """A lockstep run around the chart plotter's longest route burst: the plotter's claim, `before` ticks of
    the sensors (System Time, heading, rate of turn, rudder feedback, speed), then a tick whose batch carries
    the route of `n_waypoints` waypoints named as the stand's plotter names them (WP000, ...: 12 to a
    223-byte message, so 48 of them are 4 messages of 32 frames, the most a route sends: 128 frames)
    encoded by the plotter's own `route_messages` and sent as its node's fast packets, then `after` ticks.
    The batches and the index of the burst's batch (issue 16: a route burst's tick <= 20,000 M4
    instructions)."""
    from bus.devices.plotter import PLOTTER_ADDRESS, PLOTTER_NAME, ChartPlotter, RoutePoint
    from bus.n2k import ids, pgns
    from bus.n2k.fastpacket import FastPacketSender

    route = [RoutePoint(f"WP{i:03d}", 43.6 + 0.001 * i, 9.1 + 0.002 * i) for i in range(n_waypoints)]
    with can.Bus(interface="virtual", channel="route-burst", receive_own_messages=False) as vbus:
        msgs = ChartPlotter(vbus, lambda: 0.0, route).route_messages()
    sender = FastPacketSender()
    burst = [(ids.compose(6, pgns.ROUTE_WP_PGN, PLOTTER_ADDRESS, 255), fr)
             for p in msgs for fr in sender.frames(pgns.ROUTE_WP_PGN, p)]

    def tick(k: int) -> list[Frame]:
        sid = k % 250
        fields: list[tuple[int, int, int, dict[str, int]]] = [
            (3, 126992, 1, {"sid": sid, "source": 0, "date": 20000, "time": 1000 * k}),  # 0.1 s a tick
            (2, 127250, 1, {"sid": sid, "heading": 15708, "reference": 0}),
            (2, 127251, 1, {"sid": sid, "rate": 0}),
            (2, 127245, 3, {"instance": 0, "position": 0}),
            (2, 128259, 2, {"sid": sid, "speedWaterReferenced": 700})]
        return [(ids.compose(prio, pgn, src, 255), pgns.encode_raw(pgn, f)) for prio, pgn, src, f in fields]

    batches: list[list[Frame]] = [[(ids.compose(6, 60928, PLOTTER_ADDRESS, 255),
                                    PLOTTER_NAME.value.to_bytes(8, "little"))]]
    batches += [tick(k) for k in range(1, before + 1)]
    burst_at = len(batches)
    batches.append(burst + tick(before + 1))
    batches += [tick(k) for k in range(before + 2, before + 2 + after)]
    return batches, burst_at


def host_sent(batches: Sequence[Sequence[Frame]], c: CNode) -> list[list[Frame]]:
    """What a (fresh) C node on the host sent after its boot and after each batch."""
    c.boot()
    out = [c.take_tx()]
    for b in batches:
        c.push(b)
        c.poll()
        out.append(c.take_tx())
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m firmware.hal.c_node",
                                 description="Replay a recorded stand run (candump -L, all-NMEA 2000 wiring) "
                                 "into the C node and the Python node; compare every frame they send.")
    ap.add_argument("candump", help="candump.log or candump.log.gz of a lockstep stand run")
    ap.add_argument("--accept-name", action="append", default=[], metavar="0xNAME",
                    help="a NAME whose commands are accepted (the stand's panel: its claim in the log)")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args(argv)
    names = []
    for n in args.accept_name:
        try:
            names.append(int(n, 0))
        except ValueError:
            raise UsageError(f"--accept-name {n!r}: not a NAME (a number, 0x...)") from None
    try:
        batches = candump_batches(read_log_text(Path(args.candump)))
    except OSError as exc:
        raise UsageError(f"{args.candump}: cannot read the log: {exc.strerror or exc}") from None
    except (ValueError, EOFError) as exc:  # not a candump -L log (or a torn .gz)
        raise UsageError(f"{args.candump}: not a candump log: {exc}") from None
    if not any(((aid >> 8) & 0x3FFFF) == PGN_TIME for b in batches for aid, _ in b):
        raise UsageError(f"{args.candump}: no System Time 126992 in the log (not a lockstep stand run)")
    try:
        build()
    except (RuntimeError, OSError) as exc:  # no compiler, no make
        lines = str(exc).strip().splitlines()
        raise UsageError(f"cannot build the C node's host library: {lines[-1] if lines else exc}") from None
    c, py = CNode(names=names), PyNode(names=names)
    try:
        r = compare(batches, c, py)
    finally:
        c.close()
        py.close()
    bad = r.mismatches + r.counter_mismatches()
    if args.json:
        import json

        print(json.dumps({"ticks": r.ticks, "frames": r.frames, "orders": r.orders, "mismatches": bad}))
    else:
        for m in bad[:20]:
            print(m)
        print(f"c-node: {r.ticks} ticks, {r.frames} frames, {r.orders} orders, {len(bad)} mismatches")
    return 0 if not bad else 1


if __name__ == "__main__":
    try:
        sys.exit(main())
    except UsageError as exc:
        print(f"python -m firmware.hal.c_node: error: {exc}", file=sys.stderr)
        sys.exit(2)
