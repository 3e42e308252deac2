"""`[autopilot] core = "twin"`: the float twin steps in the integer core's place (docs/architecture.md,
"Core selection in the autopilot node"), in process through `step_fn`, as a process through `--core twin`."""

from __future__ import annotations

import json

import pytest

from stand import rig
from stand.rig import Stand, StandConfig


def test_bad_core_is_refused():
    with pytest.raises(ValueError, match="core must be one of"):
        Stand(StandConfig(core="analog"))


def test_an_autopilot_process_gets_core_twin(monkeypatch, tmp_path):
    """With real transports the autopilot is `autopilot run ... --core twin` (its command line)."""
    seen: list[list[str]] = []

    class Stop(Exception):
        pass

    def popen(cmd, **kw):  # noqa: ANN001, ANN003
        seen.append(list(cmd))
        raise Stop

    monkeypatch.setattr(rig.subprocess, "Popen", popen)
    for core in ("twin", "fixed"):
        with pytest.raises(Stop):
            Stand(StandConfig(can="virtual:core-cmd", nmea="udp:127.0.0.1:1", wiring="n2k", core=core))
    twin_cmd, fixed_cmd = seen
    assert twin_cmd[twin_cmd.index("--core") + 1] == "twin"
    assert "--core" not in fixed_cmd  # the default core of `autopilot run`


def test_in_process_twin_steers(monkeypatch):
    """The node steps `TwinCore(design).step` (counted), and the ship follows a course change as with the
    integer core: the two rudder orders stay within a fraction of a degree."""
    from firmware import twin_core

    calls = {"n": 0}
    real_step = twin_core.TwinCore.step

    def counting(self, cfg, st, inp, out):  # noqa: ANN001
        calls["n"] += 1
        return real_step(self, cfg, st, inp, out)

    monkeypatch.setattr(twin_core.TwinCore, "step", counting)
    traces = {}
    for core in ("fixed", "twin"):
        s = Stand(StandConfig(plant="container", speed=7.0, heading=1.5, lat=38.0, lon=5.0, core=core))
        try:
            s.panel.engage()
            for _ in range(10):
                s.tick()
            s.panel.set_heading(1.7)
            orders, heads = [], []
            for _ in range(600):
                s.tick()
                orders.append(s.plant_node.order)
                heads.append(s.plant.state.heading)
            traces[core] = (orders, heads, s.snapshot())
        finally:
            s.close()
    assert calls["n"] >= 600
    (of, hf, sf), (ot, ht, st) = traces["fixed"], traces["twin"]
    assert max(abs(x) for x in ot) > 0.01  # the twin ordered rudder
    assert max(abs(a - b) for a, b in zip(of, ot, strict=True)) < 0.01  # rad (0.57 deg)
    assert abs(ht[-1] - hf[-1]) < 0.01 and st["controller"] == sf["controller"]


def test_stand_run_core_twin_records_it(tmp_path, capsys):
    from stand import cli

    f = tmp_path / "s.toml"
    f.write_text(
        'name = "s"\nduration_s = 30\n[initial]\nlat = 38.0\nlon = 5.0\nheading_deg = 90\nspeed_m_s = 7\n'
        '[[event]]\nt = 0\naction = "engage"\nheading_deg = 100\n'
    )
    assert (
        cli.main(["run", str(f), "--out", str(tmp_path / "r"), "--core", "twin", "--json", "--no-progress"])
        == 0
    )
    m = json.loads(capsys.readouterr().out)
    assert m["core"] == "twin" and m["max_rudder_deg"] > 0.5
    assert 'core = "twin"' in (tmp_path / "r" / "scenario.toml").read_text()


def test_compare_orders_on_the_bus(tmp_path):
    """`stand compare --orders`: the autopilot's 127245 angle orders per control period, B - A."""
    from plant_emulator.node import EPOCH0
    from stand.compare import bus_orders, order_diffs

    def frame(t, sa, order, position):
        data = (
            bytes([0, 0xF8])
            + order.to_bytes(2, "little", signed=True)
            + position.to_bytes(2, "little", signed=True)
        )
        payload = (data + bytes([0xFF, 0xFF])).hex().upper()
        return f"({EPOCH0 + t:.6f}) vcan0 09F10D{sa:02X}#{payload}\n"

    for name, orders in (("a", (100, -200, 300)), ("b", (100, -150, 290))):
        (tmp_path / name).mkdir()
        lines = []
        for k, o in enumerate(orders):
            t = 0.1 * k
            lines.append(frame(t, 0x0B, 0x7FFF, 5))  # the gear's feedback: no order
            lines.append(f"({EPOCH0 + t:.6f}) vcan0 09F11214#FF00000000000000\n")  # another PGN
            lines.append(frame(t, 0x14, o, 0x7FFF))
        (tmp_path / name / "candump.log").write_text("".join(lines))
    got = bus_orders(tmp_path / "a" / "candump.log")
    assert list(got) == [0.0, 0.1, 0.2] and got[0.1] == pytest.approx(-200e-4 * 57.29577951308232)
    d = order_diffs(tmp_path / "a", tmp_path / "b")
    assert d["orders"] == 3 and d["differing"] == 2
    assert d["max_abs_deg"] == pytest.approx(50e-4 * 57.29577951308232, rel=1e-6) and d["t_max_s"] == 0.1
