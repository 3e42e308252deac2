"""`stand run --autopilot pil`: the firmware image on QEMU as the stand's autopilot process (its SLCAN line
bridged onto the stand's Zenoh bus by `autopilot pil`, on the default wiring its UART1 fed with the sensor
line's NMEA 0183), closed loop in lockstep; and the one-line refusals of what the image cannot run."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]

SHORT = """name = "pil-short"
description = "5 s on the MCU: engage and a course change"
duration = "00:00:05"
seed = 3

[plant]
model = "paper"

[autopilot]
bank = "paper"

[initial]
lat = 38.0
lon = 5.0
heading_deg = 90
speed_m_s = 12.75

[[event]]
t = 0.5
action = "engage"
heading_deg = 90

[[event]]
t = 2
action = "heading"
heading_deg = 95
"""


def _stand(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "stand.cli", *args], capture_output=True, text=True,
                          cwd=ROOT, timeout=300, check=False)


def test_the_mcu_refuses_a_bank_its_image_does_not_hold(tmp_path: Path) -> None:
    proc = _stand("run", "steps-1", "--autopilot", "pil", "--out", str(tmp_path / "r"), "--no-progress")
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "paper bank" in lines[0] and "Traceback" not in proc.stderr


@pytest.mark.skipif(shutil.which("qemu-system-arm") is None or shutil.which("arm-none-eabi-gcc") is None,
                    reason="needs qemu-system-arm and gcc-arm-none-eabi")
def test_a_closed_loop_run_on_the_mcu_answers_every_tick(tmp_path: Path) -> None:
    scen = tmp_path / "short.toml"
    scen.write_text(SHORT)
    out = tmp_path / "run"
    proc = _stand("run", str(scen), "--autopilot", "pil", "--out", str(out), "--no-progress")
    assert proc.returncode == 0, proc.stderr
    m = json.loads((out / "metrics.json").read_text())
    assert m["ticks"] == 50 and m["stand_stats"]["plant"]["missed_ticks"] == 0
    assert m["stand_stats"]["plant"]["orders"] >= 40  # engaged at 0.5 s: an order each tick after
    # the default wiring: heading, rate of turn and speed as NMEA 0183 on the image's UART1 (the plant's
    # sentences and tick markers through `autopilot pil --nmea`; no 127250 on the bus to steer by)
    assert m["wiring"] == "n0183" and m["autopilot"].startswith("pil")
    assert 'wiring = "n0183"' in (out / "scenario.toml").read_text()
    assert m["stand_stats"]["plant"]["sentences_out"] >= 150
