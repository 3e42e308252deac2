"""can-utils read what `CandumpWriter` writes (log2long, log2asc), and we read what they write."""

from __future__ import annotations

import shutil
import subprocess

import can
import pytest

from bus.logfiles import parse_candump, read_can_log
from bus.record import CandumpWriter

pytestmark = pytest.mark.skipif(shutil.which("log2long") is None, reason="can-utils not installed")


def _write(path, golden_log):
    with CandumpWriter(path, iface="vcan0") as w:
        for line in golden_log:
            w.on_message_received(parse_candump(line))
    return [(m.arbitration_id, bytes(m.data)) for m in map(parse_candump, golden_log)]


def test_log2long_reads_our_log(tmp_path, golden_log):
    path = tmp_path / "candump.log"
    expected = _write(path, golden_log)
    out = subprocess.run(
        ["log2long"], stdin=path.open(), capture_output=True, text=True, timeout=10, check=True
    )
    got = [parse_candump(line) for line in out.stdout.splitlines()]
    assert [(m.arbitration_id, bytes(m.data)) for m in got if m is not None] == expected


def test_log2asc_output_reads_back(tmp_path, golden_log):
    path = tmp_path / "candump.log"
    expected = _write(path, golden_log)
    asc = tmp_path / "out.asc"
    subprocess.run(
        ["log2asc", "-I", str(path), "-O", str(asc), "vcan0"], capture_output=True, timeout=10, check=True
    )
    got = list(read_can_log(asc))
    assert [(m.arbitration_id, bytes(m.data)) for m in got] == expected
    back = tmp_path / "back.log"
    subprocess.run(["asc2log", "-I", str(asc), "-O", str(back)], capture_output=True, timeout=10, check=True)
    assert [(m.arbitration_id, bytes(m.data)) for m in read_can_log(back)] == expected
    assert all(isinstance(m, can.Message) for m in got)
