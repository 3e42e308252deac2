"""The plant's GNSS gives a client such as gpsd a 3D fix with its quality (issue 14 item 8): GGA (fix
quality, satellites, HDOP, altitude), GSA (2D/3D fix mode, PRNs, PDOP/HDOP/VDOP) and GSV (satellites in
view) beside RMC and VTG. Read with pynmea2 (an independent parser), and with gpsd itself through gpsfake
when gpsd is installed (scripts/setup installs it)."""

from __future__ import annotations

import shutil

import pynmea2
import pytest

from bus.logfiles import read_log_text
from stand.rig import Stand, StandConfig


def _sentences(run, kind):
    out = []
    for ln in read_log_text(run / "nmea0183.log").splitlines():
        i = ln.find("$")
        if i >= 0 and ln[i + 3 : i + 6] == kind:
            out.append(pynmea2.parse(ln[i:].strip(), check=True))
    return out


def test_gnss_sends_gga_and_gsa_with_a_3d_fix(tmp_path):
    s = Stand(StandConfig(plant="paper", run_dir=tmp_path, seed=2))
    s.run(4.0)
    s.inject("gnss", mode="nan")
    s.run(2.0)
    s.close()
    gga, gsa, rmc = _sentences(tmp_path, "GGA"), _sentences(tmp_path, "GSA"), _sentences(tmp_path, "RMC")
    assert len(gga) == len(gsa) == len(rmc) >= 5
    good = gga[0]
    assert good.gps_qual == 1 and int(good.num_sats) == 10 and float(good.horizontal_dil) == 0.9
    assert float(good.altitude) == 35.0 and good.altitude_units == "M"
    assert abs(good.latitude - rmc[0].latitude) < 1e-9 and abs(good.longitude - rmc[0].longitude) < 1e-9
    assert good.timestamp == rmc[0].timestamp
    fix = gsa[0]
    assert fix.mode == "A" and fix.mode_fix_type == "3"
    assert float(fix.pdop) == 1.6 and float(fix.hdop) == 0.9 and float(fix.vdop) == 1.3
    assert sum(1 for i in range(1, 13) if getattr(fix, f"sv_id{i:02d}")) == 10
    # a failed receiver (NaN position): no fix, as gpsd must see it
    assert gga[-1].gps_qual == 0 and gga[-1].lat == "" and gsa[-1].mode_fix_type == "1"


def test_gnss_sends_129029_and_129539_decoded_by_nmea2000(tmp_path):
    from nmea2000 import NMEA2000Decoder

    s = Stand(StandConfig(plant="paper", run_dir=tmp_path, seed=2, wiring="n2k"))
    s.run(3.0)
    s.close()
    dec = NMEA2000Decoder(units="si")
    got: dict[int, list] = {129029: [], 129539: [], 129025: []}
    for ln in read_log_text(tmp_path / "candump.log").splitlines():
        r = dec.decode(ln)
        if r is not None and r.PGN in got:
            got[r.PGN].append({f.id: f for f in r.fields})
    assert len(got[129029]) >= 3 and len(got[129539]) == len(got[129029])
    pos, dops, rapid = got[129029][0], got[129539][0], got[129025][0]
    assert pos["numberOfSvs"].value == 10 and pos["hdop"].value == 0.9 and pos["pdop"].value == 1.6
    assert abs(pos["altitude"].value - 35.0) < 1e-6 and pos["method"].value == "GNSS fix"
    assert abs(pos["latitude"].value - rapid["latitude"].value) < 1e-7
    assert abs(pos["longitude"].value - rapid["longitude"].value) < 1e-7
    assert pos["date"].value is not None and pos["time"].value is not None
    assert dops["actualMode"].value == "3D" and dops["desiredMode"].value == "Auto"
    assert dops["hdop"].value == 0.9 and dops["vdop"].value == 1.3 and dops["tdop"].value is None


def _gpsd_reports(tmp_path, lines: list[str]) -> list[dict]:
    """gpsd's JSON reports for a log of sentences, through gpsfake (gpsd on a pty, one pass, watcher mode on
    stdout, on a free loopback port)."""
    import json
    import socket
    import subprocess

    log = tmp_path / "gnss.nmea"
    log.write_text("\n".join(lines) + "\n")
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    out = subprocess.run(["gpsfake", "-1", "-p", "-q", "-P", str(port), str(log)], capture_output=True,
                         text=True, timeout=120)
    return [json.loads(x) for x in out.stdout.splitlines() if x.startswith('{"class"')]


@pytest.mark.skipif(shutil.which("gpsfake") is None, reason="gpsd (gpsfake) not installed")
def test_gpsd_gets_a_3d_fix_with_satellites_and_hdop(tmp_path):
    s = Stand(StandConfig(plant="paper", run_dir=tmp_path, seed=2))
    s.run(5.0)
    s.close()
    gnss = []
    for ln in read_log_text(tmp_path / "nmea0183.log").splitlines():
        i = ln.find("$GP")
        if i >= 0:
            gnss.append(ln[i:].strip())
    reports = _gpsd_reports(tmp_path, gnss)
    tpv = [r for r in reports if r["class"] == "TPV"]
    sky = [r for r in reports if r["class"] == "SKY"]
    assert tpv and tpv[-1]["mode"] == 3 and tpv[-1]["altMSL"] == pytest.approx(35.0)
    assert sky and sky[-1]["hdop"] == pytest.approx(0.9) and sky[-1]["uSat"] == 10 and sky[-1]["nSat"] == 10
    # what gpsd got before (RMC and VTG only): a 2D fix, no satellites
    old = _gpsd_reports(tmp_path, [x for x in gnss if x[3:6] in ("RMC", "VTG")])
    assert {r["mode"] for r in old if r["class"] == "TPV"} == {2}
    assert not [r for r in old if r["class"] == "SKY"]


def test_gsa_and_gsv_follow_a_change_of_the_receivers_constants(tmp_path):
    """GSA and GSV are formatted once per fix state (`PlantNode._fix_sentences`): a change of the receiver's
    DOPs or sky, or a lost fix, is in the next second's sentences, as `bus.nmea0183` builds them."""
    from bus import nmea0183

    s = Stand(StandConfig(plant="paper", run_dir=tmp_path, seed=2))
    s.run(2.0)
    g = s.plant_node.plant.sensors["gnss"]
    g.hdop, g.vdop, g.pdop = 2.5, 3.5, 4.3
    g.sky = g.sky[:6]
    g.prns = g.prns[:6]
    s.run(2.0)
    s.inject("gnss", mode="nan")
    s.run(2.0)
    s.close()
    texts = []
    for ln in read_log_text(tmp_path / "nmea0183.log").splitlines():
        i = ln.find("$")
        if i >= 0 and ln[i + 3 : i + 6] in ("GSA", "GSV"):
            texts.append(ln[i:].strip())
    assert texts[0] == nmea0183.gsa(3, (2, 5, 7, 9, 13, 16, 20, 24, 29, 30), 1.6, 0.9, 1.3)
    changed = nmea0183.gsa(3, g.prns, 4.3, 2.5, 3.5)
    sky = nmea0183.gsv(g.sky)
    assert changed in texts and all(t in texts for t in sky) and len(sky) == 2
    lost = [nmea0183.gsa(1), *nmea0183.gsv(())]
    assert texts[-2:] == lost
