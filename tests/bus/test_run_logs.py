"""The run folder's logs: gzip by default (`bus.logfiles.RunLogWriter`), read back by every reader."""

from __future__ import annotations

import gzip
import json
import shutil
import subprocess
from pathlib import Path

import can
import pytest

from bus import record, sniff
from bus.cli_common import dispatch, make_parser
from bus.logfiles import (
    CHUNK_LINES,
    RunLogWriter,
    log_path,
    open_log,
    parse_candump,
    read_can_log,
    read_log_text,
)
from bus.record import CandumpWriter


def stand_main(argv: list[str]) -> int:
    parser, sub = make_parser("stand", "test")
    sniff.add_parser(sub)
    record.add_parser(sub)
    return dispatch(parser, argv)


def _lines(golden_log: list[str], n: int) -> list[str]:
    out = []
    while len(out) < n:
        out.extend(ln + "\n" for ln in golden_log if ln.strip() and not ln.startswith("#"))
    return out[:n]


def test_gz_writer_one_member_with_every_line(tmp_path: Path, golden_log):
    lines = _lines(golden_log, 3 * CHUNK_LINES + 17)  # several chunks through the writer thread, and a rest
    w = RunLogWriter(tmp_path, "candump.log", "gz")
    for k, ln in enumerate(lines):
        w.write(ln)
        if k % 100 == 0:
            w.pump()
    w.close()
    w.close()  # idempotent
    assert w.path == tmp_path / "candump.log.gz" and not (tmp_path / "candump.log").exists()
    raw = w.path.read_bytes()
    assert raw[:2] == b"\x1f\x8b"
    assert gzip.decompress(raw).decode() == "".join(lines)
    assert len(raw) < 0.5 * len("".join(lines))
    if shutil.which("gzip"):
        subprocess.run(["gzip", "-t", str(w.path)], check=True, timeout=30)


def test_plain_writer(tmp_path: Path):
    w = RunLogWriter(tmp_path, "nmea0183.log", "plain")
    w.write("(1.000000) gyro $HEHDT,1.0,T*00\n")
    w.close()
    assert (tmp_path / "nmea0183.log").read_text() == "(1.000000) gyro $HEHDT,1.0,T*00\n"
    with pytest.raises(ValueError):
        RunLogWriter(tmp_path, "x.log", "zip")


def test_readers_take_the_gz(tmp_path: Path, golden_log):
    lines = _lines(golden_log, 200)
    w = RunLogWriter(tmp_path, "candump.log", "gz")
    for ln in lines:
        w.write(ln)
    w.close()
    expected = [(m.arbitration_id, bytes(m.data)) for m in map(parse_candump, lines) if m is not None]
    # the plain name finds the .gz
    assert log_path(tmp_path / "candump.log") == tmp_path / "candump.log.gz"
    assert read_log_text(tmp_path / "candump.log") == "".join(lines)
    with open_log(tmp_path / "candump.log.gz") as fh:
        assert fh.readline() == lines[0]
    for p in (tmp_path / "candump.log", tmp_path / "candump.log.gz"):
        assert [(m.arbitration_id, bytes(m.data)) for m in read_can_log(p)] == expected
    # python-can's LogReader: FILE.log.gz is gunzipped and read by its CanutilsLogReader (no R/T needed)
    got = list(can.LogReader(str(tmp_path / "candump.log.gz")))
    assert [(m.arbitration_id, bytes(m.data)) for m in got] == expected


def test_sniff_file_reads_gz_as_plain(tmp_path: Path, golden_log, capsys):
    lines = _lines(golden_log, 300)
    (tmp_path / "plain.log").write_text("".join(lines))
    with gzip.open(tmp_path / "packed.log.gz", "wt") as fh:
        fh.write("".join(lines))
    assert stand_main(["sniff", "--file", str(tmp_path / "plain.log"), "--jsonl"]) == 0
    plain = capsys.readouterr().out
    assert stand_main(["sniff", "--file", str(tmp_path / "packed.log.gz"), "--jsonl"]) == 0
    packed = capsys.readouterr().out
    assert plain and packed == plain
    assert all(json.loads(ln) for ln in packed.splitlines())


def test_sniff_truncated_gz_is_a_user_error(tmp_path: Path, golden_log, capsys):
    data = gzip.compress("".join(_lines(golden_log, 2000)).encode())
    (tmp_path / "cut.log.gz").write_bytes(data[: len(data) // 2])
    assert stand_main(["sniff", "--file", str(tmp_path / "cut.log.gz")]) == 2
    err = capsys.readouterr().err
    assert "not a valid gzip file" in err and "Traceback" not in err


def test_record_writes_gz(tmp_path: Path, golden_log):
    out = tmp_path / "rec.log.gz"
    with CandumpWriter(out, iface="vcan0") as w:
        for ln in golden_log:
            m = parse_candump(ln)
            if m is not None:
                w.on_message_received(m)
    text = gzip.decompress(out.read_bytes()).decode()
    assert text.splitlines()[0].startswith("(") and " vcan0 " in text.splitlines()[0]


@pytest.mark.skipif(shutil.which("log2asc") is None or shutil.which("zcat") is None,
                    reason="can-utils / zcat not installed")
def test_zcat_into_can_utils(tmp_path: Path, golden_log):
    """`zcat LOG.gz | <can-utils>`: log2asc parses candump -L lines as canplayer does (same sscanf)."""
    lines = _lines(golden_log, 100)
    w = RunLogWriter(tmp_path, "candump.log", "gz")
    for ln in lines:
        w.write(ln)
    w.close()
    zcat = subprocess.run(["zcat", str(w.path)], capture_output=True, check=True, timeout=30)
    asc = subprocess.run(["log2asc", "vcan0"], input=zcat.stdout, capture_output=True, check=True, timeout=30)
    (tmp_path / "out.asc").write_bytes(asc.stdout)
    expected = [(m.arbitration_id, bytes(m.data)) for m in map(parse_candump, lines) if m is not None]
    assert [(m.arbitration_id, bytes(m.data)) for m in read_can_log(tmp_path / "out.asc")] == expected
