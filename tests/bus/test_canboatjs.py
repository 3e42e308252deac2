"""Optional: the frames the nodes send, as candump -L lines, through canboatjs (the decoder of Signal K
server), to the same values. Runs when `node` is on PATH and a node_modules with @canboat/canboatjs is found
($CANBOATJS_NODE_MODULES, node_modules in the checkout: `npm install @canboat/canboatjs`, or the one Signal K
server brings, .signalk/node_modules, which scripts/setup installs: so CI runs it); skipped otherwise.

The one known difference is the heartbeat 126993: canboatjs 3.20 carries canboat's database 6.2.0, which
reads its interval in 0.01 s, so our 60 s (60000, as canboat's current database, ttlappalainen's library and
PyPI nmea2000 read it: docs/bus.md) shows as 600 s there. The test reads the resolution from canboatjs's own
database and checks the factor, so that it tells when canboatjs takes the newer database."""

from __future__ import annotations

import json
import math
import os
import shutil
import subprocess
from pathlib import Path

import pytest

from bus.logfiles import format_candump
from bus.n2k import pgns, units
from bus.n2k.claim import make_name
from bus.n2k.node import N2kNode

ROOT = Path(__file__).resolve().parents[2]
SCRIPT = Path(__file__).resolve().parent / "js" / "canboatjs_decode.js"


def _node_modules() -> Path | None:
    # scripts/setup installs Signal K server into .signalk, and canboatjs is its decoder: the same package
    for cand in (os.environ.get("CANBOATJS_NODE_MODULES"), str(ROOT / "node_modules"),
                 str(ROOT / ".signalk" / "node_modules")):
        if cand and (Path(cand) / "@canboat" / "canboatjs").is_dir():
            return Path(cand)
    return None


NODE, MODULES = shutil.which("node"), _node_modules()
pytestmark = pytest.mark.skipif(not (NODE and MODULES), reason="node with @canboat/canboatjs not available")

SENT = [
    (127250, {"sid": 3, "heading": 1.2345, "deviation": None, "variation": -0.0436, "reference": 0}),
    (127251, {"sid": 3, "rate": -0.0123}),
    (127245, {"instance": 0, "directionOrder": 2, "angleOrder": -0.2094}),
    (128259, {"sid": 3, "speedWaterReferenced": 7.25, "speedWaterReferencedType": 0}),
    (129025, {"latitude": 35.7123456, "longitude": -0.654321}),
    (129026, {"sid": 3, "cogReference": 0, "cog": 3.1001, "sog": 7.11}),
    (129539, {"sid": 3, "desiredMode": 3, "actualMode": 2, "hdop": 0.9, "vdop": 1.3}),
    (127237, {"steeringMode": 4, "headingToSteerCourse": 0.7854, "rudderLimit": 0.6109,
              "commandedRudderAngle": 0.0873, "vesselHeading": 0.7}),
]


def _hms(v: str) -> float:
    h, m, s = v.split(":")
    return 3600 * int(h) + 60 * int(m) + float(s)


def test_canboatjs_reads_our_frames(new_bus, clock, drain):
    tx, spy = new_bus(), new_bus()
    node = N2kNode(tx, make_name("autopilot", 4242), 42, clock=clock)
    node.start()
    clock.advance(0.3)
    node.poll()
    for pgn, si in SENT:
        assert node.send_si(pgn, si)
    lines = [format_candump(m, "vcan0") for m in drain(spy)]
    out = subprocess.run([NODE, str(SCRIPT)], input="\n".join(lines) + "\n", capture_output=True, text=True,
                         timeout=60, env={**os.environ, "NODE_PATH": str(MODULES)}, check=True)
    got = [json.loads(x) for x in out.stdout.splitlines()]
    done = [g for g in got if g is not None]
    by_pgn = {g["pgn"]: g["fields"] for g in done if g["src"] == 42}
    for pgn, si in SENT:
        theirs = by_pgn[pgn]
        ours = units.to_si(pgn, pgns.decode_raw(pgn, pgns.encode_raw(pgn, units.from_si(pgn, si))))
        for k, v in ours.items():
            f = pgns.get(pgn).field(k)
            if v is None:
                assert k not in theirs or theirs[k] is None, (pgn, k, theirs.get(k))
            elif f.kind == pgns.NUMBER and f.resolution != 1.0:
                assert theirs[k] == pytest.approx(v, abs=f.resolution / 2), (pgn, k)
    # the heartbeat: ours says 60 s; canboatjs scales the raw 60000 by its database's resolution
    db = json.loads((MODULES / "@canboat" / "ts-pgns" / "canboat.json").read_text())
    res = next(p for p in db["PGNs"] if p["PGN"] == 126993)["Fields"][0]["Resolution"]
    hb = by_pgn[126993]["dataTransmitOffset"]
    seconds = _hms(hb) if isinstance(hb, str) else float(hb)
    assert math.isclose(seconds, 60000 * res), (hb, res)
    assert res in (0.001, 0.01)  # 0.001: canboatjs took canboat's fix (#696); drop this note then
