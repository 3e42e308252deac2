"""The C core in-process (`--core c`, `firmware/c_core.py`): bit-exact, so a run on it writes the run folder
a run on the Python core writes (digested as `scripts/run-folder-digest` does); the default when it builds,
the Python core with a notice when it does not; an explicit `--core c` that cannot build is a usage error."""

from __future__ import annotations

import gzip
import hashlib
import importlib.machinery
import importlib.util
import json
import random
import re
from pathlib import Path

import pytest

from firmware import c_core
from firmware.core import autopilot, io
from firmware.hal.settings_file import SettingsFile
from firmware.node import build_design
from stand import cli
from stand.rig import Stand, StandConfig

ROOT = Path(__file__).resolve().parents[2]

SCENARIO = """name = "c-core"
duration_s = 150
seed = 3
[initial]
lat = 38.0
lon = 5.0
heading_deg = 90
speed_m_s = 5
[sea]
state = 4
[[event]]
t = 0
action = "engage"
heading_deg = 90
[[event]]
t = 10
action = "heading"
heading_deg = 130
[[event]]
t = 60
action = "fault"
fault = "dropout"
sensor = "gyro"
duration_s = 10
[[event]]
t = 100
action = "heading"
heading_deg = 70
"""


def _normalise():  # noqa: ANN202
    path = str(ROOT / "scripts" / "run-folder-digest")
    loader = importlib.machinery.SourceFileLoader("run_folder_digest", path)
    spec = importlib.util.spec_from_loader("run_folder_digest", loader)
    assert spec is not None
    mod = importlib.util.module_from_spec(spec)
    loader.exec_module(mod)
    return mod.normalise


def _digest(folder: Path) -> dict[str, str]:
    normalise = _normalise()
    out = {}
    for f in sorted(p for p in folder.rglob("*") if p.is_file()):
        data, rel = f.read_bytes(), str(f.relative_to(folder))
        if f.suffix == ".gz":
            data, rel = gzip.decompress(data), rel[:-3]
        # the two runs share a process: the in-process ports' names differ by the stand's number too
        data = re.sub(rb"stand-PID-\d+-", b"stand-PID-", normalise(data))
        out[rel] = hashlib.sha256(data).hexdigest()[:16]
    return out


def _run(tmp_path: Path, name: str, *args: str) -> dict:
    f = tmp_path / "s.toml"
    f.write_text(SCENARIO)
    assert cli.main(["run", str(f), "--out", str(tmp_path / name), "--json", "--no-progress", *args]) == 0
    return json.loads((tmp_path / name / "metrics.json").read_text())


def test_core_c_and_python_write_the_same_run_folder(tmp_path, capsys):
    c_core.load_core()  # builds it (make lib) if need be
    mc = _run(tmp_path, "c", "--core", "c")
    mp = _run(tmp_path, "py", "--core", "python")
    capsys.readouterr()
    assert mc["core_build"] == "c" and mp["core_build"] == "python"
    assert mc["core"] == mp["core"] == "fixed"
    assert mc["max_rudder_deg"] > 1.0 and mc["ticks"] == mp["ticks"] > 1000
    dc, dp = _digest(tmp_path / "c"), _digest(tmp_path / "py")
    assert {"candump.log", "nmea0183.log", "timeseries.csv", "metrics.json", "report.md"} <= set(dc)
    assert dc == dp
    # the bus log byte for byte (every frame the HAL sent on what the two cores computed)
    a, b = (gzip.decompress((tmp_path / d / "candump.log.gz").read_bytes()) for d in ("c", "py"))
    assert a == b and a.count(b"\n") > 5000


def test_the_default_is_the_c_core_when_it_builds():
    c_core.load_core()
    s = Stand(StandConfig(plant="container", speed=7.0, heading=1.5, lat=38.0, lon=5.0))
    try:
        assert s.core_build == "c" and s.core_notice is None
        assert s.autopilot is not None and s.autopilot.summary()["core"] == "c"
        # the node adopted the C records: the HAL fills the C inputs, the state read is the C state
        assert type(s.autopilot.inp).__name__ == "ap_inputs_t"
        assert type(s.autopilot.state).__name__ == "ap_state_t"
        s.panel.engage()
        for _ in range(30):
            s.tick()
        assert s.snapshot()["mode"] != "STANDBY" and s.autopilot.state.mode != 0  # the C state: engaged
    finally:
        s.close()


@pytest.fixture
def no_c_build(monkeypatch):  # noqa: ANN201
    """The C core as on a machine where it does not build."""
    monkeypatch.setattr(c_core, "_loaded", None)
    monkeypatch.setattr(c_core, "_load_error", "the C core did not build (gcc: not found)")


def test_the_default_falls_back_to_python_with_a_notice(tmp_path, capsys, no_c_build):
    m = _run(tmp_path, "r")
    err = capsys.readouterr().err
    assert m["core_build"] == "python" and "did not build" in m["core_notice"]
    assert "the Python core ran instead" in (tmp_path / "r" / "report.md").read_text()
    assert "did not build" in err


def test_explicit_core_c_that_cannot_build_exits_2(tmp_path, capsys, no_c_build):
    f = tmp_path / "s.toml"
    f.write_text(SCENARIO)
    assert cli.main(["run", str(f), "--out", str(tmp_path / "r"), "--core", "c", "--no-progress"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "did not build" in err[0] and "Traceback" not in err[0]


def test_autopilot_run_core_c_that_cannot_build_exits_2(capsys, no_c_build):
    from firmware import cli as fw_cli

    rc = fw_cli.main(["run", "--can", "virtual:nobuild", "--nmea", "local:nobuild", "--core", "c",
                      "--duration", "0.1"])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1 and "--core c" in err[0]


def test_a_failed_make_is_one_line(monkeypatch):
    from firmware.c import harness

    def failing(*targets: str) -> None:
        raise harness.BuildError("make lib failed:\ncc -O2 ap_core.c\nap_core.c:12:1: error: expected ';'\n")

    monkeypatch.setattr(c_core, "_loaded", None)
    monkeypatch.setattr(c_core, "_load_error", None)
    monkeypatch.setattr(harness, "make", failing)
    with pytest.raises(c_core.CoreUnavailable, match=r"did not build \(ap_core.c:12:1: error"):
        c_core.load_core()
    r = c_core.resolve("fixed")
    assert r.build == "python" and r.notice is not None and "error: expected" in r.notice


def test_c_step_on_python_records_equals_the_python_core():
    """The copying path (records the node did not adopt) against the Python core, on random inputs."""
    cfg = build_design("linearized", None, 0.1, SettingsFile.defaults()).config
    step = c_core.CCoreStep(cfg, io.ALARM_SETTINGS_CORRUPT)
    st = io.State()
    autopilot.reset(cfg, st, io.ALARM_SETTINGS_CORRUPT)
    rng = random.Random(5)
    pin, pout, cin, cout = io.Inputs(), io.Outputs(), io.Inputs(), io.Outputs()
    hdg = 10000
    for k in range(3000):
        hdg = (hdg + rng.randint(-40, 40)) % io.HEADING_FULL
        cmd = ((io.CMD_ENGAGE, 0) if k == 5 else
               (io.CMD_CHANGE_HEADING, rng.randint(-9000, 9000)) if k % 400 == 7 else (0, 0))
        vals = (hdg, int(rng.random() < 0.95), rng.randint(-20000, 20000), 1, 300, 1,
                rng.randint(-3000, 3000), 1, *cmd, 0)
        vals = vals + (0,) * (len(io.Inputs.__slots__) - len(vals))  # the track inputs (NAV) stay 0
        for i in (pin, cin):
            for name, v in zip(io.Inputs.__slots__, vals, strict=True):
                setattr(i, name, v)
        autopilot.step(cfg, st, pin, pout)
        step.step(cfg, None, cin, cout)
        names = io.Outputs.__slots__
        assert [getattr(pout, n) for n in names] == [getattr(cout, n) for n in names]
    assert pout.mode in (io.MODE_AUTO, io.MODE_TURN)
    assert [getattr(st, n) for n in io.State.__slots__] == [getattr(step.c_st, n) for n in io.State.__slots__]
