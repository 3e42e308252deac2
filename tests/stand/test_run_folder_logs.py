"""The run folder's bus logs: candump.log.gz and nmea0183.log.gz by default, `--logs plain` as before, the
same lines in both; the tools that read run folders (compare --orders, sniff) take either."""

from __future__ import annotations

import gzip
import json
import re

from stand import cli

SHORT = """
name = "short"
duration_s = 20
[initial]
lat = 38.0
lon = 5.0
heading_deg = 90
speed_m_s = 7.0
[[event]]
t = 0
action = "engage"
heading_deg = 90
[[event]]
t = 10
action = "heading"
heading_deg = 100
"""


def _ports(data: bytes) -> bytes:
    return re.sub(rb"stand-\d+-\d+-", b"stand-P-", data)


def test_default_gz_and_plain_hold_the_same_lines(tmp_path, capsys):
    f = tmp_path / "short.toml"
    f.write_text(SHORT)
    gz, plain = tmp_path / "gz", tmp_path / "plain"
    assert cli.main(["run", str(f), "--out", str(gz), "--json", "--no-progress"]) == 0
    assert cli.main(["run", str(f), "--out", str(plain), "--logs", "plain", "--json", "--no-progress"]) == 0
    capsys.readouterr()
    for name in ("candump.log", "nmea0183.log"):
        assert not (gz / name).exists() and (gz / (name + ".gz")).exists(), name
        assert (plain / name).exists() and not (plain / (name + ".gz")).exists(), name
        packed = (gz / (name + ".gz")).read_bytes()
        text = (plain / name).read_bytes()
        # the in-process NMEA ports are named by pid and a counter (local:stand-PID-N-sensors)
        assert text and _ports(gzip.decompress(packed)) == _ports(text), name
        assert len(packed) < 0.25 * len(text), name  # candump -L text packs 5-10x
    first = gzip.decompress((gz / "candump.log.gz").read_bytes()).decode().splitlines()[0]
    assert first.startswith("(") and " vcan0 " in first and "#" in first
    # compare --orders reads candump.log.gz against candump.log: the same orders
    cmp = tmp_path / "cmp"
    assert cli.main(["compare", str(plain), str(gz), "--orders", "--json", "--out", str(cmp)]) == 0
    od = json.loads(capsys.readouterr().out)["orders"]
    assert od["orders"] > 100 and od["differing"] == 0
    # sniff --file on the run folder's plain name finds the .gz
    assert cli.main(["sniff", "--file", str(gz / "candump.log"), "--count", "5", "--jsonl"]) == 0
    assert len(capsys.readouterr().out.splitlines()) == 5


def test_log_every_keeps_whole_ticks(tmp_path, capsys):
    f = tmp_path / "short.toml"
    f.write_text(SHORT)
    full, thin = tmp_path / "full", tmp_path / "thin"
    assert cli.main(["run", str(f), "--out", str(full), "--logs", "plain", "--json", "--no-progress"]) == 0
    assert cli.main(["run", str(f), "--out", str(thin), "--logs", "plain", "--log-every", "10", "--json",
                     "--no-progress"]) == 0
    m_full, m_thin = (json.loads(x) for x in capsys.readouterr().out.splitlines())
    assert m_thin["heading_rms_deg"] == m_full["heading_rms_deg"]  # the logs only
    assert (thin / "timeseries.csv").read_bytes() == (full / "timeseries.csv").read_bytes()
    for name in ("candump.log", "nmea0183.log"):
        by_t: dict[str, list[str]] = {}
        for ln in _ports((full / name).read_bytes()).decode().splitlines():
            by_t.setdefault(ln.split(" ", 1)[0], []).append(ln)
        kept: dict[str, list[str]] = {}
        for ln in _ports((thin / name).read_bytes()).decode().splitlines():
            kept.setdefault(ln.split(" ", 1)[0], []).append(ln)
        assert kept and all(kept[t] == by_t[t] for t in kept), name  # whole ticks, as in the full log
        assert len(kept) < 0.2 * len(by_t), name
    assert cli.main(["run", str(f), "--out", str(tmp_path / "x"), "--log-every", "0"]) == 2
    # a gz run into the plain run's folder leaves no plain log behind (readers would take it first)
    assert cli.main(["run", str(f), "--out", str(full), "--json", "--no-progress"]) == 0
    for name in ("candump.log", "nmea0183.log"):
        assert not (full / name).exists() and (full / (name + ".gz")).exists(), name
