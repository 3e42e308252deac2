"""CandumpWriter, `stand record`, log readers and `stand sniff` (files and a live virtual bus)."""

from __future__ import annotations

import argparse
import json
import threading
import time

import can
import pytest
from nmea2000 import NMEA2000Decoder

from bus import nmea0183, record, sniff
from bus.cli_common import dispatch, make_parser
from bus.logfiles import LogStats, format_candump, parse_candump, read_can_log
from bus.record import CandumpWriter
from tests.bus.waiting import virtual_receivers, wait_until


def stand_main(argv: list[str]) -> int:
    """`stand sniff|record ...` through the same dispatcher as stand.cli, with only this part's commands."""
    parser, sub = make_parser("stand", "test")
    sniff.add_parser(sub)
    record.add_parser(sub)
    return dispatch(parser, argv)


def _golden_messages(golden_log):
    return [parse_candump(line) for line in golden_log]


def test_candump_writer_reproduces_the_golden_log(tmp_path, golden_log):
    out = tmp_path / "candump.log"
    w = CandumpWriter(out, iface="vcan0")
    for m in _golden_messages(golden_log):
        w.on_message_received(m)
    w.stop()
    w.stop()  # idempotent
    assert out.read_text().splitlines() == golden_log
    assert not any(line.endswith((" R", " T")) for line in golden_log)


def test_writer_output_decodes_in_nmea2000_text_parser(tmp_path, golden, golden_log):
    out = tmp_path / "c.log"
    with CandumpWriter(out) as w:
        for m in _golden_messages(golden_log):
            m.channel = "can0"
            w.on_message_received(m)
    dec = NMEA2000Decoder(units="si")
    got = [r for r in (dec.decode(line) for line in out.read_text().splitlines()) if r is not None]
    assert [r.PGN for r in got] == [m["pgn"] for m in golden["messages"]]


def test_parse_candump_forms():
    m = parse_candump("(1700000000.010000) vcan0 09F11223#012154FF7F4CFEFC R")  # python-can .log
    assert m.arbitration_id == 0x09F11223 and m.is_extended_id and bytes(m.data).hex() == "012154ff7f4cfefc"
    m = parse_candump("  can0  09F11223   [8]  01 21 54 FF 7F 4C FE FC")  # candump default
    assert m.arbitration_id == 0x09F11223 and len(m.data) == 8
    m = parse_candump("(1700000000.5) can0 123#R")
    assert m.is_remote_frame and not m.is_extended_id
    assert parse_candump("# comment") is None and parse_candump("") is None
    assert (
        format_candump(
            can.Message(timestamp=1.9999999, arbitration_id=0x123, is_extended_id=False, data=b"\x01")
        )
        == "(0000000002.000000) can0 123#01"
    )


def test_read_python_can_formats(tmp_path, golden_log):
    msgs = _golden_messages(golden_log)
    for suffix in (".log", ".asc"):
        path = tmp_path / f"x{suffix}"
        with can.Logger(str(path)) as lg:
            for m in msgs:
                lg.on_message_received(m)
        got = list(read_can_log(path))
        assert [(g.arbitration_id, bytes(g.data)) for g in got] == [
            (m.arbitration_id, bytes(m.data)) for m in msgs
        ]
    bad = tmp_path / "bad.log"
    bad.write_text("hello\n(1.0) can0 09F11223#0102\nzz\n")
    st = LogStats()
    assert len(list(read_can_log(bad, st))) == 1 and st.bad_lines == 2


@pytest.mark.parametrize("suffix", [".log", ".asc", ".candump"])
def test_sniff_file_jsonl_matches_golden(tmp_path, golden, golden_log, capsys, suffix):
    msgs = _golden_messages(golden_log)
    path = tmp_path / f"g{suffix}"
    if suffix == ".asc" or suffix == ".log":
        with can.Logger(str(path)) as lg:  # python-can's own writers (.log with R/T)
            for m in msgs:
                lg.on_message_received(m)
    else:
        path.write_text("\n".join(golden_log) + "\n")
    assert stand_main(["sniff", "--file", str(path), "--jsonl"]) == 0
    lines = [json.loads(x) for x in capsys.readouterr().out.splitlines()]
    assert len(lines) == 14
    for obj, m in zip(lines, golden["messages"], strict=True):
        assert {"pgn", "src", "dst", "prio", "fields"} <= set(obj)
        assert (obj["pgn"], obj["src"], obj["dst"], obj["prio"]) == (
            m["pgn"],
            m["source"],
            m["destination"],
            m["priority"],
        )
        for k, v in m["fields"].items():
            if v["value"] is None:
                assert obj["fields"][k] is None
            elif isinstance(v["value"], str):
                assert obj["fields"][k] == v["value"]
            else:
                assert obj["fields"][k] == pytest.approx(v["value"], rel=1e-9), (m["pgn"], k)
    claim = [o for o in lines if o["pgn"] == 127237][0]
    assert claim["node"] == "autopilot#123456"  # the sender's node name, from its claim


def test_sniff_text_lines_and_nmea0183(tmp_path, golden_log, capsys):
    path = tmp_path / "mixed.log"
    path.write_text(
        "\n".join(
            golden_log[:3]
            + ["(1700000001.0) $HEHDT,123.4,T*2B", "$HEROT,-3.2,A*07", "$HEHDT,123.4,T*2C", "garbage"]
        )
        + "\n"
    )
    assert stand_main(["sniff", "--file", str(path)]) == 0
    cap = capsys.readouterr()
    out = cap.out.splitlines()
    assert len(out) == 5
    assert "heading=123.40°" in out[0] and "deviation" not in out[0]  # n/a fields left out
    assert "rate=3.000°/s" in out[1] and "position=-5.00°" in out[2]
    assert out[3].startswith("NMEA0183 HEHDT") and "heading=123.40°" in out[3]
    assert "rot=-0.053°/s" in out[4]
    assert "unreadable" in cap.err
    assert stand_main(["sniff", "--file", str(path), "--all-fields"]) == 0
    assert "deviation=n/a" in capsys.readouterr().out.splitlines()[0]


def test_sniff_summary_json_and_errors(tmp_path, golden_log, capsys):
    path = tmp_path / "g.log"
    path.write_text("\n".join(golden_log) + "\n")
    assert stand_main(["sniff", "--file", str(path), "--json"]) == 0
    obj = json.loads(capsys.readouterr().out)
    assert obj["messages"] == 14 and obj["frames"] == 36 and obj["fast_packet"]["delivered"] == 2
    assert obj["bus_load"]["bits"] > 36 * 131 and 0 < obj["bus_load"]["percent_of_250k"] < 100
    assert stand_main(["sniff", "--file", str(tmp_path / "missing.log")]) == 2
    assert stand_main(["sniff"]) == 2
    assert stand_main(["record", "--out", str(tmp_path / "x.log")]) == 2
    err = capsys.readouterr().err
    assert "Traceback" not in err and err.count("error:") == 3


def test_sniff_live_virtual_bus(capsys):
    """Live decoding on a python-can bus opened with -i/-c, as python-can's tools do."""
    from bus.n2k import units
    from bus.n2k.claim import make_name
    from bus.n2k.node import N2kNode

    args = argparse.Namespace(
        query_names=False,
        can=None,
        interface="virtual",
        channel="sniff-live",
        nmea=None,
        file=None,
        jsonl=True,
        json=False,
        pgn=[127250],
        count=2,
        duration=5.0,
    )
    result: list[int] = []
    th = threading.Thread(target=lambda: result.append(sniff.run(args)))
    th.start()
    wait_until(lambda: virtual_receivers("sniff-live") == 1, "the sniffer's bus")
    bus = can.Bus(interface="virtual", channel="sniff-live", ignore_config=True)
    t = [0.0]
    node = N2kNode(bus, make_name("heading", 5), 30, clock=lambda: t[0])
    node.start()
    t[0] = 0.3
    node.poll()
    for h in (1.0, 2.0, 3.0):
        node.send(127250, units.from_si(127250, {"sid": 0, "heading": h, "reference": 0}))
    th.join(10)
    bus.shutdown()
    assert result == [0]
    lines = [json.loads(x) for x in capsys.readouterr().out.splitlines()]
    assert [ln["fields"]["heading"] for ln in lines] == [1.0, 2.0]
    assert lines[0]["node"] == "heading#5" and lines[0]["src"] == 30


def test_record_cli_virtual_bus(tmp_path):
    out = tmp_path / "rec.log"
    args = argparse.Namespace(
        can=None,
        interface="virtual",
        channel="record-live",
        out=str(out),
        append=False,
        iface="vcan0",
        duration=5.0,
        count=3,
        json=False,
    )
    result: list[int] = []
    th = threading.Thread(target=lambda: result.append(record.run(args)))
    th.start()
    wait_until(lambda: virtual_receivers("record-live") == 1, "the recorder's bus")
    bus = can.Bus(interface="virtual", channel="record-live", ignore_config=True)
    for i in range(4):
        bus.send(can.Message(arbitration_id=0x09F11223, is_extended_id=True, data=bytes([i] * 8)))
    th.join(10)
    bus.shutdown()
    assert result == [0]
    lines = out.read_text().splitlines()
    assert len(lines) == 3
    for i, line in enumerate(lines):
        assert line.endswith(f" vcan0 09F11223#{bytes([i] * 8).hex().upper()}")
        assert line.startswith("(") and ") " in line


def test_gate_used_by_sniffer_is_lenient_on_sentences():
    gate = nmea0183.SentenceGate(sentences=None, talkers=None)
    v = sniff.decode_nmea_line(
        "1700000000.1 $GPGGA,184353.07,1929.045,S,02410.506,E,1,04,2.6,100.00,M,-33.9,M,,0000*6D", gate
    )
    assert v is not None and v["type"] == "GGA"


def test_sniff_live_nmea_port(capsys):
    from bus.transports.nmea_ports import LocalPort, open_port

    args = argparse.Namespace(
        can=None,
        interface=None,
        channel=None,
        nmea="local:sniff-nmea",
        file=None,
        jsonl=True,
        json=False,
        pgn=None,
        count=2,
        duration=5.0,
    )
    result: list[int] = []
    th = threading.Thread(target=lambda: result.append(sniff.run(args)))
    th.start()
    wait_until(lambda: LocalPort.count("sniff-nmea") == 1, "the sniffer's port")
    with open_port("local:sniff-nmea") as port:
        port.send_line("$HEHDT,123.4,T*2C")  # bad checksum: dropped
        port.send_line(nmea0183.hdt(1.0))
        port.send_line(nmea0183.vhw(6.0))
        th.join(10)
    assert result == [0]
    lines = [json.loads(x) for x in capsys.readouterr().out.splitlines()]
    assert [ln["nmea"] for ln in lines] == ["HDT", "VHW"]
    assert lines[0]["fields"]["heading"] == pytest.approx(1.0, abs=1e-3)
    assert lines[1]["fields"]["stw"] == pytest.approx(6.0, abs=0.003)  # 0.01 kn steps


def test_record_and_sniff_with_can_spec(tmp_path, capsys):
    assert stand_main(["sniff", "--can", "bogus:thing", "--count", "1"]) == 2
    assert stand_main(["record", "--can", "nonsense", "--out", str(tmp_path / "a.log")]) == 2
    assert "Traceback" not in capsys.readouterr().err


def test_stand_console_script_has_sniff_and_record(tmp_path, golden_log, capsys):
    from stand.cli import main

    path = tmp_path / "g.log"
    path.write_text("\n".join(golden_log) + "\n")
    assert main(["sniff", "--file", str(path), "--pgn", "127250"]) == 0
    assert "heading=123.40°" in capsys.readouterr().out
    with pytest.raises(SystemExit) as e:
        main(["record", "--help"])
    assert e.value.code == 0


def test_python_can_reads_candump_writer_output(tmp_path, golden_log):
    out = tmp_path / "w.log"
    with CandumpWriter(out, iface="vcan0") as w:
        for m in _golden_messages(golden_log):
            w.on_message_received(m)
    got = list(can.LogReader(str(out)))
    assert [(g.arbitration_id, bytes(g.data), g.is_extended_id) for g in got] == [
        (m.arbitration_id, bytes(m.data), True) for m in _golden_messages(golden_log)
    ]


def test_sniff_text_system_time_and_errors(tmp_path, capsys):
    from bus.n2k import ids, pgns, systime

    raw = systime.system_time_fields(1_700_000_000.25, sid=4)
    m1 = can.Message(
        timestamp=1.0,
        arbitration_id=ids.compose(3, 126992, 9),
        is_extended_id=True,
        data=pgns.encode_raw(126992, raw),
    )
    m2 = can.Message(
        timestamp=1.1,
        arbitration_id=ids.compose(2, 127250, 9),
        is_extended_id=True,
        data=pgns.encode_raw(127250, {"heading": 65534}),
    )
    path = tmp_path / "t.log"
    path.write_text(format_candump(m1) + "\n" + format_candump(m2) + "\n")
    assert stand_main(["sniff", "--file", str(path)]) == 0
    out = capsys.readouterr().out.splitlines()
    assert (
        "date=2023-11-14" in out[0]
        and "time=22:13:20.2500" in out[0]
        and "source=Local Crystal clock (5)" in out[0]
    )
    assert "heading=error" in out[1]


def test_sniff_query_names_learns_nodes_claimed_before(capsys):
    from bus.n2k.claim import make_name
    from bus.n2k.node import N2kNode

    bus = can.Bus(interface="virtual", channel="sniff-names", ignore_config=True)
    t = [0.0]
    node = N2kNode(bus, make_name("speed", 77), 40, clock=lambda: t[0])
    node.start()
    t[0] = 0.3
    node.poll()  # claimed before the sniffer exists
    args = argparse.Namespace(
        can=None,
        interface="virtual",
        channel="sniff-names",
        nmea=None,
        file=None,
        jsonl=True,
        json=False,
        pgn=[128259],
        count=1,
        duration=5.0,
        query_names=True,
    )
    result: list[int] = []
    th = threading.Thread(target=lambda: result.append(sniff.run(args)))
    th.start()
    deadline = time.monotonic() + 5
    while th.is_alive() and time.monotonic() < deadline:
        node.poll(0.05)  # answers the sniffer's request with its claim
        node.send_si(128259, {"sid": 0, "speedWaterReferenced": 6.2})
    th.join(5)
    bus.shutdown()
    assert result == [0]
    line = json.loads(capsys.readouterr().out.splitlines()[0])
    assert line["node"] == "speed#77" and line["fields"]["speedWaterReferenced"] == pytest.approx(6.2)
