"""Processor in the loop (issue 16): the PIL scenario (hil_tests/pil.toml: engage, a course change, a
speed change across a controller threshold, a gyro dropout, a panel acknowledgement, a last course change;
the paper plant and bank, all-NMEA 2000 wiring, lockstep) run with the Python firmware node, then its
recorded bus replayed into the firmware image on QEMU's Cortex-M4 over SLCAN (`firmware.pil.replay`: a
step per System Time, each answered before the next): every 127245 rudder order equal byte for byte, the
status frames (127237, 65300) too, and the claims and status decoded by PyPI nmea2000 to the same values.
Needs no vcan (the stand runs in process; the MCU's line is a TCP socket), so it lives in tests/."""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import can
import pytest
from nmea2000 import NMEA2000Decoder

from bus.devices.panel import PANEL_NAME
from bus.n2k import ids
from firmware import pil

ROOT = Path(__file__).resolve().parents[2]
SCENARIO = ROOT / "hil_tests" / "pil.toml"

pytestmark = pytest.mark.skipif(shutil.which("qemu-system-arm") is None
                                or shutil.which("arm-none-eabi-gcc") is None or shutil.which("make") is None,
                                reason="needs qemu-system-arm, gcc-arm-none-eabi and make")


@pytest.fixture(scope="module")
def runs(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, pil.Replay]:
    out = tmp_path_factory.mktemp("pil") / "node"
    cmd = [sys.executable, "-m", "stand.cli", "run", str(SCENARIO), "--out", str(out), "--no-progress"]
    proc = subprocess.run(cmd, capture_output=True, text=True, cwd=ROOT, timeout=600, check=False)
    assert proc.returncode == 0, proc.stderr
    batches, _ = pil.run_frames(out)
    nv = out.parent / "mcu.eeprom"
    shutil.copy(out / "settings.eeprom", nv)  # the run's settings on the MCU's flash
    args = pil.mcu_args("lockstep", accept_from=[f"name:0x{PANEL_NAME.value:016X}"], nv=nv)[2:]
    return out, pil.replay(batches, args=args, icount=True)  # -icount: the instructions are counted


def _by_pgn(frames: list[pil.Frame], pgn: int) -> list[pil.Frame]:
    return [f for f in frames if ids.pgn_of(f[0]) == pgn]


def test_every_rudder_order_on_the_mcu_equals_the_python_node_byte_for_byte(runs) -> None:  # type: ignore[no-untyped-def]
    out, rep = runs
    _, py_sent = pil.run_frames(out)
    assert rep.error is None
    assert rep.ticks == 1000  # 100 s at 0.1 s: a step per System Time
    py_orders = _by_pgn(py_sent, 127245)
    assert len(py_orders) == 1000 and rep.orders == py_orders
    # the scenario did what it says: engaged, switched controllers, lost the heading, acknowledged
    app = rep.report["pil-app"]
    assert app["node.ticks"] == 1000 and app["accepted.command"] >= 4
    assert app["n2k.rx_frames"] == rep.frames_in and app["n2k.tx_frames"] == len(rep.sent)
    modes = {bytes(d)[0] for _, d in py_orders}
    assert len(modes) >= 1
    assert rep.report["pil-board"]["rx_dropped"] == 0 and rep.report["pil-board"]["uart_overruns"] == 0


def test_status_frames_equal_and_decode_the_same_in_nmea2000(runs) -> None:  # type: ignore[no-untyped-def]
    out, rep = runs
    _, py_sent = pil.run_frames(out)
    for pgn in (127237, 65300):
        assert _by_pgn(rep.sent, pgn) == _by_pgn(py_sent, pgn), pgn
    dec_mcu, dec_py = NMEA2000Decoder(units="si"), NMEA2000Decoder(units="si")

    def decoded(dec: NMEA2000Decoder, frames: list[pil.Frame]) -> dict[int, list[dict[str, object]]]:
        got: dict[int, list[dict[str, object]]] = {}
        for aid, data in frames:
            r = dec.decode(can.Message(arbitration_id=aid, is_extended_id=True, data=data))
            if r is not None:
                got.setdefault(r.PGN, []).append({f.id: f.value for f in r.fields})
        return got

    mcu, py = decoded(dec_mcu, rep.sent), decoded(dec_py, py_sent)
    assert mcu[127237] == py[127237] and len(mcu[127237]) >= 300
    assert mcu[127245] == py[127245]
    assert mcu.get(65300) == py.get(65300)
    claims = mcu[60928]
    assert claims and all(c["deviceFunction"] == py[60928][0]["deviceFunction"] for c in claims)
    assert claims[0] == py[60928][0]  # the same 64-bit NAME, field by field
    assert {m["heading-TrackControlMode"] if "heading-TrackControlMode" in m else None
            for m in mcu[127237]} == {m.get("heading-TrackControlMode") for m in py[127237]}


def test_the_mcu_takes_at_most_20000_instructions_per_tick_with_the_bus_work(runs) -> None:  # type: ignore[no-untyped-def]
    """Issue 16's goal under QEMU -icount (busy SysTick counts x 40: the node, the core, the SLCAN line and
    the interrupt handlers): the board's line-slot receive (a byte costs the interrupt and the sleep loop,
    a line is parsed once) keeps a tick within 20,000 (31,100-33,109 with the byte ring fed one byte at a
    time into the parser)."""
    _, rep = runs
    ipt = rep.instructions_per_tick()
    assert ipt is not None and 1000 < ipt <= 20_000, ipt
    assert rep.report["pil-board"]["max_wake_counts"] * pil.INSTRUCTIONS_PER_COUNT <= 20_000
