"""The in-process stand's frames without `can.Message`s where both ends allow (issue 17, crossfast2): the
in-process bus's receive queue holds packed frames (a Message only when a receiver reads one), a node's
frame goes down an idle stand handle by its parts (`send_frame`: the fault section, the tap and the bus),
the C node takes its frames packed off the queue, and the plant node writes a tick's sentences in one
write. Every frame and sentence is still encoded, logged and decoded: the run folder's logs are those of
the Message path, byte for byte."""

from __future__ import annotations

import math
import re
import shutil
from pathlib import Path

import can
import pytest

from bus.logfiles import read_log_text
from bus.packed_frames import CAN_EFF_FLAG, HEADER
from bus.transports.nmea_ports.lines import open_line_port
from stand.inproc_bus import InProcessBus, light_copy
from stand.rig import Stand, StandConfig
from stand.taps import Tap

_SLOTS = ("timestamp", "arbitration_id", "is_extended_id", "is_remote_frame", "is_error_frame", "channel",
          "dlc", "data", "is_fd", "is_rx", "bitrate_switch", "error_state_indicator")


def _slots(m: can.Message) -> tuple[object, ...]:
    return tuple(getattr(m, k) for k in _SLOTS)


def test_the_receive_queue_is_packed_and_recv_gives_the_message_light_copy_gave() -> None:
    t = [5.25]
    a = InProcessBus("packed-1", clock=lambda: t[0])
    b = InProcessBus("packed-1", clock=lambda: t[0])
    sent = can.Message(arbitration_id=0x09F10D0B, is_extended_id=True, data=b"\x00\x01\x02\x03\x04\x05")
    a.send(sent)
    assert a.send_frame(0x09F11300 | 11, b"\x07\x08")
    short = can.Message(arbitration_id=0x123, is_extended_id=False, data=b"\x01")
    a.send(short)
    assert len(b._queue) == 3 and not any(isinstance(e, can.Message) for e in b._queue)
    got = b.recv(0.0)
    assert got is not None and got is not sent and got.data is not sent.data
    assert _slots(got) == _slots(light_copy(sent, 5.25, "packed-1"))
    by_parts = b.recv(0.0)
    assert by_parts is not None
    as_message = can.Message(arbitration_id=0x09F11300 | 11, is_extended_id=True, data=b"\x07\x08")
    assert _slots(by_parts) == _slots(light_copy(as_message, 5.25, "packed-1"))
    assert b.recv(0.0) is not None and b.recv(0.0) is None
    # packed off the queue: the extended data frames back to back, the 11-bit one dropped
    a.send(sent)
    a.send(short)
    a.send_frame(0x0DF01000, b"")
    data, k = b.take_packed()
    assert k == 2 and b.pending() == 0
    assert data == (HEADER.pack(0x09F10D0B | CAN_EFF_FLAG, 6, 0) + b"\x00\x01\x02\x03\x04\x05"
                    + HEADER.pack(0x0DF01000 | CAN_EFF_FLAG, 0, 0))
    assert a.frames_sent == 6 and a.frames_by_parts == 2
    # without a clock the sender's Message carries the time: no frame by its parts
    c = InProcessBus("packed-2")
    assert c.send_frame(1, b"") is False and c.frames_sent == 0
    for bus in (a, b, c):
        bus.shutdown()


def test_send_frame_is_routed_and_filtered_as_send() -> None:
    a = InProcessBus("packed-3", clock=lambda: 1.0)
    b = InProcessBus("packed-3", clock=lambda: 1.0)
    b.set_acceptance(lambda aid: aid & 0xFF == 7)
    a.send_frame(0x100 | 7, b"x")
    a.send_frame(0x100 | 8, b"y")
    assert b.filtered == 1 and [bytes(b.recv(0.0).data)] == [b"x"] and b.recv(0.0) is None
    a.shutdown()
    with pytest.raises(can.CanOperationError):
        a.send_frame(0x107, b"")
    b.shutdown()


def test_the_tap_writes_the_same_candump_line_for_a_frame_or_its_parts(tmp_path: Path) -> None:
    lines = {}
    for how in ("message", "parts"):
        tap = Tap(tmp_path / how, lambda: 1_780_272_000.5, logs="plain")
        if how == "message":
            tap.frame(can.Message(arbitration_id=0x09F10D0B, is_extended_id=True,
                                  data=bytearray(b"\x01\xab")))
        else:
            tap.frame_parts(0x09F10D0B, b"\x01\xab")
        tap.close()
        lines[how] = (tmp_path / how / "candump.log").read_text()
    assert lines["message"] == lines["parts"] == "(1780272000.500000) vcan0 09F10D0B#01AB\n"


def test_a_local_port_writes_a_ticks_lines_in_one_piece() -> None:
    tx = open_line_port("local:packed-lines")
    rx = open_line_port("local:packed-lines")
    one = open_line_port("local:packed-one")
    one_rx = open_line_port("local:packed-one")
    lines = ["$HEHDT,12.34,T*1F", "$HEROT,-1.50,A*00", "$VWVHW,,T,,M,13.50,N,25.00,K*51"]
    tx.write_lines(lines)
    for line in lines:
        one.write_line(line)
    assert len(rx.port._inbox) == 1 and len(one_rx.port._inbox) == 3  # one write, not one per line
    assert rx.read_lines() == one_rx.read_lines() == lines
    assert tx.stats == one.stats
    for p in (tx, rx, one, one_rx):
        p.close()


pytestmark_c = pytest.mark.skipif(shutil.which("make") is None or shutil.which("gcc") is None,
                                  reason="needs make and gcc (the C node's host library)")
_STAND_ID = re.compile(r"stand-\d+-\d+-")


def _run(run_dir: Path, autopilot: str, message_path: bool) -> tuple[str, str, dict[str, int]]:
    """A short stand run (a course change, a 20 % loss on the autopilot's handle for a while); with
    `message_path` every node's frame goes as a `can.Message` and the plant's sentences line by line (the
    paths before crossfast2)."""
    s = Stand(StandConfig(plant="container", seed=3, sea=4, run_dir=run_dir, logs="plain",
                          autopilot=autopilot))
    try:
        start = {role: bus.frames_by_parts for role, bus in s._raw.items()}
        if message_path:
            for node in [*s.plant_node.nodes.values(), s.panel.node]:
                node._send_frame_raw = None
            s.plant_node._write_lines = None
            if autopilot == "c":
                s.autopilot.batch_take = None
        s.run(1.0)
        s.panel.engage()
        s.tick()
        s.panel.set_heading(math.radians(30.0))
        for k in range(400):
            if k == 150:
                s.inject("bus", loss=0.2, target="autopilot")
            if k == 200:
                s.clear("bus")
            s.tick()
        parts = {role: bus.frames_by_parts - start[role] for role, bus in s._raw.items()}
    finally:
        s.close()
    nmea = _STAND_ID.sub("stand-ID-", read_log_text(run_dir / "nmea0183.log"))
    return read_log_text(run_dir / "candump.log"), nmea, parts


@pytestmark_c
@pytest.mark.parametrize("autopilot", ["node", "c"])
def test_frames_by_their_parts_and_sentences_in_one_write_log_what_the_message_path_logs(
        tmp_path: Path, autopilot: str) -> None:
    can_new, nmea_new, parts = _run(tmp_path / "new", autopilot, message_path=False)
    can_old, nmea_old, old_parts = _run(tmp_path / "old", autopilot, message_path=True)
    assert can_new == can_old and len(can_new.splitlines()) > 2000
    assert nmea_new == nmea_old and nmea_new.count("HDT") > 400
    # the plant's and the panel's frames went by their parts (the C node's too) while nothing needed them
    assert parts["plant"] > 1000 and parts["panel"] > 0
    if autopilot == "c":
        assert parts["autopilot"] > 400
    assert old_parts["plant"] == old_parts["panel"] == 0


def test_an_idle_stand_handle_takes_frames_by_parts_a_faulty_one_refuses() -> None:
    s = Stand(StandConfig(plant="container", seed=1))
    try:
        s.run(0.5)
        fb = s.buses["panel"]
        before = s.tap.frames
        assert fb.send_frame(0x19F20020, b"\x00" * 8) is True
        assert s.tap.frames == before + 1
        fb.set_fault("loss", 0.5)
        draws = fb.rng.getstate()
        assert fb.send_frame(0x19F20020, b"\x00" * 8) is False  # the Message path draws, not this one
        assert fb.rng.getstate() == draws and s.tap.frames == before + 1
        fb.set_fault("loss", 0.0)
        fb.set_fault("loss", 0.5, direction="rx")  # a fault on what it receives only: sends pass
        assert fb.send_frame(0x19F20020, b"\x00" * 8) is True
    finally:
        s.close()
