"""The in-process stand: plant node, autopilot node and bridge panel over the bus, every frame encoded
and decoded."""

from __future__ import annotations

import math
from pathlib import Path

import cantools
import pytest

from bus.logfiles import read_log_text
from bus.n2k import ids
from bus.n2k import proprietary as status_pgn
from bus.n2k.claim import make_name
from bus.n2k.node import N2kNode
from firmware.core import io as core_io
from firmware.node import DEFAULT_NAME
from plant_emulator.node import AUTOPILOT_NAME
from stand.inproc_bus import InProcessBus
from stand.rig import Stand, StandConfig

DBC = Path(__file__).resolve().parents[2] / "firmware" / "hal" / "steering_stand.dbc"


def wrap(a: float) -> float:
    return (a + math.pi) % (2 * math.pi) - math.pi


def read_candump(path: Path) -> list[tuple[float, int, bytes]]:
    out = []
    for line in read_log_text(path).splitlines():
        ts, chan, frame = line.split()
        assert ts.startswith("(") and chan == "vcan0"
        cid, data = frame.split("#")
        assert len(cid) == 8
        out.append((float(ts[1:-1]), int(cid, 16), bytes.fromhex(data)))
    return out


def test_default_names_agree():
    assert AUTOPILOT_NAME == DEFAULT_NAME.value


@pytest.fixture(scope="module")
def voyage(tmp_path_factory):
    """Engage, a 10 degree course change, then a speed reduction: one run, several checks."""
    run = tmp_path_factory.mktemp("voyage")
    s = Stand(StandConfig(plant="paper", run_dir=run, seed=3))
    trace = []
    s.run(1.0)
    s.panel.engage()
    s.run(1.0)
    s.panel.set_heading(math.radians(10))
    for _ in range(3600):
        s.tick()
        trace.append(s.snapshot())
    s.set_speed_order(8.0)
    for _ in range(1800):
        s.tick()
        trace.append(s.snapshot())
    counters = s.counters()
    history = list(s.panel.history)
    s.close()
    return run, trace, counters, history


def test_engage_heading_hold_and_course_change_settles(voyage):
    _, trace, counters, _ = voyage
    assert counters["plant"]["missed_ticks"] == 0
    target = math.radians(10)
    hdg = [wrap(t["heading"] - target) for t in trace[:3600]]
    assert max(hdg) < math.radians(1.5)  # no significant overshoot
    settled = hdg[3000:3600]  # 300..360 s after the order
    assert max(abs(e) for e in settled) < math.radians(0.5)
    assert trace[3599]["mode"] == core_io.MODE_AUTO
    assert abs(trace[3599]["heading_to_steer"] - target) < 1e-3
    # the rudder order the gear follows is what the autopilot sent, decoded off the bus
    assert counters["plant"]["orders"] > 5000
    assert counters["autopilot"]["hal"]["dropped_total"] == 0


def test_controller_switch_visible_in_status_frames_from_candump(voyage):
    run, trace, _, history = voyage
    frames = read_candump(run / "candump.log")
    db = cantools.database.load_file(str(DBC))
    ctrl = []
    htc_frames = 0
    for ts, cid, data in frames:
        prio, pgn, src, dst = ids.split(cid)
        if pgn == status_pgn.STATUS_PGN:
            d = db.decode_message(cid & ~0xFF, data)
            assert d == {**d, **{k: v for k, v in status_pgn.decode_status(data).items() if k != "setpoint"}}
            ctrl.append((ts, d["controller"], d["mode"]))
        elif pgn == 127237:
            htc_frames += 1
    assert htc_frames > 3 * len(ctrl) * 0.9  # 127237 is a 3-frame fast packet, one per status cycle
    controllers = [c for _, c, _ in ctrl]
    assert controllers[0] == 2 and controllers[-1] == 1  # (0.8, 1.2] x U_nom -> (0.5, 0.8]
    switch = next(i for i, c in enumerate(controllers) if c == 1)
    assert all(c == 1 for c in controllers[switch:])  # no chatter
    assert all(m == core_io.MODE_AUTO for _, _, m in ctrl[switch - 5 : switch + 5])
    assert [h["controller"] for h in history][-1] == 1
    assert trace[-1]["controller"] == 1 and trace[-1]["stw"] < 10.2


def test_127237_frames_decode_with_pypi_nmea2000(voyage):
    import nmea2000

    run, _, _, _ = voyage
    dec = nmea2000.NMEA2000Decoder(units="si")
    seen = {}
    for line in read_log_text(run / "candump.log").splitlines()[:4000]:
        msg = dec.decode(line)
        if msg is None:
            continue
        seen.setdefault(msg.PGN, msg)
    assert {127245, 127237, 126992, 60928}.issubset(seen)
    htc = {f.id: f for f in seen[127237].fields}
    assert htc["rudderLimit"].value == pytest.approx(0.3491, abs=1e-4)
    # every kind of frame the nodes sent (but the proprietary ones) decodes with the independent decoder
    sent = {ids.split(cid).pgn for _, cid, _ in read_candump(run / "candump.log")[:4000]}
    assert sent - {status_pgn.STATUS_PGN, status_pgn.COMMAND_PGN} <= set(seen)
    # and to the same values as the project's codec (the rudder frames of the gear and the autopilot)
    from bus.n2k.pgns import decode_raw

    for _, cid, data in read_candump(run / "candump.log")[:400]:
        pgn = ids.split(cid).pgn
        if pgn == 127245:
            ours = decode_raw(pgn, data)
            theirs = {f.id: f.value for f in dec.decode(
                f"(0.0) vcan0 {cid:08X}#{data.hex().upper()}").fields}
            for k in ("angleOrder", "position"):
                if k in ours:
                    if ours[k] in (0x7FFF,):
                        assert theirs[k] is None, (pgn, k)
                    else:
                        assert theirs[k] == pytest.approx(ours[k] * 1e-4, abs=1e-9), (pgn, k)


def test_nmea0183_log_has_heading_and_status(voyage):
    run, _, _, _ = voyage
    text = read_log_text(run / "nmea0183.log").splitlines()
    kinds = {ln.split()[2][3:6] for ln in text}
    assert {"HDT", "ROT", "VHW", "RMC", "VTG", "GGA", "GSA", "GSV", "RSA", "HTD", "TXT"}.issubset(kinds)


def test_unauthorised_rudder_orders_and_commands_ignored_and_counted():
    s = Stand(StandConfig(plant="paper"))
    chan = s.buses["plant"].inner.inner._chan  # the stand's in-process channel
    rogue_bus = InProcessBus(chan, clock=s.clock)
    rogue = N2kNode(rogue_bus, make_name("follow-up", 0x0D0001), 40, clock=s.clock)
    rogue.start()
    s.run(0.5)
    rogue.poll()
    assert rogue.claimed
    for _ in range(50):
        rogue.send(127245, {"instance": 0, "directionOrder": 1, "angleOrder": 3000})
        rogue.send(127237, {"steeringMode": 3, "headingToSteerCourse": 10000})
        s.tick()
        rogue.poll()
    c = s.counters()
    assert c["plant"]["orders_ignored"] == 50
    assert abs(s.plant.state.rudder) < 1e-3  # the gear never followed the rogue
    assert c["autopilot"]["hal"]["ignored_commands"] == {"n2k.127237": 50}
    assert c["autopilot"]["mode"] == core_io.MODE_STANDBY
    rogue_bus.shutdown()
    s.close()


def test_nan_and_out_of_range_dropped_and_heading_dropout_alarm(tmp_path):
    s = Stand(StandConfig(plant="paper", run_dir=tmp_path))
    s.run(1.0)
    s.panel.engage()
    s.run(2.0)
    ap = s.autopilot
    seen_inputs = []
    real_step = ap.step

    def spy():
        real_step()
        seen_inputs.append((ap.inp.heading, ap.inp.heading_fresh, ap.inp.stw, ap.inp.stw_fresh))

    ap.step = spy
    s.inject("gyro", mode="nan")
    s.inject("log", mode="nan")
    s.run(0.5)
    s.clear("gyro")
    s.clear("log")
    s.inject("gyro", mode="spike", magnitude={"heading": 10.0}, count=3)
    s.run(1.0)
    hal = ap.latch.counters()["dropped"]
    assert hal["heading.nan"] == 5 and hal["rot.nan"] == 5 and hal["stw.nan"] == 1
    assert hal["heading.range"] == 3
    for h, _fresh, stw, _sfresh in seen_inputs:
        assert isinstance(h, int) and 0 <= h <= 62831 and 0 <= stw <= 3000
    assert sum(f for _, f, _, _ in seen_inputs) == len(seen_inputs) - 8
    # heading dropout: the alarm after 1 s, cleared when the heading is back and acknowledged
    s.inject("gyro", mode="dropout")
    s.run(2.0)
    snap = s.snapshot()
    assert snap["alarms"] & core_io.ALARM_HEADING_LOST
    assert s.plant_node.order == 0.0  # rudder to midships while the heading is lost
    s.clear("gyro")
    s.run(2.0)
    s.panel.ack()
    s.run(1.0)
    assert not s.snapshot()["alarms"] & core_io.ALARM_HEADING_LOST
    s.close()
    log = read_log_text(tmp_path / "nmea0183.log").splitlines()
    alr = [ln for ln in log if "ALR" in ln and "HEADING LOST" in ln]
    assert any(",A,V," in ln for ln in alr) and any(",V,A," in ln for ln in alr)


def test_all_nmea2000_wiring_holds_heading():
    s = Stand(StandConfig(plant="paper", wiring="n2k"))
    s.run(1.0)
    s.panel.engage()
    s.panel.set_heading(math.radians(2))
    s.run(150.0)
    c = s.counters()
    # only RSA (10 Hz), RMC, VTG, GGA, GSA and three GSV (1 Hz)
    assert c["plant"]["sentences_out"] <= 1510 + 7 * 151 + 10
    assert "HDT" not in c["autopilot"]["hal"]["unused_sentences"]
    acc = c["autopilot"]["hal"]["accepted"]
    assert acc["heading"] > 1400 and acc["stw"] >= 150
    assert abs(wrap(s.plant.state.heading - math.radians(2))) < math.radians(0.7)
    s.close()


def run_short(**kw):
    s = Stand(StandConfig(plant="paper", seed=5, **kw))
    s.run(1.0)
    s.panel.engage()
    s.panel.set_heading(math.radians(5))
    return s


def test_lockstep_is_deterministic_and_bus_faults_count_missed_ticks():
    a, b = run_short(), run_short()
    for s in (a, b):
        s.inject("bus", loss=0.2, target="autopilot")
        s.run(20.0)
    sa, sb = a.snapshot(), b.snapshot()
    assert sa == sb
    ca = a.counters()
    assert ca["faults"]["autopilot"]["lost"] > 50
    assert ca["plant"]["missed_ticks"] > 10
    a.clear("bus")
    missed = a.counters()["plant"]["missed_ticks"]
    a.run(5.0)
    assert a.counters()["plant"]["missed_ticks"] == missed
    a.close()
    b.close()


def test_bus_delay_duplicate_reorder_are_survived():
    s = run_short()
    s.inject("bus", delay=0.05, duplicate=0.2, reorder=0.2, target="plant")
    s.run(20.0)
    c = s.counters()
    f = c["faults"]["plant"]
    assert f["delayed"] > 100 and f["duplicated"] > 20
    assert c["autopilot"]["hal"]["dropped"].get("stw.stale", 0) == 0  # speed is on NMEA 0183 here
    # still engaged (the planned law's 5 deg turn takes about 35 s on the paper ship: AUTO or TURN)
    assert c["autopilot"]["mode"] in (core_io.MODE_AUTO, core_io.MODE_TURN)
    s.close()


def test_autopilot_restart_boots_in_standby_with_stored_settings(tmp_path):
    s = Stand(StandConfig(plant="paper", settings_file=str(tmp_path / "ap.eeprom")))
    s.run(1.0)
    s.panel.set_rudder_limit(math.radians(15))
    s.panel.engage()
    s.run(2.0)
    assert s.snapshot()["mode"] == core_io.MODE_AUTO
    assert s.autopilot.settings_saves >= 1
    s.restart()
    s.run(2.0)
    assert s.snapshot()["mode"] == core_io.MODE_STANDBY
    assert s.autopilot.out.rudder_limit == round(math.radians(15) * 1e4)
    assert s.counters()["plant"]["missed_ticks"] >= 2  # the claim wait after the reboot
    s.close()


def test_realtime_stand_keeps_pace():
    import time

    s = Stand(StandConfig(plant="paper", clock="realtime"))
    s.panel.engage()
    t0 = time.monotonic()
    s.run(1.5)
    wall = time.monotonic() - t0
    assert 1.3 < wall < 15.0  # not ahead of real time; the upper bound only catches a stall (a loaded CI)
    c = s.counters()
    assert c["plant"]["ticks"] == 15 and c["autopilot"]["ticks"] == 15
    assert c["autopilot"]["mode"] == core_io.MODE_AUTO
    s.close()


def test_stuck_gear_raises_steering_failure():
    s = Stand(StandConfig(plant="paper"))
    s.run(1.0)
    s.panel.engage()
    s.run(2.0)
    s.inject("gear", mode="stuck")
    s.panel.set_heading(math.radians(20))
    s.run(45.0)
    assert s.snapshot()["alarms"] & core_io.ALARM_STEERING_FAILURE
    assert abs(s.plant.state.rudder) < math.radians(0.1)
    s.close()
