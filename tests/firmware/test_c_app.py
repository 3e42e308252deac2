"""The C node as the autopilot process (`autopilot run --firmware c`, firmware/c_app.py): the bank's
configuration reaches it as a blob the host board hands over at boot (the settings store applied over it as
over the generated table), and a stand run over Zenoh with it gives the Python node's rudder orders, frame
for frame, and the same settings file."""

from __future__ import annotations

import math
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from bus.logfiles import parse_candump, read_log_text
from firmware.c.equivalence import py_values
from firmware.hal.c_node import CNode, build
from firmware.node import build_config
from firmware.settings import DEFAULTS, FileEeprom, MemEeprom, SettingsStore

pytestmark = pytest.mark.skipif(shutil.which("make") is None or shutil.which("gcc") is None,
                                reason="needs make and gcc (the C node's host library)")

ROOT = Path(__file__).resolve().parents[2]
#: settings away from the defaults in every field the node applies over its configuration
SETTINGS = DEFAULTS.with_changes(rudder_limit=1745, off_heading_limit=1396, off_heading_delay=150,
                                 hysteresis=35, dwell=70, rot=100000, two_dof=0, bumpless=0, law=0, weather=3,
                                 gear_rate=31, bank="linearized")


@pytest.fixture(scope="module")
def lib() -> Path:
    return build()


def _nv(settings) -> bytes:
    m = MemEeprom()
    SettingsStore(m).save(settings)
    return bytes(m.data)


@pytest.mark.parametrize("bank,ts", [("linearized", 0.1), ("paper", 0.1), ("linearized", 0.2)])
def test_the_bank_blob_with_the_settings_store_is_the_python_configuration(lib, bank, ts) -> None:
    """The configuration the C node runs = `build_config(bank, None, ts, settings)`, field for field: the
    blob (the bank, beta, period) with the stored settings applied over it by the node at boot."""
    cfg = build_config(bank, None, ts, SETTINGS)
    c = CNode(nv=_nv(SETTINGS), lib=lib)
    try:
        c.set_config(cfg)
        c.boot()
        assert c.config_in_use() == py_values(c.config_record(), cfg)
    finally:
        c.close()


def test_without_a_blob_the_node_runs_its_generated_table(lib) -> None:
    c = CNode(lib=lib)
    try:
        c.set_config(build_config("linearized", None, 0.1, DEFAULTS))
        c.set_config(None)
        c.boot()
        assert c.config_in_use() == py_values(c.config_record(), build_config("paper", None, 0.1, DEFAULTS))
    finally:
        c.close()


def test_packed_frames_in_and_out(lib) -> None:
    """A Zenoh sample's bytes in one call, the node's frames out as one: the same frames as one by one."""
    import can

    from bus.n2k.ids import pgn_of
    from bus.transports.zenoh_bus import pack_frame, unpack_frames

    c = CNode(lib=lib, lockstep=False)  # real time: the clock is the board's milliseconds
    one = CNode(lib=lib, lockstep=False)  # the same frames one by one
    try:
        c.boot()
        one.boot()
        claim, n = c.take_packed()
        assert n == 1 and pgn_of(unpack_frames(claim)[0][0].arbitration_id) == 60928
        assert one.take_tx() == [(m.arbitration_id, bytes(m.data)) for m in unpack_frames(claim)[0]]
        req = can.Message(arbitration_id=(6 << 26) | (59904 << 8) | (255 << 8) | 7, is_extended_id=True,
                          data=bytes([0x14, 0xF0, 0x01]))  # ISO request for 126996 to all
        std = can.Message(arbitration_id=0x123, is_extended_id=False, data=b"\x01")
        assert c.push_packed(pack_frame(std) + pack_frame(req)) == 1 and c.skipped == 1
        assert c.push_packed(pack_frame(req)[:-1]) == -1  # torn: nothing queued from the torn frame
        one.push([(req.arbitration_id, bytes(req.data))])
        for node in (c, one):
            node.set_millis(1000)
            node.poll()
        data, n = c.take_packed()
        frames, bad = unpack_frames(data)
        assert not bad and len(frames) == n
        assert sum(pgn_of(f.arbitration_id) == 126996 for f in frames) > 1  # a fast packet's frames
        assert [(f.arbitration_id, bytes(f.data)) for f in frames] == one.take_tx()
    finally:
        c.close()
        one.close()


def test_cli_refuses_the_nmea0183_wiring_in_one_line() -> None:
    r = subprocess.run([sys.executable, "-m", "firmware.cli", "run", "--firmware", "c", "--can", "virtual:x",
                        "--ticks", "1"], capture_output=True, text=True, cwd=ROOT, timeout=120)
    assert r.returncode == 2, r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "all-NMEA 2000" in lines[0] and "Traceback" not in r.stderr
    r = subprocess.run([sys.executable, "-m", "firmware.cli", "run", "--firmware", "c", "--core", "twin",
                        "--heading-from", "n2k", "--speed-from", "n2k", "--can", "virtual:x"],
                       capture_output=True, text=True, cwd=ROOT, timeout=120)
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1, r.stderr


def _orders(run_dir: Path) -> list[str]:
    out = []
    for line in read_log_text(run_dir / "candump.log").splitlines():
        m = parse_candump(line)
        if m is not None and (m.arbitration_id >> 8) & 0x3FFFF == 127245 and m.arbitration_id & 0xFF == 20:
            out.append(f"{m.arbitration_id:08X}#{bytes(m.data).hex()}")
    return out


def _zenoh_run(run_dir: Path, autopilot: str, settings: Path) -> tuple[list[str], dict, bytes]:
    from stand.rig import Stand, StandConfig

    run_dir.mkdir(parents=True)
    path = run_dir / "settings.eeprom"
    shutil.copyfile(settings, path)
    s = Stand(StandConfig(plant="container", wiring="n2k", seed=5, sea=3, run_dir=run_dir, logs="plain",
                          can="zenoh:tcp/127.0.0.1:0", answer_timeout=10.0, autopilot=autopilot,
                          settings_file=str(path)))
    try:
        s.run(1.0)
        s.panel.engage()
        s.tick()
        s.panel.set_heading(math.radians(25.0))
        s.run(10.0)
        s.panel.set_rudder_limit(math.radians(12.0))  # a persistent setting: the node saves its store
        s.run(6.0)
        counters = s.counters()
    finally:
        summary = s.close()
    assert summary is not None and summary["ticks"] > 150, summary
    return _orders(run_dir), counters, path.read_bytes()


def test_stand_over_zenoh_with_the_c_node_gives_the_python_nodes_orders(tmp_path) -> None:
    """The stand's plant and panel in this process, the autopilot as `autopilot run` over Zenoh: the C node
    (`--firmware c`) sends the Python node's 127245 frames, every one, and saves the same settings file."""
    settings = tmp_path / "settings.eeprom"
    SettingsStore(FileEeprom(settings)).save(SETTINGS.with_changes(law=1, weather=0, two_dof=1))
    py, cp, py_nv = _zenoh_run(tmp_path / "py", "node", settings)
    c, cc, c_nv = _zenoh_run(tmp_path / "c", "c", settings)
    assert cp["plant"]["missed_ticks"] == 0 and cc["plant"]["missed_ticks"] == 0
    assert len(py) > 150 and len(set(py)) >= 15  # the course change moved the rudder
    assert c == py
    assert c_nv == py_nv and c_nv != settings.read_bytes()  # the rudder limit saved, the same bytes
