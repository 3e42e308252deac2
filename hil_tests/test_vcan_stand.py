"""The stand on real vcan0 with candump in the loop (issue 6, section 2).

Three processes on `socketcan:vcan0`, as a user runs them: `ship-plant run` (the plant's four devices, the
lockstep time master, and the bridge panel that sends the operator's commands of its timeline), `autopilot
run`, and `candump -L vcan0` recording the bus to a file. Heading and speed go as NMEA 0183 over loopback
UDP. Lockstep: the guest's slowness changes wall time, not results.

Scenario (paper plant, paper bank, paper steering gear: 35 deg, 2.5 deg/s), as a `ship-plant run --timeline`
file: engage; a 30 deg course change together with a speed order from 12.75 to 7 m/s (across the bank's
10.2 m/s threshold: controller 2 -> 1); a 3 s gyro dropout once the ship has settled; recovery and an
acknowledge.

Every assertion is on the candump file, decoded with PyPI `nmea2000` (the project's codec is not used to
judge it); the autopilot's proprietary status 65300 is decoded by hand from its documented bit layout.

The replay test records a shorter run with every sensor on NMEA 2000, then `canplayer` plays the recorded
frames of the plant and the panel (everything except the autopilot's own) into a fresh `autopilot run`
process; its rudder orders must equal the recorded ones, tick for tick.
"""

from __future__ import annotations

import dataclasses
import gzip
import json
import math
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest

from hil_tests.candump_log import Frame, decode_timed, fields_of, parse_line, read_frames

pytestmark = pytest.mark.vcan

AUTOPILOT = 20
PLANT_DEVICES = {10: "gyro", 11: "gear", 12: "log", 13: "gnss"}
PANEL = 30
TS = 1.0  # control period, s (lockstep; 1 s keeps the guest run short; ship time constants ~100 s)
GEAR_RATE = math.radians(2.5)  # paper steering gear
WIRE = 1e-4  # rad per unit of heading/rudder
REPLAY_STRETCH = 5.0  # the replay's time stamps, times the recording's
RUDDER_SENSOR_QUANTUM = math.radians(0.1)  # the plant's rudder angle sensor (plant_emulator/sensors.py)
RUDDER_SENSOR_NOISE = math.radians(0.05)  # 1 sigma per reading
PANEL_NAME = 0xC0508C00FA0C0001  # bus.devices.panel.PANEL_NAME: the autopilot's --accept-from (checked below)
# In the emulated guest on a shared machine, `ship-plant run` (numpy, scipy, numba) and `autopilot run` each
# take 30-180 s to import and claim; lockstep makes that wall time only.
WAIT_AUTOPILOT = 600.0  # s, ship-plant run --wait-autopilot
ANSWER_TIMEOUT = 60.0  # s, ship-plant run --answer-timeout (a missed tick is counted and fails the test)
PLANT_TIMEOUT = 1200.0  # s, the whole plant process: imports + wait + ticks
SCENARIO = """\
# the stand on vcan (hil_tests/test_vcan_stand.py): ship-plant run --timeline
[[event]]
t = 2
action = "engage"

[[event]]
t = 5
action = "heading"
arg = 30            # from the initial heading 0: a 30 deg course change

[[event]]
t = 5
action = "speed"
arg = 7.0           # 12.75 -> 7 m/s, across the paper bank's 10.2 m/s threshold

[[event]]
t = 405
action = "fault"
arg = "dropout,gyro,3"  # the heading sensor out for 3 s, then back

[[event]]
t = 413
action = "ack"
"""
SCENARIO_S = 418.0
TARGET = math.radians(30.0)


def _free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _wrap(a: float) -> float:
    return (a + math.pi) % (2 * math.pi) - math.pi


def status_ext(fr: Frame) -> dict[str, int] | None:
    """65300 (autopilot status extension) from its documented layout (bus/n2k/proprietary.py doc)."""
    if fr.pgn != 65300 or len(fr.data) < 8:
        return None
    x = int.from_bytes(fr.data[:8], "little")
    if x & 0x7FF != 2000:
        return None
    return {"mode": (x >> 16) & 0xF, "controller": (x >> 20) & 0xF, "alarms": (x >> 24) & 0xFF,
            "unacked": (x >> 32) & 0xFF, "setpoint": (x >> 40) & 0xFFFF, "switches": (x >> 56) & 0xFF}


def _src(wiring: str) -> list[str]:
    src = "n2k" if wiring == "n2k" else "n0183"
    return ["--heading-from", src, "--speed-from", src]


def autopilot_command(channel: str, nmea: str, wiring: str) -> list[str]:
    return [sys.executable, "-m", "firmware.cli", "run", "--can", f"socketcan:{channel}", "--nmea", nmea,
            *_src(wiring), "--clock", "lockstep", "--ts", str(TS), "--bank", "paper",
            "--accept-from", f"name:0x{PANEL_NAME:016X}", "--idle-timeout", "900", "--json"]


def plant_command(nmea: str, wiring: str, duration: float, timeline: list[str]) -> list[str]:
    return [sys.executable, "-m", "plant_emulator.cli", "run", "--can", "socketcan:vcan0", "--nmea", nmea,
            *_src(wiring), "--clock", "lockstep", "--model", "paper", "--heading", "0", "--seed", "6",
            "--ts", str(TS), "--duration", f"{duration:g}", "--wait-autopilot", f"{WAIT_AUTOPILOT:g}",
            "--answer-timeout", f"{ANSWER_TIMEOUT:g}", "--json", *timeline]


def _spawn(cmd: list[str], stderr_path: Path) -> subprocess.Popen[bytes]:
    stderr_path.parent.mkdir(parents=True, exist_ok=True)
    with open(stderr_path, "wb") as err:
        return subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=err)


def _json_of(out: bytes) -> dict | None:
    lines = out.decode(errors="replace").strip().splitlines()
    try:
        return json.loads(lines[-1]) if lines else None
    except ValueError:
        return None


def _tail(path: Path, n: int = 5) -> str:
    try:
        return " | ".join(path.read_text(errors="replace").strip().splitlines()[-n:])
    except OSError:
        return ""


def _start_autopilot(run_dir: Path, wiring: str, channel: str = "vcan0"):
    nmea = f"udp:127.0.0.1:{_free_udp_port()}"
    return nmea, _spawn(autopilot_command(channel, nmea, wiring), run_dir / "autopilot.stderr")


def _stop(proc: subprocess.Popen[bytes] | None) -> dict | None:
    """SIGTERM (the autopilot prints its summary and exits), or kill after 60 s; its --json summary."""
    if proc is None:
        return None
    if proc.poll() is None:
        proc.terminate()
    try:
        out, _ = proc.communicate(timeout=60)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait(timeout=10)
        return None
    return _json_of(out)


def _run_stand(run_dir: Path, wiring: str, duration: float, timeline: list[str]) -> dict:
    """`autopilot run` and `ship-plant run` on vcan0 until the plant's run ends; their summaries."""
    t0 = time.monotonic()
    nmea, ap = _start_autopilot(run_dir, wiring)
    plant = _spawn(plant_command(nmea, wiring, duration, timeline), run_dir / "plant.stderr")
    try:
        deadline = time.monotonic() + PLANT_TIMEOUT
        while plant.poll() is None:
            if ap.poll() is not None:
                raise AssertionError(f"autopilot run exited with {ap.returncode} during the run: "
                                     f"{_tail(run_dir / 'autopilot.stderr')}")
            if time.monotonic() > deadline:
                raise AssertionError(f"ship-plant run did not end within {PLANT_TIMEOUT:.0f} s: "
                                     f"{_tail(run_dir / 'plant.stderr')}")
            time.sleep(0.5)
        p_out, _ = plant.communicate(timeout=30)
        wall = time.monotonic() - t0
        assert plant.returncode == 0, (f"ship-plant run exited with {plant.returncode}: "
                                       f"{_tail(run_dir / 'plant.stderr')}")
    finally:
        if plant.poll() is None:
            plant.kill()
            plant.wait(timeout=10)
        ap_summary = _stop(ap)
    summary = _json_of(p_out)
    assert summary is not None, f"no JSON summary from ship-plant run: {p_out[-300:]!r}"
    (run_dir / "plant.json").write_text(json.dumps(summary, indent=1) + "\n")
    return {"plant": summary, "autopilot": ap_summary, "wall_s": wall}


@pytest.fixture
def scenario_run(artifacts, candump, figures):
    """Runs the scenario once; returns the recorded frames, their decoding, the processes' summaries."""
    run_dir = artifacts / "scenario"
    run_dir.mkdir(parents=True, exist_ok=True)
    timeline = run_dir / "timeline.toml"
    timeline.write_text(SCENARIO)
    candump.start()
    run = _run_stand(run_dir, "n0183", SCENARIO_S, ["--timeline", str(timeline)])
    candump.stop()
    plant = run["plant"]
    frames = [f for f in read_frames(candump.path) if f.extended]
    decoded = decode_timed(frames)
    figures.record("stand_scenario", frames_recorded=len(frames), messages_decoded=len(decoded),
                   ticks=plant["ticks"], missed_ticks=plant["missed_ticks"],
                   events_applied=plant["events"]["applied"],
                   settle_timeouts=plant["events"]["settle_timeouts"],
                   plant_wait_for_autopilot_s=round(plant["wait_s"], 1),
                   ticks_wall_s=round(plant["wall_s"], 1), processes_wall_s=round(run["wall_s"], 1))
    return {"frames": frames, "decoded": decoded, "counters": {"plant": plant}, "target": TARGET,
            "summary": run["autopilot"], "plant": plant}


def test_stand_on_vcan_scenario(scenario_run, figures):
    frames, decoded = scenario_run["frames"], scenario_run["decoded"]
    counters = scenario_run["counters"]
    assert counters["plant"]["missed_ticks"] == 0, counters["plant"]
    assert counters["plant"]["orders_ignored"] == 0
    # the timeline acted: 5 events and the dropout's clear, the panel (the autopilot's --accept-from) sent 3
    events = scenario_run["plant"]["events"]
    assert events["applied"] == 6 and events["operator_commands"] == 3, events
    assert [e["t"] for e in events["log"]] == [2.0, 5.0, 5.0, 405.0, 408.0, 413.0], events["log"]
    assert scenario_run["plant"]["panel"]["name"] == f"0x{PANEL_NAME:016X}"

    # every message on the bus decodes with the independent decoder: one per single frame, one per
    # fast-packet message (frame counter 0); 65300/65301 are proprietary (decoded as such, read by hand)
    from nmea2000 import NMEA2000Decoder

    expected = sum(1 for f in frames if not NMEA2000Decoder.is_fast_pgn(f.pgn) or f.data[0] & 0x1F == 0)
    assert len(decoded) == expected, (len(decoded), expected)

    # address claims for every node: the four plant devices, the autopilot, the panel
    claims = {m.source: fields_of(m) for _, m in decoded if m.PGN == 60928}
    assert set(PLANT_DEVICES) | {AUTOPILOT, PANEL} <= set(claims), sorted(claims)
    assert claims[AUTOPILOT]["deviceFunction"] == 150 and claims[AUTOPILOT]["deviceClass"] == 40
    names = {(c["uniqueNumber"], c["manufacturerCode"], c["deviceFunction"]) for c in claims.values()}
    assert len(names) == len(claims), "two nodes claimed with the same NAME"

    # the lockstep clock: one 126992 from the GNSS per tick, one 127245 order from the autopilot per tick
    ticks = [t for t, m in decoded if m.PGN == 126992 and m.source == 13]
    orders = [(t, fields_of(m)) for t, m in decoded if m.PGN == 127245 and m.source == AUTOPILOT]
    assert len(ticks) == counters["plant"]["ticks"]
    assert abs(len(orders) - len(ticks)) <= 2

    # rudder orders within the limit the autopilot reports, never faster than the gear can follow
    limits = {round(fields_of(m)["rudderLimit"], 4) for _, m in decoded
              if m.PGN == 127237 and m.source == AUTOPILOT}
    assert len(limits) == 1, limits
    limit = limits.pop()
    assert 0 < limit <= math.radians(35.0) + WIRE
    angles = [f["angleOrder"] for _, f in orders if f["angleOrder"] is not None]
    assert len(angles) > 250
    assert max(abs(a) for a in angles) <= limit + WIRE / 2
    steps = [abs(b - a) for a, b in zip(angles, angles[1:], strict=False)]
    max_rate = max(steps) / TS
    assert max_rate <= GEAR_RATE + WIRE / TS, f"order rate {math.degrees(max_rate):.2f} deg/s"
    positions = [fields_of(m)["position"] for _, m in decoded if m.PGN == 127245 and m.source == 11]
    pos_steps = [abs(b - a) for a, b in zip(positions, positions[1:], strict=False)
                 if a is not None and b is not None]
    # the measured angle moves no faster than the gear, within the rudder sensor's quantum and noise (0.1 deg,
    # 0.05 deg per reading: plant_emulator/sensors.py); a law that orders at the gear's full rate shows them
    assert max(pos_steps) <= GEAR_RATE * TS + RUDDER_SENSOR_QUANTUM + 4 * math.sqrt(2) * RUDDER_SENSOR_NOISE

    # the heading settles on the new heading to steer (the autopilot's 127237, as it measured it)
    htc = [(t, fields_of(m)) for t, m in decoded if m.PGN == 127237 and m.source == AUTOPILOT]
    target = scenario_run["target"]
    t_drop_wall = None
    status = [(t, s) for t, s in ((f.t, status_ext(f)) for f in frames if f.source == AUTOPILOT) if s]
    alarm_times = [t for t, s in status if s["alarms"] & 0x2]
    assert alarm_times, "the heading-lost alarm was never raised"
    t_drop_wall = alarm_times[0]
    # (the last messages before the alarm may already carry "heading not available": the sample is stale)
    before = [f for t, f in htc if t < t_drop_wall and f["vesselHeading"] is not None][-20:]
    assert len(before) == 20
    for f in before:
        assert abs(_wrap(f["headingToSteerCourse"] - target)) <= 2 * WIRE
        assert abs(_wrap(f["vesselHeading"] - target)) <= math.radians(1.0), math.degrees(f["vesselHeading"])
    settle_err = max(abs(_wrap(f["vesselHeading"] - target)) for f in before)

    # heading-lost alarm raised during the dropout and cleared after recovery and the acknowledge
    last = status[-1][1]
    assert last["alarms"] & 0x2 == 0 and last["unacked"] & 0x2 == 0, last
    raised = [s["alarms"] & 0x2 for _, s in status]
    assert raised.index(2) > 0 and raised[-1] == 0
    n_alarm_ticks = sum(1 for r in raised if r)  # 65300 every 250 ms of sim time, i.e. about 2 per tick
    # the controller switch (speed 12.75 -> 7 m/s across the 10.2 m/s threshold) in the status frames
    controllers = [s["controller"] for _, s in status]
    assert controllers[0] == 2 and controllers[-1] == 1, (controllers[0], controllers[-1])
    switch_at = controllers.index(1)
    assert all(c == 2 for c in controllers[:switch_at])
    assert status[-1][1]["switches"] >= 1
    figures.record("stand_assertions", claims=sorted(claims), rudder_limit_deg=round(math.degrees(limit), 2),
                   max_order_rate_deg_s=round(math.degrees(max_rate), 3),
                   max_abs_order_deg=round(math.degrees(max(abs(a) for a in angles)), 2),
                   settled_heading_error_deg=round(math.degrees(settle_err), 3),
                   heading_lost_status_frames=n_alarm_ticks, controller_switches=status[-1][1]["switches"],
                   orders=len(angles), status_frames=len(status))


def test_canplayer_replay_into_fresh_autopilot(artifacts, can_utils, candump, figures):
    from hil_tests.conftest import Candump

    # The fresh autopilot is started at once on vcan1 when there is one (the guest makes it), so that its
    # start overlaps the recording on vcan0; canplayer then maps vcan0 -> vcan1. Else it starts after the
    # recording, on vcan0.
    fresh_bus = "vcan1" if Path("/sys/class/net/vcan1").exists() else "vcan0"
    fresh = out = None
    try:
        if fresh_bus == "vcan1":
            out = Candump(can_utils["candump"], artifacts / "replay-out.log", channel="vcan1").start()
            _, fresh = _start_autopilot(artifacts / "replay", "n2k", channel="vcan1")
        # 1. a short recorded run, every sensor on NMEA 2000 (so that the recording holds all the inputs)
        candump.start()
        run = _run_stand(artifacts / "record", "n2k", 44.0,
                         ["--event", "2:engage", "--event", "4:heading=20"])
        candump.stop()
        assert run["plant"]["missed_ticks"] == 0 and run["plant"]["events"]["applied"] == 2
        recorded = [f for f in read_frames(candump.path) if f.extended]
        rec_orders = [f.data for f in recorded if f.pgn == 127245 and f.source == AUTOPILOT]
        assert len(rec_orders) >= 40

        # 2. the frames of everyone but the autopilot, replayed by canplayer into the fresh autopilot
        # gzipped as a run folder's candump.log.gz, played as the docs say: zcat LOG.gz | canplayer
        replay = artifacts / "replay-in.log.gz"
        # the time stamps stretched REPLAY_STRETCH times (the frames' order kept): a lockstep autopilot drops
        # a System Time that a newer one supersedes before it answered, and at the recorded pace (a tick
        # every ~0.1 s, as fast as the recorded autopilot answered) a guest on a loaded machine did
        t0 = recorded[0].t
        with gzip.open(replay, "wt") as fh:
            fh.write("".join(dataclasses.replace(f, t=t0 + REPLAY_STRETCH * (f.t - t0)).line() + "\n"
                             for f in recorded if f.source != AUTOPILOT))
        if fresh is None:
            out = Candump(can_utils["candump"], artifacts / "replay-out.log").start()
            _, fresh = _start_autopilot(artifacts / "replay", "n2k")
        assert out is not None
        _wait_claim(out, AUTOPILOT, fresh, timeout=600.0)
        # no -I: canplayer reads stdin; it keeps the log's time stamps, which the replay log stretches
        player = [can_utils["canplayer"]]
        if fresh_bus != "vcan0":
            player.append(f"{fresh_bus}=vcan0")
        with subprocess.Popen(["zcat", str(replay)], stdout=subprocess.PIPE) as zcat:
            rc = subprocess.run(player, stdin=zcat.stdout, capture_output=True, timeout=600)
        assert zcat.returncode == 0
        assert rc.returncode == 0, rc.stderr.decode()
        # the autopilot answers the last System Time frames a little after canplayer ends
        deadline = time.monotonic() + 120.0
        while time.monotonic() < deadline and _orders_in(out.path) < len(rec_orders):
            time.sleep(0.5)
        time.sleep(2.0)  # and nothing more comes
        fresh.terminate()
        fresh.wait(timeout=60)
        out.stop()
    finally:
        if fresh is not None and fresh.poll() is None:
            fresh.kill()
            fresh.wait(timeout=10)
        if out is not None and out.proc is not None and out.proc.poll() is None:
            out.proc.kill()
            out.proc.wait(timeout=10)
    replayed = [f for f in read_frames(out.path) if f.extended]
    rep_orders = [f.data for f in replayed if f.pgn == 127245 and f.source == AUTOPILOT]
    assert rep_orders == rec_orders, _first_difference(rec_orders, rep_orders)
    figures.record("stand_replay", bus=fresh_bus,
                   frames_replayed=sum(1 for f in recorded if f.source != AUTOPILOT),
                   orders_recorded=len(rec_orders), orders_replayed=len(rep_orders), replay_equal=True)


def _wait_claim(rec, address: int, proc: subprocess.Popen, timeout: float) -> None:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if proc.poll() is not None:
            raise AssertionError(f"the autopilot exited with {proc.returncode} (see replay/autopilot.stderr)")
        for line in rec.path.read_text().splitlines():
            fr = parse_line(line)
            if fr is not None and fr.extended and fr.pgn == 60928 and fr.source == address:
                return
        time.sleep(0.2)
    raise AssertionError(f"no address claim from {address} within {timeout:.0f} s")


def _orders_in(path: Path) -> int:
    n = 0
    for line in path.read_text().splitlines():
        fr = parse_line(line)
        if fr is not None and fr.extended and fr.pgn == 127245 and fr.source == AUTOPILOT:
            n += 1
    return n


def _first_difference(a: list[bytes], b: list[bytes]) -> str:
    for i, (x, y) in enumerate(zip(a, b, strict=False)):
        if x != y:
            return (f"orders differ first at tick {i}: recorded {x.hex()} replayed {y.hex()} "
                    f"({len(a)} vs {len(b)})")
    return f"{len(a)} recorded orders, {len(b)} replayed"
