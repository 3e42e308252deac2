"""The PIL board (firmware/c/board/): the SLCAN line protocol on the host (ctypes), then the mps2-an386
image with the stub application on QEMU through python-can's slcan interface (firmware/pil.py): frames
byte for byte both ways, the SysTick task timer and its overrun flag, the emulated flash kept across a
restart of QEMU and a torn write, and the one-line errors of `autopilot pil` for a missing tool."""

from __future__ import annotations

import ctypes
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

import can
import pytest

from firmware import pil
from firmware.c import harness

pytestmark = pytest.mark.skipif(shutil.which("gcc") is None or shutil.which("make") is None,
                                reason="needs gcc and make")
needs_qemu = pytest.mark.skipif(shutil.which("qemu-system-arm") is None
                                or shutil.which("arm-none-eabi-gcc") is None,
                                reason="needs qemu-system-arm and gcc-arm-none-eabi")


# ---- the SLCAN module on the host ----------------------------------------------------------------------

class Slcan:
    def __init__(self) -> None:
        harness.make("slcan-host")
        self.lib = ctypes.CDLL(str(harness.BUILD / "host" / "libslcan.so"))
        self.lib.slcan_init()

    def line(self, text: str) -> bytes:
        for b in (text + "\r").encode():
            self.lib.slcan_rx_byte(ctypes.c_uint8(b))
        return self.drain()

    def drain(self) -> bytes:
        buf = (ctypes.c_uint8 * 4096)()
        n = self.lib.slcan_host_drain(buf, 4096)
        return bytes(buf[:n])

    def receive(self) -> tuple[int, bytes] | None:
        frame = (ctypes.c_uint8 * 16)()  # ap_can_frame_t: uint32 id, uint8 len, uint8 data[8] (+ pad)
        if not self.lib.slcan_can_receive(frame):
            return None
        raw = bytes(frame)
        return int.from_bytes(raw[:4], "little"), raw[5:5 + raw[4]]

    def send(self, can_id: int, data: bytes) -> int:
        frame = (ctypes.c_uint8 * 16)()
        frame[:4] = list(can_id.to_bytes(4, "little"))
        frame[4] = len(data)
        frame[5:5 + len(data)] = list(data)
        return int(self.lib.slcan_can_send(frame))


@pytest.fixture
def sl() -> Slcan:
    return Slcan()


def test_slcan_open_close_and_identity(sl: Slcan) -> None:
    assert sl.line("C") == b"\a"  # closed already: BEL (python-can sends C first; it ignores the BEL)
    assert sl.line("S6") == b"\a"  # NMEA 2000 is 250 kbit/s only
    assert sl.line("S5") == b"\r"
    assert sl.line("V") == b"V1016\r"
    assert sl.line("N") == b"NA386\r"
    assert sl.line("O") == b"\r"
    assert sl.line("O") == b"\a"  # open already
    assert sl.line("S5") == b"\a"  # not while open
    assert sl.line("Z0") == b"\r" and sl.line("Z1") == b"\a"
    assert sl.line("F") == b"F00\r"
    assert ctypes.c_uint32.in_dll(sl.lib, "slcan_host_closes").value == 0
    assert sl.line("C") == b"\r"
    assert ctypes.c_uint32.in_dll(sl.lib, "slcan_host_closes").value == 1


def test_slcan_frames_in_and_out(sl: Slcan) -> None:
    sl.line("S5")
    assert sl.send(0x09F11280, b"\x01\x02") == -1  # closed: dropped
    sl.line("O")
    assert sl.line("T09F1128080001020304050607") == b"Z\r"
    assert sl.line("T1DF011200") == b"Z\r"  # DLC 0
    assert sl.receive() == (0x09F11280, bytes(range(8)))
    assert sl.receive() == (0x1DF01120, b"")
    assert sl.receive() is None
    assert sl.send(0x09F11214, bytes([0xAB, 0x00, 0xFF])) == 0
    assert sl.send(0x00000001, b"") == 0
    assert sl.drain() == b"T09F112143AB00FF\rT000000010\r"
    for bad in ("T09F112808000102", "T09F11280900", "T2FFFFFFF0", "TXYZ", "T09F11280800010203040506070",
                "t1230", "Q", "T" + "0" * 40):
        assert sl.line(bad) in (b"\a", b"z\r"), bad
    assert sl.receive() is None  # nothing malformed reached the node
    assert sl.line("t12321122") == b"z\r"  # a standard frame: counted and dropped
    assert sl.receive() is None


def test_slcan_receive_queue_full_is_refused_and_flagged(sl: Slcan) -> None:
    sl.line("S5")
    sl.line("O")
    replies = [sl.line(f"T{0x09F11200 + i:08X}1{i & 0xFF:02X}") for i in range(24)]
    assert replies[:16] == [b"Z\r"] * 16 and replies[16:] == [b"\a"] * 8  # SLCAN_RXQ = 16
    assert sl.line("F") == b"F01\r" and sl.line("F") == b"F00\r"
    got = [sl.receive() for _ in range(17)]
    assert got[15] == (0x09F1120F, b"\x0f") and got[16] is None


def test_slcan_whole_lines_parsed_in_place(sl: Slcan) -> None:
    """The board's way in: a complete line at a time (slcan_line), the frame returned, the reply queued;
    hex digits of either case, anything else refused."""
    frame = (ctypes.c_uint8 * 16)()

    def line(text: str, n: int | None = None) -> tuple[int, bytes]:
        raw = text.encode()
        got = sl.lib.slcan_line(raw, len(raw) if n is None else n, frame)
        return int(got), sl.drain()

    assert line("S5") == (0, b"\r") and line("O") == (0, b"\r")
    assert line("T09f11280" "8" "0001020304a5bcff") == (1, b"Z\r")
    raw = bytes(frame)
    assert int.from_bytes(raw[:4], "little") == 0x09F11280 and raw[4] == 8
    assert raw[5:13] == bytes([0, 1, 2, 3, 4, 0xA5, 0xBC, 0xFF])
    for bad in ("T09F1128G1FF", "T09F11280100G", "T09F1128/1FF", "T09F11280:1FF", "T09F11280900"):
        assert line(bad) == (0, b"\a"), bad
    assert line("T" + "0" * 40, 33) == (0, b"\a")  # longer than a slot: BEL


def test_slcan_listen_only_refuses_transmit(sl: Slcan) -> None:
    sl.line("S5")
    assert sl.line("L") == b"\r"
    assert sl.line("T09F1128080001020304050607") == b"\a"
    assert sl.send(0x09F11214, b"\x01") == 0  # the node's frames still reach the host


# ---- the host's end of the line -----------------------------------------------------------------------

def test_a_batch_of_frames_goes_out_in_one_write_with_nodelay() -> None:
    """firmware/pil.py's host path: python-can's slcan formats each frame as its send() would, the lines
    go out in one write (one segment: QEMU's UART reads the socket a byte at a time, the host need not
    wait between frames), and the host's socket has TCP_NODELAY (pyserial leaves Nagle on)."""
    import socket

    srv = socket.socket()
    srv.bind(("127.0.0.1", 0))
    srv.listen(1)
    port = srv.getsockname()[1]
    bus = can.Bus(interface="slcan", channel=f"socket://127.0.0.1:{port}", bitrate=250000, sleep_after_open=0)
    peer, _ = srv.accept()
    try:
        peer.settimeout(10)
        got = b""
        while not got.endswith(b"O\r"):
            got += peer.recv(64)  # C, S5, O
        assert pil.set_nodelay(bus)
        so = bus.serialPortOrig._socket  # type: ignore[attr-defined]
        assert so.getsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY) == 1
        msgs = [can.Message(arbitration_id=0x09F11280 + i, is_extended_id=True, data=bytes([i] * (i + 1)))
                for i in range(4)]
        writes: list[bytes] = []
        real = bus.serialPortOrig  # type: ignore[attr-defined]

        class Spy:
            def write(self, data: bytes) -> int:
                writes.append(bytes(data))
                return int(real.write(data))

            def __getattr__(self, name: str):  # type: ignore[no-untyped-def]
                return getattr(real, name)

        bus.serialPortOrig = Spy()  # type: ignore[attr-defined]
        pil.send_many(bus, msgs)
        bus.serialPortOrig = real  # type: ignore[attr-defined]
        want = b"".join(f"T{m.arbitration_id:08X}{m.dlc}{m.data.hex().upper()}\r".encode() for m in msgs)
        assert writes == [want]  # one write, python-can's own line format
        got = b""
        while len(got) < len(want):
            got += peer.recv(256)
        assert got == want
    finally:
        bus.shutdown()
        peer.close()
        srv.close()


# ---- the image on QEMU ---------------------------------------------------------------------------------

def _wait(bus: can.BusABC, pred, timeout: float = 60.0) -> can.Message:  # type: ignore[no-untyped-def]
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        m = bus.recv(0.2)
        if m is not None and pred(m):
            return m
    raise AssertionError("no such frame within the deadline")


TEST = 0x1FFFFF00


@needs_qemu
def test_stub_echoes_frames_byte_for_byte_and_ticks() -> None:
    image = pil.build(pil.STUB)
    with pil.Mcu(image) as mcu:
        sent = [can.Message(arbitration_id=0x09F11200 + i, is_extended_id=True,
                            data=bytes((i * 7 + k) & 0xFF for k in range(i % 9))) for i in range(60)]
        got = []
        for m in sent:
            mcu.bus.send(m)
            got.append(_wait(mcu.bus, lambda r: (r.arbitration_id >> 8) == 0x09F112))
        assert [(g.arbitration_id, bytes(g.data)) for g in got] == [(m.arbitration_id, bytes(m.data))
                                                                    for m in sent]
        beats = [_wait(mcu.bus, lambda r: r.arbitration_id == 0x1DF011FE).data[0] for _ in range(3)]
        assert (beats[1] - beats[0]) & 0xFF >= 1 and (beats[2] - beats[1]) & 0xFF >= 1
        assert mcu.bus.get_version(5.0) == (10, 16)
        report = mcu.close()
    board = report["pil-board"]
    assert board["rx_frames"] >= 60 and board["rx_dropped"] == 0 and board["timer_ticks"] >= 3


@needs_qemu
@needs_qemu
def test_the_node_prints_its_counters_at_a_real_time_close_without_host_traffic() -> None:
    """Real time, the host only listening, then Mcu.close() while the MCU is sending (at the first frame of
    a 127237 fast packet, its other frames on the way), three times: the counters come back each time.
    python-can's shutdown alone writes C and closes the socket at once; closed with the MCU's bytes unread,
    it resets the connection and QEMU loses what the UART had not yet taken (a byte at a time: the C's
    CR): no counters, in about two closes of three (issue 16's regression, in every image since the first)."""
    from bus.n2k import ids

    image = pil.build(pil.IMAGE)
    for _ in range(3):
        with pil.Mcu(image, pil.mcu_args("realtime")) as mcu:
            deadline = time.monotonic() + 60.0
            n = 0
            while time.monotonic() < deadline:
                m = mcu.bus.recv(0.5)
                if m is None:
                    continue
                n += 1
                if n >= 5 and ids.pgn_of(m.arbitration_id) == 127237 and m.data[0] & 0x1F == 0:
                    break
            rep = mcu.close()
        assert n >= 5 and "pil-board" in rep and "pil-app" in rep, rep
        assert rep["pil-board"]["rx_frames"] == 0 and rep["pil-board"]["tx_frames"] >= n, rep["pil-board"]
        assert rep["pil-app"]["node.ticks"] >= 1, rep["pil-app"]


def test_stub_takes_a_burst_of_lines_without_losing_one() -> None:
    """200 frames written at once (far more than the board's 8 line slots): when every slot is full the
    UART interrupt leaves the byte in the data register and QEMU takes no more from the socket until the
    main loop frees a slot, so every frame comes back, in order, none dropped."""
    image = pil.build(pil.STUB)
    with pil.Mcu(image) as mcu:
        sent = [can.Message(arbitration_id=0x09F11200 + (i & 0xFF), is_extended_id=True,
                            data=bytes([i & 0xFF, i >> 8, 1, 2, 3, 4, 5, 6])) for i in range(200)]
        for m in sent:
            mcu.bus.send(m)
        got = [_wait(mcu.bus, lambda r: (r.arbitration_id >> 8) == 0x09F112) for _ in sent]
        assert [(g.arbitration_id, bytes(g.data)) for g in got] == [(m.arbitration_id, bytes(m.data))
                                                                    for m in sent]
        report = mcu.close()
    board = report["pil-board"]
    assert board["rx_frames"] == 200 and board["rx_dropped"] == 0 and board["uart_overruns"] == 0


@needs_qemu
def test_stub_overrun_is_flagged_on_the_next_tick() -> None:
    with pil.Mcu(pil.build(pil.STUB)) as mcu:
        first = _wait(mcu.bus, lambda r: r.arbitration_id == 0x1DF011FE)
        assert first.data[1] == 0
        mcu.bus.send(can.Message(arbitration_id=TEST | 3, data=bytes([25])))  # the next tick takes 250 ms
        flagged = _wait(mcu.bus, lambda r: r.arbitration_id == 0x1DF011FE and r.data[1] == 1)
        assert flagged.data[0] != first.data[0]
        nxt = _wait(mcu.bus, lambda r: r.arbitration_id == 0x1DF011FE)
        assert nxt.data[1] == 0  # read once, then cleared


def _nv(bus: can.BusABC, op: int, data: bytes) -> bytes:
    bus.send(can.Message(arbitration_id=TEST | op, data=data))
    return bytes(_wait(bus, lambda r: r.arbitration_id == TEST | 0x80 | op).data)


@needs_qemu
def test_stub_storage_survives_a_restart_and_a_torn_write(tmp_path: Path) -> None:
    nv = tmp_path / "settings.eeprom"
    image = pil.build(pil.STUB)
    with pil.Mcu(image, pil.mcu_args(nv=nv)) as mcu:
        size = _nv(mcu.bus, 4, b"\x00")
        assert int.from_bytes(size[4:6], "little") == 128
        assert _nv(mcu.bus, 2, b"\x40") == b"\xff" * 7  # a new image reads erased
        assert _nv(mcu.bus, 1, b"\x40" + bytes([1, 2, 3, 4, 5, 6])) == b"\x00"
    raw = nv.read_bytes()
    assert raw[0x40:0x46] == bytes([1, 2, 3, 4, 5, 6])
    with pil.Mcu(image, pil.mcu_args(nv=nv)) as mcu:  # QEMU restarted: the bytes are still there
        assert _nv(mcu.bus, 2, b"\x40")[:6] == bytes([1, 2, 3, 4, 5, 6])
    with pil.Mcu(image, pil.mcu_args(nv=nv, nv_tear=1)) as mcu:
        mcu.bus.send(can.Message(arbitration_id=TEST | 1, data=b"\x10" + bytes([9] * 6)))
        deadline = time.monotonic() + 60
        while mcu.proc.poll() is None and time.monotonic() < deadline:
            time.sleep(0.05)
        assert mcu.proc.returncode == 3  # power lost during the write
    raw = nv.read_bytes()
    assert raw[0x10:0x16] == bytes([9, 9, 9, 0xFF, 0xFF, 0xFF])  # half of it reached the flash
    assert raw[0x40:0x46] == bytes([1, 2, 3, 4, 5, 6])


def _pil(env_path: str, *args: str) -> subprocess.CompletedProcess[str]:
    env = dict(os.environ, PATH=env_path)
    return subprocess.run([sys.executable, "-m", "firmware.cli", "pil", *args], capture_output=True,
                          text=True, env=env, timeout=120, check=False)


def test_autopilot_pil_names_the_debian_package_of_a_missing_tool(tmp_path: Path) -> None:
    proc = _pil(str(tmp_path), "--stub")
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "qemu-system-arm" in lines[0] and "Traceback" not in proc.stderr
    qemu = shutil.which("qemu-system-arm")
    if qemu is not None:
        (tmp_path / "qemu-system-arm").symlink_to(qemu)
        proc = _pil(str(tmp_path), "--stub")
        assert proc.returncode == 2
        assert "gcc-arm-none-eabi" in proc.stderr and len(proc.stderr.strip().splitlines()) == 1


def test_autopilot_pil_refuses_a_task_period_the_image_does_not_run() -> None:
    proc = _pil(os.environ.get("PATH", ""), "--ts", "0.05")
    assert proc.returncode == 2 and "0.1 s" in proc.stderr


def _size(elf: Path) -> tuple[int, int]:
    out = subprocess.run(["arm-none-eabi-size", str(elf)], capture_output=True, text=True, check=True).stdout
    text, data, bss = (int(x) for x in out.splitlines()[1].split()[:3])
    return text + data, data + bss


@needs_qemu
def test_both_boards_build_within_the_goals() -> None:
    """The PIL image (mps2-an386) and the STM32F4 board (bxCAN, flash sector; built, never run) link the
    whole node: <= 32 KiB of flash and <= 8 KiB of RAM with the stack (issue 16's goals)."""
    harness.make("pil", "stm32f4")
    for elf in (pil.IMAGE, harness.BUILD / "stm32f4" / "autopilot.elf"):
        flash, ram = _size(elf)
        assert flash <= 32 * 1024 and ram <= 8 * 1024, (elf.name, flash, ram)
