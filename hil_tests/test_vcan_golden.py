"""The SocketCAN path on real vcan0, with can-utils in the loop, on the shared golden NMEA 2000 frames.

1. python-can (socketcan) sends the 36 golden frames; `candump -L vcan0` records them; the recording has
   exactly those frames in order, and PyPI `nmea2000` decodes it to the 14 golden messages, field by field.
2. `canplayer -I` replays the golden log onto vcan0; a python-can receiver sees the same frames, in order.
"""

from __future__ import annotations

import json
import subprocess
import time
from pathlib import Path

import pytest

from hil_tests.candump_log import decode_frames, field_disagreements, parse_line, read_frames

pytestmark = pytest.mark.vcan


def _golden(golden_dir: Path) -> tuple[list, list[dict]]:
    frames = read_frames(golden_dir / "n2k_golden.candump.log")
    messages = json.loads((golden_dir / "n2k_golden.json").read_text())["messages"]
    assert len(frames) == 36 and len(messages) == 14
    return frames, messages


def test_python_can_frames_recorded_by_candump_and_decoded_independently(golden_dir, candump, figures):
    import can

    frames, messages = _golden(golden_dir)
    candump.start()
    t0 = time.monotonic()
    with can.Bus(interface="socketcan", channel="vcan0") as bus:
        for fr in frames:
            bus.send(can.Message(arbitration_id=fr.can_id, is_extended_id=fr.extended, data=fr.data))
    send_s = time.monotonic() - t0
    candump.stop()

    recorded = [parse_line(line) for line in candump.lines()]
    assert None not in recorded, "candump -L wrote a line the log parser does not understand"
    assert [r.key for r in recorded] == [f.key for f in frames]
    assert all(r.channel == "vcan0" for r in recorded)
    stamps = [r.t for r in recorded]
    assert stamps == sorted(stamps)

    decoded = decode_frames(recorded)
    assert [m.PGN for m in decoded] == [m["pgn"] for m in messages]
    problems = {f"{i}:{m['pgn']}": field_disagreements(m, d)
                for i, (m, d) in enumerate(zip(messages, decoded, strict=True))}
    agree = sum(1 for p in problems.values() if not p)
    assert agree == len(messages), {k: v for k, v in problems.items() if v}
    figures.record("golden_candump", frames_sent=len(frames), frames_recorded=len(recorded),
                   messages_decoded=len(decoded), messages_agree=agree, send_s=round(send_s, 3))


def test_canplayer_replay_seen_by_python_can(golden_dir, can_utils, tmp_path, figures):
    import can

    frames, _ = _golden(golden_dir)
    log = tmp_path / "replay.log"
    log.write_text("".join(f.line() + "\n" for f in frames))
    got: list[can.Message] = []
    with can.Bus(interface="socketcan", channel="vcan0", receive_own_messages=False) as bus:
        t0 = time.monotonic()
        player = subprocess.Popen([can_utils["canplayer"], "-I", str(log)], stderr=subprocess.PIPE)
        deadline = time.monotonic() + 60
        while len(got) < len(frames) and time.monotonic() < deadline:
            msg = bus.recv(timeout=0.5)
            if msg is not None:
                got.append(msg)
        replay_s = time.monotonic() - t0
        rc = player.wait(timeout=30)
        extra = bus.recv(timeout=0.3)
    assert rc == 0, player.stderr.read().decode() if player.stderr else rc
    assert [(m.arbitration_id, m.is_extended_id, bytes(m.data)) for m in got] == [f.key for f in frames]
    assert extra is None, f"a frame beyond the log: {extra}"
    gaps = [b.timestamp - a.timestamp for a, b in zip(got, got[1:], strict=False)]
    # canplayer keeps the log's 10 ms spacing (loosely: the guest is emulated and the machine shared).
    assert sum(gaps) > 0.2, f"replay took {sum(gaps):.3f} s for 0.35 s of log: timing not honoured"
    figures.record("golden_canplayer", frames_replayed=len(frames), frames_received=len(got),
                   replay_equal=True, replay_s=round(replay_s, 3))
