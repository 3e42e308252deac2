"""Optional: the frames the nodes send, recorded by CandumpWriter, through canboat's own C tools
(`candump2analyzer | analyzer -json -si`). Runs when both are on PATH or in $CANBOAT_BIN; skipped otherwise
(canboat is not packaged; build it from source: gcc, -lm)."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
from pathlib import Path

import pytest

from bus.n2k import pgns, units
from bus.n2k.claim import make_name
from bus.n2k.node import N2kNode, ProductInfo
from bus.record import CandumpWriter


def _tool(name: str) -> str | None:
    d = os.environ.get("CANBOAT_BIN")
    if d and (Path(d) / name).is_file():
        return str(Path(d) / name)
    return shutil.which(name)


ANALYZER, C2A = _tool("analyzer"), _tool("candump2analyzer")
pytestmark = pytest.mark.skipif(not (ANALYZER and C2A), reason="canboat analyzer not available")


SENT = [
    (127250, {"sid": 3, "heading": 1.2345, "deviation": None, "variation": -0.0436, "reference": 0}),
    (127251, {"sid": 3, "rate": -0.0123}),
    (127245, {"instance": 0, "directionOrder": 0, "position": 0.1047}),
    (127245, {"instance": 0, "directionOrder": 2, "angleOrder": -0.2094}),
    (128259, {"sid": 3, "speedWaterReferenced": 7.25, "speedWaterReferencedType": 0}),
    (129025, {"latitude": 35.7123456, "longitude": -0.654321}),
    (129026, {"sid": 3, "cogReference": 0, "cog": 3.1001, "sog": 7.11}),
    (
        127237,
        {
            "rudderLimitExceeded": 1,
            "offHeadingLimitExceeded": 0,
            "override": 0,
            "steeringMode": 4,
            "turnMode": 0,
            "headingReference": 0,
            "commandedRudderDirection": 1,
            "commandedRudderAngle": 0.0873,
            "headingToSteerCourse": 0.7854,
            "rudderLimit": 0.6109,
            "offHeadingLimit": 0.3491,
            "vesselHeading": 0.7,
        },
    ),
    (126992, {"sid": 7, "source": 5, "date": 20435, "time": 45296.1234}),
]


def test_canboat_analyzer_decodes_our_log(tmp_path, new_bus, clock):
    log = tmp_path / "candump.log"
    writer = CandumpWriter(log, iface="vcan0")
    node = N2kNode(
        new_bus(),
        make_name("autopilot", 4242),
        42,
        clock=clock,
        listeners=[writer],
        product_info=ProductInfo(model_id="AP model", software_version="1.2.3"),
    )
    node.start()
    clock.advance(0.3)
    node.poll()
    for pgn, si in SENT:
        assert node.send_si(pgn, si)
    asker = N2kNode(new_bus(), make_name("panel", 7), 60, clock=clock, heartbeat_interval=None)
    asker.start()
    clock.advance(0.3)
    asker.poll()
    asker.request(126996, dst=42)
    node.poll()  # logs the request and answers it (134 bytes, 20 frames)
    writer.stop()
    c2a = subprocess.run([C2A, str(log)], capture_output=True, text=True, timeout=30, check=True)
    out = subprocess.run(
        [ANALYZER, "-json", "-si"], input=c2a.stdout, capture_output=True, text=True, timeout=30, check=True
    )
    got = [json.loads(line) for line in out.stdout.splitlines() if line.startswith('{"timestamp')]
    data = [g for g in got if g["pgn"] not in (60928, 126993, 59904, 126996)]
    assert [g["pgn"] for g in data] == [p for p, _ in SENT]
    for (pgn, si), g in zip(SENT, data, strict=True):
        assert g["src"] == 42 and g["prio"] == pgns.get(pgn).priority
        ours = units.to_si(pgn, pgns.decode_raw(pgn, pgns.encode_raw(pgn, units.from_si(pgn, si))))
        d = pgns.get(pgn)
        for name, value in ours.items():
            f = d.field(name)
            theirs = g["fields"].get(f.label)
            if value is None:
                assert theirs is None, (pgn, name, theirs)
            elif f.kind == pgns.LOOKUP:
                assert theirs == pgns.LOOKUPS[f.lookup][value], (pgn, name, theirs)
            elif pgn == 126992 and name in ("date", "time"):
                continue  # printed as a date and a clock time
            else:
                assert theirs == pytest.approx(value, rel=1e-6, abs=f.resolution), (pgn, name, theirs, value)
    info = [g for g in got if g["pgn"] == 126996][0]["fields"]
    assert info["Model ID"] == "AP model" and info["Software Version Code"] == "1.2.3"
    claim = [g for g in got if g["pgn"] == 60928][0]
    assert claim["fields"]["Device Function"] == "Autopilot"
    assert claim["fields"]["Device Class"] == "Steering and Control surfaces"
