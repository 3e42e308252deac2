"""`ship-plant run` with a timeline and `autopilot run`, two processes over Zenoh (loopback), lockstep.

The timeline engages the autopilot, changes the preset heading and drops the gyro out for 3 s: the
bridge-panel node in the plant process sends the operator's commands over the bus, and decodes the
autopilot's status frames (127237 and 65300) into the plant's `--json` summary, where the heading-lost alarm
must show while the gyro is out and be gone after the acknowledge. Run twice: the same timeline gives the
same run (the events act before their tick's frames).
"""

from __future__ import annotations

import json
import math
import socket
import subprocess
import sys
import time

from bus.devices.panel import PANEL_NAME

EVENTS = ["1:engage", "3:heading=10", "15:fault=dropout,gyro,3", "25:ack"]


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _wait_for_claim(can_spec: str, address: int, timeout: float = 60.0) -> None:
    """Ask the bus for address claims (an ISO request from the null address) until `address` claims."""
    import can

    from bus.transports.can_spec import open_can

    request = can.Message(arbitration_id=0x18EAFFFE, is_extended_id=True, data=bytes([0x00, 0xEE, 0x00]))
    deadline = time.monotonic() + timeout
    with open_can(can_spec) as bus:
        while time.monotonic() < deadline:
            bus.send(request)
            end = time.monotonic() + 0.5
            while (msg := bus.recv(max(0.0, end - time.monotonic()))) is not None:
                if (msg.arbitration_id >> 8) & 0x3FF00 == 0xEE00 and msg.arbitration_id & 0xFF == address:
                    return
    raise AssertionError(f"no address claim from {address} within {timeout:.0f} s")


def _run_pair(autopilot_first: bool = False) -> tuple[dict, dict]:
    port = _free_port()
    can_spec = f"zenoh:tcp/127.0.0.1:{port}"
    plant_cmd = [sys.executable, "-m", "plant_emulator.cli", "run", "--can", can_spec, "--nmea", "none",
                 "--clock", "lockstep", "--model", "paper", "--heading-from", "n2k", "--speed-from", "n2k",
                 "--ts", "0.5", "--duration", "40", "--wait-autopilot", "60", "--answer-timeout", "5",
                 "--json"]
    for e in EVENTS:
        plant_cmd += ["--event", e]
    ap_cmd = [sys.executable, "-m", "firmware.cli", "run", "--can", can_spec,
              "--nmea", f"udp:127.0.0.1:{port}", "--heading-from", "n2k", "--speed-from", "n2k",
              "--clock", "lockstep", "--ts", "0.5", "--bank", "paper",
              "--accept-from", f"name:0x{PANEL_NAME.value:016X}", "--idle-timeout", "3", "--json"]
    plant = ap = None
    try:
        if autopilot_first:  # the autopilot up and claimed before the plant starts: it sends nothing unasked
            ap = subprocess.Popen(ap_cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
            _wait_for_claim(can_spec, 20)
        plant = subprocess.Popen(plant_cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
        if ap is None:
            ap = subprocess.Popen(ap_cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
        p_out, p_err = plant.communicate(timeout=120)
        a_out, a_err = ap.communicate(timeout=30)
    finally:
        for p in (plant, ap):
            if p is not None and p.poll() is None:
                p.kill()
                p.wait(timeout=10)
    assert plant.returncode == 0, p_err.decode()
    assert ap.returncode == 0, a_err.decode()
    return json.loads(p_out), json.loads(a_out)


def test_timeline_engage_heading_change_dropout_over_zenoh():
    ps, asum = _run_pair()
    assert ps["ticks"] == 80 and ps["missed_ticks"] == 0 and ps["orders_ignored"] == 0
    ev = ps["events"]
    assert ev["given"] == 4 and ev["applied"] == 5 and ev["operator_commands"] == 3
    assert ev["settle_timeouts"] == 0 and ev["wait_timeouts"] == 0
    assert ps["panel"]["follow_up"]["resent"] == 0, ps["panel"]["follow_up_notes"]
    assert [e["t"] for e in ev["log"]] == [1.0, 3.0, 15.0, 18.0, 25.0]

    panel = ps["panel"]
    assert panel["address"] == 30 and panel["autopilot_address"] == 20 and panel["commands_sent"] == 3
    assert panel["ext_frames"] >= 70 and panel["status_frames"] >= 70
    hist = panel["history"]
    assert hist[0]["mode"] == 0  # STANDBY at boot
    engaged = next(h["t"] for h in hist if h["mode"] != 0)
    assert engaged == 1.0  # the engage acts on the tick at 1 s: the autopilot's status of that tick shows it
    lost = [h for h in hist if "heading_lost" in h["alarms"]]
    assert lost, hist
    assert 15.0 < lost[0]["t"] < 18.0  # raised while the gyro is out
    assert panel["ext_frames_with_alarm"]["heading_lost"] >= 3
    cleared = next(h["t"] for h in hist if h["t"] > lost[0]["t"] and "heading_lost" not in h["alarms"])
    assert 18.0 <= cleared <= 25.0  # after the gyro is back, by the acknowledge at the latest
    last = panel["last"]
    assert last["alarms"] == [] and last["unacked"] == []
    assert last["mode"] in (1, 2)  # AUTO or TURN (the paper ship turns slowly)
    assert abs(last["heading_to_steer"] - math.radians(10)) < 2e-4

    # the autopilot's own account agrees
    assert asum["ticks"] == 80 and asum["alarms"] == 0 and asum["mode"] in (1, 2)
    assert asum["heading_to_steer"] == round(math.radians(10) * 1e4)
    assert asum["hal"]["accepted"]["command"] == 3 and asum["hal"]["ignored_commands"] == {}

    # the same timeline, the same run; this time with the autopilot up (and silent) before the plant starts
    ps2, asum2 = _run_pair(autopilot_first=True)
    assert ps2["state"] == ps["state"]
    assert ps2["panel"]["history"] == hist
    assert ps2["panel"]["ext_frames_with_alarm"] == panel["ext_frames_with_alarm"]
    assert asum2["rudder_order"] == asum["rudder_order"]
