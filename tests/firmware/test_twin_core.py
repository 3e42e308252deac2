"""TwinCore: the float twin behind the core's step(cfg, st, inp, out), fed the core's integer inputs.

The core steers plant_emulator's paper plant in closed loop (course changes, speed changes across the bank's
thresholds, a heading dropout, an overrun, operator commands); its integer inputs, tick by tick, are fed to
TwinCore. Stated tolerance: the rudder order, setpoint and heading error within 2 wire units
(0.0002 rad = 0.011 deg) of the core's on every tick (measured: 1); mode, controller, switches, alarms,
status and every setting output equal on every tick.
"""

from __future__ import annotations

import math

import pytest

from firmware.core import Inputs, Outputs, State, io, reset, step
from firmware.design.config import Design, design_for
from firmware.settings import DEFAULTS, Settings
from firmware.twin_core import TwinCore
from plant_emulator import nomoto

OUT = io.Outputs.__slots__
IN = io.Inputs.__slots__
TOL = 2  # wire units (0.0001 rad) for the float quantities
APPROX = ("rudder_order", "setpoint", "heading_error")
DEFAULTS = DEFAULTS.with_changes(law=0)  # the twin follows the paper's PID
PLAIN = DEFAULTS.with_changes(hysteresis=0, dwell=0, bumpless=0)

Run = tuple[Design, list[tuple[int, ...]], list[tuple[int, ...]]]


def _script(k: int) -> tuple[int, int]:
    return {
        5: (io.CMD_ENGAGE, 0), 20: (io.CMD_CHANGE_HEADING, 5236),  # 30 deg to starboard
        4000: (io.CMD_CHANGE_HEADING, -3491), 3040: (io.CMD_ACK, 0), 6500: (io.CMD_SET_RUDDER_LIMIT, 1745),
        7000: (io.CMD_SET_ROT, 300000), 7010: (io.CMD_SET_HEADING, 20000),
        7500: (io.CMD_SET_OFF_HEADING_LIMIT, 900),
        7600: (io.CMD_SET_OFF_HEADING_DELAY, 50), 9000: (io.CMD_STANDBY, 0), 9100: (io.CMD_ENGAGE, 0),
    }.get(k, (0, 0))


def core_closed_loop(settings: Settings, n: int = 10_000) -> Run:
    """The fixed-point core on the paper plant; returns the design, the inputs and outputs of every tick."""
    d = design_for("paper", settings=settings)
    cfg = d.config
    st, inp, out = State(), Inputs(), Outputs()
    reset(cfg, st, 0)
    ship = nomoto.NomotoShip(speed=12.75, heading=1.0, gear="paper")
    rpm = {2500: nomoto.rpm_for_speed(12.75 * 1.35), 5500: nomoto.rpm_for_speed(12.75 * 0.7)}
    ins, outs = [], []
    for k in range(n):
        inp.heading = int(math.floor(ship.heading / 1e-4 + 0.5)) % io.HEADING_FULL
        inp.heading_fresh = 0 if 3000 <= k < 3030 else 1  # 3 s without heading: heading lost
        inp.rot, inp.rot_fresh = int(round(ship.r / 3.125e-8)), 1
        inp.stw, inp.stw_fresh = int(round(ship.speed * 100)), 1 if k % 10 == 0 else 0
        inp.rudder, inp.rudder_fresh = int(round(ship.gear.angle / 1e-4)), 1
        inp.cmd, inp.cmd_arg = _script(k)
        inp.overrun = 1 if k == 8000 else 0
        ins.append(tuple(getattr(inp, f) for f in IN))
        step(cfg, st, inp, out)
        outs.append(tuple(getattr(out, f) for f in OUT))
        ship.step(cfg.ts_ms / 1000, out.rudder_order * 1e-4 if out.rudder_order_valid else None, rpm.get(k))
    return d, ins, outs


def twin_replay(d: Design, ins: list[tuple[int, ...]], boot_alarms: int = 0) -> list[tuple[int, ...]]:
    tc = TwinCore(d)
    st, inp, out = State(), Inputs(), Outputs()
    reset(d.config, st, boot_alarms)  # what the node does before its first step
    res = []
    for vals in ins:
        for f, v in zip(IN, vals, strict=True):
            setattr(inp, f, v)
        tc.step(d.config, st, inp, out)
        res.append(tuple(getattr(out, f) for f in OUT))
    return res


def _field(rows: list[tuple[int, ...]], name: str) -> list[int]:
    i = OUT.index(name)
    return [r[i] for r in rows]


_RUNS: dict[str, Run] = {}


def _run(kind: str) -> Run:
    if kind not in _RUNS:
        _RUNS[kind] = core_closed_loop(DEFAULTS if kind == "bumpless" else PLAIN)
    return _RUNS[kind]


@pytest.mark.parametrize("kind", ["bumpless", "plain"])
def test_twin_core_follows_the_core_in_closed_loop(kind: str) -> None:
    d, ins, core_out = _run(kind)
    twin_out = twin_replay(d, ins)
    for name in OUT:
        a, b = _field(core_out, name), _field(twin_out, name)
        if name in APPROX:
            worst = max(abs(x - y) for x, y in zip(a, b, strict=True))
            assert worst <= TOL, f"{name}: {worst} wire units"
        else:
            bad = [k for k, (x, y) in enumerate(zip(a, b, strict=True)) if x != y]
            assert not bad, f"{name} differs at ticks {bad[:5]}: core {a[bad[0]]} twin {b[bad[0]]}"
    # what the run covered: both directions of switching, every mode but OVERRIDE, the alarms
    ctl = _field(core_out, "controller")
    assert {1, 2, 3} <= set(ctl) and _field(core_out, "switches")[-1] >= 2
    assert {io.MODE_STANDBY, io.MODE_AUTO, io.MODE_TURN} <= set(_field(core_out, "mode"))
    alarms = 0
    for x in _field(core_out, "alarms"):
        alarms |= x
    assert alarms & io.ALARM_HEADING_LOST and alarms & io.ALARM_TASK_OVERRUN
    assert max(abs(x) for x in _field(core_out, "rudder_order")) > 500  # the rudder really works


def test_twin_core_honours_bumpless() -> None:
    """The same inputs through TwinCore with bumpless 1 and 0: identical up to the first engaged switch,
    different there (the plain switch bumps the order, as the core's does)."""
    d_plain, ins, core_out = _run("plain")
    d_bump = design_for("paper", settings=DEFAULTS.with_changes(hysteresis=0, dwell=0))
    assert d_bump.config.bumpless == 1 and d_plain.config.bumpless == 0
    plain, bump = twin_replay(d_plain, ins), twin_replay(d_bump, ins)
    sw = _field(plain, "switches")
    modes = _field(plain, "mode")
    k = next(k for k in range(1, len(sw)) if sw[k] != sw[k - 1] and modes[k] != io.MODE_STANDBY)
    op, ob = _field(plain, "rudder_order"), _field(bump, "rudder_order")
    assert op[:k] == ob[:k]
    assert ob[k] == ob[k - 1]  # bumpless: continuous
    assert abs(op[k] - op[k - 1]) > 5  # plain: the P and D terms change with the gains
    assert abs(op[k] - _field(core_out, "rudder_order")[k]) <= TOL


def test_commands_honoured() -> None:
    """Every operator command through TwinCore as through the core (a still ship, an ideal gear)."""
    d = design_for("paper", settings=DEFAULTS)
    cfg = d.config
    tc = TwinCore(d)
    st_c, st_t = State(), State()
    reset(cfg, st_c, io.ALARM_SETTINGS_CORRUPT)
    reset(cfg, st_t, io.ALARM_SETTINGS_CORRUPT)
    inp, oc, ot = Inputs(), Outputs(), Outputs()
    rudder = 0
    seen: list[tuple[int, Outputs]] = []
    plan = [
        (3, io.CMD_ENGAGE, 0, False),  # no heading yet: refused
        (15, io.CMD_ENGAGE, 0, True),
        (20, io.CMD_SET_HEADING, 12000, True),
        (200, io.CMD_CHANGE_HEADING, -1000, True),
        (300, io.CMD_SET_RUDDER_LIMIT, 1000, True),
        (310, io.CMD_SET_OFF_HEADING_LIMIT, 500, True),
        (320, io.CMD_SET_ROT, -400000, True),
        (330, io.CMD_SET_OFF_HEADING_DELAY, 20, True),
        (600, io.CMD_ACK, 0, True),
        (700, io.CMD_OVERRIDE_RUDDER, 500, True),  # below 5 deg: a still heading is not "frozen"
        (750, io.CMD_ENGAGE, 0, True),
        (800, io.CMD_STANDBY, 0, True),
        (900, 200, 77, True),  # an unknown code: ignored
    ]
    cmds = {k: (c, a) for k, c, a, _ in plan}
    for k in range(950):
        inp.heading, inp.heading_fresh = 10000, 1 if k >= 10 else 0
        inp.rot, inp.rot_fresh = 0, 1
        inp.stw, inp.stw_fresh = 1275, 1
        inp.rudder, inp.rudder_fresh = rudder, 1
        inp.cmd, inp.cmd_arg = cmds.get(k, (0, 0))
        inp.overrun = 0
        step(cfg, st_c, inp, oc)
        tc.step(cfg, st_t, inp, ot)
        for name in OUT:
            a, b = getattr(oc, name), getattr(ot, name)
            assert abs(a - b) <= (TOL if name in APPROX else 0), f"tick {k} {name}: core {a} twin {b}"
        if oc.rudder_order_valid:
            rudder = oc.rudder_order
        if k in cmds:
            snap = Outputs()
            for name in OUT:
                setattr(snap, name, getattr(ot, name))
            seen.append((k, snap))
    got = dict(seen)
    assert got[3].mode == io.MODE_STANDBY and got[3].status & io.STATUS_ENGAGE_REFUSED
    assert got[3].alarms_unacked & io.ALARM_SETTINGS_CORRUPT  # the boot alarm, taken from the reset State
    assert not got[3].alarms & io.ALARM_SETTINGS_CORRUPT  # raised at boot, no active condition
    assert got[15].mode == io.MODE_AUTO and got[15].heading_to_steer == 10000
    assert got[20].heading_to_steer == 12000 and got[20].mode == io.MODE_TURN
    assert got[200].heading_to_steer == 11000
    assert got[300].rudder_limit == 1000 and got[300].settings_dirty == 1
    assert abs(got[300].rudder_order) <= 1000
    assert got[310].off_heading_limit == 500 and got[310].settings_dirty == 1
    assert got[320].rot_preset == 400000 and got[330].off_heading_delay == 20
    assert got[600].alarms_unacked == 0
    assert got[700].mode == io.MODE_OVERRIDE and got[700].rudder_order == 500
    assert got[750].mode in (io.MODE_AUTO, io.MODE_TURN)
    assert got[800].mode == io.MODE_STANDBY and got[800].rudder_order_valid == 0
    assert st_t.rudder_limit == 1000 and st_t.mode == io.MODE_STANDBY  # the mirrored integer state


def test_every_output_field_is_written() -> None:
    """A node running TwinCore sends complete status frames: no Outputs field is left as it was."""
    d = design_for("paper", settings=DEFAULTS)
    tc = TwinCore(d)
    st, inp, out = State(), Inputs(), Outputs()
    reset(d.config, st, 0)
    for name in OUT:
        setattr(out, name, -12345)
    inp.heading, inp.heading_fresh, inp.stw, inp.stw_fresh = 1000, 1, 1275, 1
    tc.step(d.config, st, inp, out)
    assert [n for n in OUT if getattr(out, n) == -12345] == []


def test_refuses_a_config_of_another_design() -> None:
    tc = TwinCore(design_for("paper", settings=DEFAULTS))
    other = design_for("paper", ts=0.2, settings=DEFAULTS).config
    st, inp, out = State(), Inputs(), Outputs()
    reset(other, st, 0)
    with pytest.raises(ValueError, match="not the design"):
        tc.step(other, st, inp, out)


def test_refuses_the_tables_of_another_bank() -> None:
    tc = TwinCore(design_for("paper", settings=DEFAULTS))
    other = design_for("paper", beta=30.0, settings=DEFAULTS).config  # same points and Ts, other gains
    st, inp, out = State(), Inputs(), Outputs()
    reset(other, st, 0)
    with pytest.raises(ValueError, match="not the design's bank"):
        tc.step(other, st, inp, out)
    # other settings on the same bank are fine (the boot settings come from cfg)
    cfg = design_for("paper", settings=DEFAULTS.with_changes(rudder_limit=1500)).config
    reset(cfg, st, 0)
    tc.step(cfg, st, inp, out)
    assert out.rudder_limit == 1500


def test_twin_core_follows_the_core_with_the_planned_law() -> None:
    """The planned law through TwinCore on the same inputs: the order within 0.1 deg, the setpoint within a
    few wire units, the same mode on all but a few ticks (the arrival decided in floats), the same alarms."""
    d, ins, core_out = core_closed_loop(DEFAULTS.with_changes(law=1))
    assert d.config.law == io.LAW_PLANNED
    twin_out = twin_replay(d, ins)
    ro_c, ro_t = _field(core_out, "rudder_order"), _field(twin_out, "rudder_order")
    assert max(abs(x - y) for x, y in zip(ro_c, ro_t, strict=True)) <= 18  # 0.1 deg
    sp_c, sp_t = _field(core_out, "setpoint"), _field(twin_out, "setpoint")
    assert max(min(abs(x - y), io.HEADING_FULL - abs(x - y)) for x, y in zip(sp_c, sp_t, strict=True)) <= 5
    modes = sum(1 for x, y in zip(_field(core_out, "mode"), _field(twin_out, "mode"), strict=True) if x != y)
    assert modes <= 20
    assert {io.MODE_AUTO, io.MODE_TURN} <= set(_field(core_out, "mode"))
    assert max(abs(x) for x in ro_c) > 500
