"""Equivalence of the C port with the Python core: identical inputs, identical outputs and state per tick.

Three ways to compare, one reference (``firmware.core.autopilot``):

* ``Lockstep``: the C core through ctypes beside the Python core, in the same process, tick by tick;
* ``check_runner``: a vector file through an ``ap_run`` executable (the host build, the sanitizer build,
  or the Cortex-M4 build under QEMU), its output file against the Python core over the same vectors.

Input sequences (``SOURCES``): random ones over the whole range of each C input type, scripted fault
sequences (sensor dropouts and freezes, steering failure, overruns, command storms, extreme arguments,
speed chatter across the bank thresholds), and a closed loop of the Python core steering a Nomoto ship
(the paper's working points) through heading changes and speed changes; and the inputs recorded from a
stand crossing (``vectors/crossing.apv``, recorded by the stand's ``stand/c_vectors.py``).

Run as a script for the long fuzz run: ``python -m firmware.c.equivalence --ticks 1000000 --vectors FILE.apv``
(``FILE.apv``: a whole recorded stand crossing, ``python -m stand.c_vectors record FILE.apv``).
"""

from __future__ import annotations

import argparse
import ctypes
import json
import math
import random
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path

from firmware.core import autopilot as pycore
from firmware.core import io

from . import harness
from .harness import CCore, Record

INPUT_NAMES = io.Inputs.__slots__
# wire-unit helpers for the generators
RAD = 10000.0  # wire units per rad (heading, rudder)
ROT_UNIT = 3.125e-8


# ---- mapping between the Python records and the C records --------------------------------------------------

def py_values(rec: Record, obj: object) -> tuple[int, ...]:
    """A Python core record (io.Config/State/Inputs/Outputs) flattened in the C record's wire order."""
    vals: list[int] = []
    for f in rec.fields:
        v = getattr(obj, f.name)
        if f.count == 1:
            vals.append(v)
        else:
            if len(v) != f.count:
                raise ValueError(f"{rec.name}.{f.name}: {len(v)} elements, C has {f.count}")
            vals.extend(v)
    return tuple(vals)


def check_layout(core: CCore) -> None:
    """The C records have the Python records' fields, in the same order (field for field)."""
    for rec, cls in ((core.config, io.Config), (core.state, io.State), (core.inputs, io.Inputs),
                     (core.outputs, io.Outputs)):
        if rec.names() != tuple(cls.__slots__):
            raise AssertionError(f"C {rec.name} fields {rec.names()} differ from Python {cls.__slots__}")


def out_of_type(rec: Record, vals: Sequence[int]) -> list[str]:
    """Fields whose Python value does not fit the C type (a port that could not be exact)."""
    bad = []
    i = 0
    for f in rec.fields:
        for k in range(f.count):
            if not f.lo <= vals[i + k] <= f.hi:
                bad.append(f"{f.name}[{k}]={vals[i + k]}" if f.count > 1 else f"{f.name}={vals[i + k]}")
        i += f.count
    return bad


def default_config() -> io.Config:
    """The design's default configuration (the one gen/ap_tables.h was exported from)."""
    from firmware.design.export_c import build_default_config

    return build_default_config()


def stale_tables(core: CCore) -> dict[str, tuple[int, int]]:
    """Fields where the C build's default configuration (gen/ap_tables.h) differs from the design's now."""
    return diff_fields(core.config, py_values(core.config, default_config()),
                       core.config.to_values(core.config_default()))


def config_from_values(core: CCore, vals: Sequence[int]) -> io.Config:
    cfg = io.Config()
    i = 0
    for f in core.config.fields:
        if f.count == 1:
            setattr(cfg, f.name, vals[i])
        else:
            setattr(cfg, f.name, tuple(vals[i:i + f.count]))
        i += f.count
    return cfg


@dataclass
class Mismatch:
    tick: int
    record: str  # "outputs" | "state" | "reset"
    fields: dict[str, tuple[int, int]]  # name -> (python, c)

    def __str__(self) -> str:
        diffs = ", ".join(f"{k}: python {p} c {c}" for k, (p, c) in list(self.fields.items())[:6])
        return f"tick {self.tick}: {self.record} differ ({diffs})"


def diff_fields(rec: Record, py: Sequence[int], c: Sequence[int]) -> dict[str, tuple[int, int]]:
    out: dict[str, tuple[int, int]] = {}
    i = 0
    for f in rec.fields:
        for k in range(f.count):
            if py[i + k] != c[i + k]:
                out[f.name if f.count == 1 else f"{f.name}[{k}]"] = (py[i + k], c[i + k])
        i += f.count
    return out


@dataclass
class Coverage:
    """What the compared ticks exercised (so a test can require that a sequence reaches each behaviour)."""

    modes: set[int] = field(default_factory=set)
    alarms: int = 0  # OR of Outputs.alarms and alarms_unacked (every bit raised; settings corrupt is unacked only)
    status: int = 0  # OR of Outputs.status
    commands: set[int] = field(default_factory=set)
    switches: int = 0  # controller switches, summed over runs
    plain_switches: int = 0  # of them: engaged (AUTO/TURN) switches on a bumpless = 0 configuration
    limit_exceeded: int = 0  # ticks with rudder_limit_exceeded
    settings_dirty: int = 0

    def see(self, inp: io.Inputs, out: io.Outputs) -> None:
        self.modes.add(out.mode)
        self.alarms |= out.alarms | out.alarms_unacked
        self.status |= out.status
        if inp.cmd:
            self.commands.add(inp.cmd)
        self.limit_exceeded += out.rudder_limit_exceeded
        self.settings_dirty += out.settings_dirty

    def merge(self, other: Coverage) -> None:
        self.modes |= other.modes
        self.alarms |= other.alarms
        self.status |= other.status
        self.commands |= other.commands
        self.switches += other.switches
        self.plain_switches += other.plain_switches
        self.limit_exceeded += other.limit_exceeded
        self.settings_dirty += other.settings_dirty

    def summary(self) -> str:
        known = sorted(c for c in self.commands if c < io.CMD_COUNT)
        unknown = len(self.commands) - len(known)
        return (f"modes {sorted(self.modes)}, alarm bits {self.alarms:#04x}, status bits {self.status:#04x}, "
                f"commands {known} + {unknown} unknown codes, {self.switches} controller switches "
                f"({self.plain_switches} engaged with plain switching), "
                f"{self.limit_exceeded} ticks at the rudder limit, {self.settings_dirty} settings changes")


@dataclass
class Result:
    ticks: int = 0
    mismatched_ticks: int = 0
    first: list[Mismatch] = field(default_factory=list)  # the first few mismatches
    coverage: Coverage = field(default_factory=Coverage)

    def add(self, m: Mismatch, keep: int = 5) -> None:
        if len(self.first) < keep:
            self.first.append(m)

    def merge(self, other: Result) -> None:
        self.ticks += other.ticks
        self.mismatched_ticks += other.mismatched_ticks
        for m in other.first:
            self.add(m)
        self.coverage.merge(other.coverage)


# ---- the lockstep comparison (host, ctypes) ----------------------------------------------------------------

class Lockstep:
    """The Python core and the C core side by side, fed identical inputs."""

    def __init__(self, core: CCore, cfg: io.Config, boot_alarms: int = 0) -> None:
        check_layout(core)
        self.core = core
        self.cfg = cfg
        cfg_vals = py_values(core.config, cfg)
        bad = out_of_type(core.config, cfg_vals)
        if bad:
            raise ValueError(f"configuration does not fit the C record: {bad}")
        self.c_cfg = core.config.from_values(cfg_vals)
        self.st = io.State()
        pycore.reset(cfg, self.st, boot_alarms)
        self.c_st = core.reset(self.c_cfg, boot_alarms)
        self.inp = io.Inputs()
        self.out = io.Outputs()
        self.c_inp = core.inputs.ctype()
        self.c_out = core.outputs.ctype()
        self._step = core.lib.ap_step
        self._step.argtypes = [ctypes.c_void_p] * 4
        self._args = tuple(ctypes.addressof(x) for x in (self.c_cfg, self.c_st, self.c_inp, self.c_out))
        self.tick = 0
        self.result = Result()
        d = diff_fields(core.state, py_values(core.state, self.st), core.state.to_values(self.c_st))
        if d:
            self.result.add(Mismatch(0, "reset", d))
            self.result.mismatched_ticks += 1

    def step(self, vals: Sequence[int]) -> bool:
        """One tick on both cores; True when outputs and state are identical."""
        inp, c_inp = self.inp, self.c_inp
        for name, v in zip(INPUT_NAMES, vals, strict=True):
            setattr(inp, name, v)
            setattr(c_inp, name, v)
        prev_switches = self.out.switches if self.tick else 0
        pycore.step(self.cfg, self.st, inp, self.out)
        self._step(*self._args)
        self.tick += 1
        self.result.ticks += 1
        self.result.coverage.see(inp, self.out)
        if (self.cfg.bumpless == 0 and self.out.switches != prev_switches
                and self.out.mode in (io.MODE_AUTO, io.MODE_TURN)):
            self.result.coverage.plain_switches += 1
        core = self.core
        po, co = py_values(core.outputs, self.out), core.outputs.to_values(self.c_out)
        ps, cs = py_values(core.state, self.st), core.state.to_values(self.c_st)
        if po == co and ps == cs:
            return True
        self.result.mismatched_ticks += 1
        if len(self.result.first) < 5:
            if po != co:
                self.result.add(Mismatch(self.tick, "outputs", diff_fields(core.outputs, po, co)))
            if ps != cs:
                self.result.add(Mismatch(self.tick, "state", diff_fields(core.state, ps, cs)))
        return False


# ---- input sources ---------------------------------------------------------------------------------------
# A source yields input tuples (INPUT_NAMES order); a closed-loop source reads the Python core's outputs of
# the previous tick from the lockstep it is given.

Source = Callable[[random.Random, int, "Lockstep | None"], Iterator[tuple[int, ...]]]


def _inputs(**kw: int) -> tuple[int, ...]:
    return tuple(kw.get(n, 0) for n in INPUT_NAMES)


def _wild_arg(rng: random.Random) -> int:
    r = rng.random()
    if r < 0.15:
        return rng.choice((-(1 << 31), (1 << 31) - 1, 0, -1, 1, 62831, 62832, 31416, -31416, 32767, -32768))
    if r < 0.4:
        return rng.randint(-(1 << 31), (1 << 31) - 1)
    return rng.randint(-70000, 70000)


def random_inputs(rng: random.Random, n: int, ls: Lockstep | None = None) -> Iterator[tuple[int, ...]]:
    """Random walks with random freshness, random commands, and now and then any value of each C type."""
    hdg = rng.randrange(62832)
    rot = 0
    stw = rng.randrange(0, 2000)
    rud = 0
    p_stale = rng.choice((0.0, 0.05, 0.3, 0.9))
    nrng = random.Random(hdg * 65536 + stw)  # the track inputs' own stream (the others' draws as before)
    for _ in range(n):
        hdg = (hdg + rng.randint(-300, 300)) % 62832
        rot = max(-(1 << 31), min((1 << 31) - 1, rot + rng.randint(-50000, 50000)))
        stw = max(0, min(65535, stw + rng.randint(-30, 30)))
        rud = max(-32768, min(32767, rud + rng.randint(-200, 200)))
        h, r, s, d = hdg, rot, stw, rud
        if rng.random() < 0.02:  # anything the C type holds
            h = rng.randrange(65536)
            r = rng.randint(-(1 << 31), (1 << 31) - 1)
            s = rng.randrange(65536)
            d = rng.randint(-32768, 32767)
        cmd, arg = 0, 0
        x = rng.random()
        if x < 0.03:
            cmd = rng.randrange(1, io.CMD_COUNT)
            arg = _wild_arg(rng)
        elif x < 0.035:
            cmd = rng.randrange(256)
            arg = _wild_arg(rng)
        fresh = [0 if rng.random() < p_stale else (1 if rng.random() < 0.95 else rng.randrange(256))
                 for _ in range(4)]
        if x >= 0.035 and nrng.random() < 0.01:  # NAV now and then
            cmd = io.CMD_NAV
        nav = _wild_track(nrng)
        yield _inputs(heading=h, heading_fresh=fresh[0], rot=r, rot_fresh=fresh[1], stw=s, stw_fresh=fresh[2],
                      rudder=d, rudder_fresh=fresh[3], cmd=cmd, cmd_arg=arg,
                      overrun=1 if rng.random() < 0.01 else 0, **nav)


def _wild_track(rng: random.Random) -> dict[str, int]:
    """Track inputs: mostly fresh plausible ones, now and then stale, or any value of each C type."""
    if rng.random() < 0.2:
        return {}
    if rng.random() < 0.05:
        return {"xte": rng.randint(-(1 << 31), (1 << 31) - 1), "xte_fresh": rng.randrange(256),
                "btk": rng.randrange(65536), "bwp": rng.randrange(65536),
                "dwp": rng.randint(-(1 << 31), (1 << 31) - 1), "bnx": rng.randrange(65536),
                "bnx_ok": rng.randrange(256), "arrival": rng.randrange(256), "nav_fresh": rng.randrange(256)}
    return {"xte": rng.randint(-50000, 50000), "xte_fresh": 1, "btk": rng.randrange(62832),
            "bwp": rng.randrange(62832), "dwp": rng.randint(0, 500000), "bnx": rng.randrange(62832),
            "bnx_ok": rng.randrange(2), "arrival": rng.choice((0, 0, 0, 0, 1, 2, 3)), "nav_fresh": 1}


def fault_sequences(rng: random.Random, n: int, ls: Lockstep | None = None) -> Iterator[tuple[int, ...]]:
    """Scripted faults on an engaged autopilot: dropouts, freezes, steering failure, overruns, commands."""
    t = 0
    while t < n:
        kind = rng.choice(("heading_loss", "speed_loss", "rudder_stuck", "overrun", "chatter", "storm",
                           "override", "limits", "extreme", "no_heading_engage", "heading_freeze"))
        hdg = rng.randrange(62832)
        stw = rng.choice((300, 637, 638, 639, 658, 659, 1000, 1020, 1040, 1530, 1551, 2000))
        rud = 0
        seg = rng.randint(50, 600)
        frz_end = 20 + rng.randint(30, 300)
        frz = hdg
        for k in range(seg):
            fresh = [1, 1, 1, 1]
            cmd, arg, over = 0, 0, 0
            if k == 0:
                cmd = io.CMD_ENGAGE
            elif k == 5:
                cmd, arg = io.CMD_CHANGE_HEADING, rng.randint(-20000, 20000)
            hdg = (hdg + rng.randint(-20, 20)) % 62832
            rud_cmd = rud
            if kind == "no_heading_engage":  # engage refused until the heading comes back
                fresh[0] = 1 if k > seg // 2 else 0
                if k % 7 == 0:
                    cmd = io.CMD_ENGAGE if k % 14 else io.CMD_STANDBY
            elif kind == "heading_freeze" and 20 <= k < frz_end:  # same heading, fresh, rudder over
                hdg = frz
                rud_cmd = 1500 if k % 50 else 0
            elif kind == "heading_freeze":
                frz = hdg
            elif kind == "heading_loss" and 20 <= k < 20 + rng.randint(5, 200):
                fresh[0] = 0
                fresh[1] = 0
            elif kind == "speed_loss" and k >= 20:
                fresh[2] = 0
            elif kind == "rudder_stuck" and k >= 10:
                rud_cmd = 1500 if k % 97 else -1500  # feedback does not follow
                fresh[3] = 1 if k < 150 else 0
            elif kind == "overrun" and rng.random() < 0.2:
                over = 1
            elif kind == "chatter":
                stw = rng.choice((637, 638, 639, 657, 658, 659, 1019, 1020, 1021, 1040, 1041))
            elif kind == "storm" and rng.random() < 0.5:
                cmd, arg = rng.randrange(1, io.CMD_COUNT), _wild_arg(rng)
            elif kind == "override" and k % 40 == 10:
                cmd, arg = rng.choice(((io.CMD_OVERRIDE_RUDDER, rng.randint(-40000, 40000)),
                                       (io.CMD_ENGAGE, 0), (io.CMD_STANDBY, 0), (io.CMD_ACK, 0)))
            elif kind == "limits" and k % 25 == 3:
                cmd = rng.choice((io.CMD_SET_RUDDER_LIMIT, io.CMD_SET_OFF_HEADING_LIMIT, io.CMD_SET_ROT,
                                  io.CMD_SET_OFF_HEADING_DELAY, io.CMD_SET_RADIUS, io.CMD_SET_TURN_MODE))
                arg = _wild_arg(rng)
            elif kind == "extreme":
                hdg = rng.choice((0, 62831, 62832, 65535, 31415, 31416))
                stw = rng.choice((0, 65535))
                rud_cmd = rng.choice((-32768, 32767, 0))
            yield _inputs(heading=hdg, heading_fresh=fresh[0], rot=rng.randint(-200000, 200000),
                          rot_fresh=fresh[1], stw=stw, stw_fresh=fresh[2], rudder=rud_cmd,
                          rudder_fresh=fresh[3], cmd=cmd, cmd_arg=arg, overrun=over)
            t += 1
            if t >= n:
                return


def closed_loop(rng: random.Random, n: int, ls: Lockstep | None = None) -> Iterator[tuple[int, ...]]:
    """The Python core steering the design's Nomoto ship (``firmware.design.sim.NomotoShip``, the paper's
    steering machine) with K and T interpolated in speed between the paper bank's working points: heading
    changes, speed changes across the bank thresholds, sensor noise and dropouts. Needs the lockstep (it
    reads the Python core's rudder order of the previous tick)."""
    from firmware.design.banks import paper_bank
    from firmware.design.sim import NomotoShip

    if ls is None:
        raise ValueError("closed_loop needs the lockstep")
    ts = ls.cfg.ts_ms / 1000.0
    points = paper_bank().points
    ship = NomotoShip(K=points[0].K, T=points[0].T, psi=rng.uniform(0, 2 * math.pi))
    u = rng.uniform(5.0, 19.0)
    u_target = u
    for k in range(n):
        if k % 1500 == 0:
            u_target = rng.uniform(4.0, 20.0)
        u += max(-0.01, min(0.01, u_target - u))
        j = max(0, min(len(points) - 2, sum(1 for p in points[1:-1] if u > p.speed)))
        p0, p1 = points[j], points[j + 1]
        a = max(0.0, min(1.0, (u - p0.speed) / (p1.speed - p0.speed)))
        ship.K, ship.T = p0.K + a * (p1.K - p0.K), p0.T + a * (p1.T - p0.T)
        if ls.out.rudder_order_valid:  # STANDBY: no order, the gear holds the last one
            ship.order = ls.out.rudder_order / RAD
        ship.advance(ts, 0.0)
        cmd, arg = 0, 0
        if k == 5:
            cmd = io.CMD_ENGAGE
        elif k % 1800 == 450:
            cmd, arg = io.CMD_CHANGE_HEADING, rng.choice((-1, 1)) * rng.randint(500, 15000)
        elif k % 1800 == 1350:  # an absolute heading the named way (the long way now and then)
            cmd, arg = rng.choice((io.CMD_SET_HEADING_STBD, io.CMD_SET_HEADING_PORT)), rng.randrange(62832)
        elif k % 4000 == 2000:
            cmd, arg = io.CMD_ACK, 0
        elif k % 3000 == 1200:  # radius turns and turns at the preset rate, in turn
            cmd, arg = io.CMD_SET_TURN_MODE, (k // 3000 + 1) % 2
        elif k % 3000 == 1210:
            cmd, arg = io.CMD_SET_RADIUS, rng.randint(300, 5000)
        hdg = int(round((ship.psi + rng.gauss(0, 0.0005)) * RAD)) % 62832
        yield _inputs(
            heading=hdg, heading_fresh=0 if rng.random() < 0.01 else 1,
            rot=max(-(1 << 31), min((1 << 31) - 1, int(round(ship.r / ROT_UNIT)))), rot_fresh=1,
            stw=max(0, min(65535, int(round((u + rng.gauss(0, 0.02)) * 100)))),
            stw_fresh=1 if k % 10 == 0 else 0,
            rudder=max(-32768, min(32767, int(round(ship.delta * RAD)))), rudder_fresh=1,
            cmd=cmd, cmd_arg=arg, overrun=0)


def trial_sequences(rng: random.Random, n: int, ls: Lockstep | None = None) -> Iterator[tuple[int, ...]]:
    """Sea trials (``MODE_TRIAL``, firmware/core/trial.py) on the design's Nomoto ship at a steady speed:
    engage, the TRIAL command (default, small, large or out-of-range amplitudes), then either the whole
    trial to its hand-back to STANDBY, or an abort by a lost heading or by an operator command at a random
    tick (STANDBY, a heading, a change, TRIAL again, ENGAGE, OVERRIDE, and the non-aborting ACK and limits;
    a negative amplitude: the two-level PRBS);
    then the next trial. Needs the lockstep (the Python core's rudder order of the previous tick)."""
    from firmware.design.banks import paper_bank
    from firmware.design.sim import NomotoShip

    if ls is None:
        raise ValueError("trial_sequences needs the lockstep")
    ts = ls.cfg.ts_ms / 1000.0
    points = paper_bank().points
    p = rng.choice(points)
    ship = NomotoShip(K=p.K, T=p.T, psi=rng.uniform(0, 2 * math.pi))
    u = p.speed
    start = 5  # the next engage
    trial_at = -1
    abort_at = -1
    abort_kind = ""
    lost = 0
    aborts = ("lost", "cmd", "none", "cmd", "lost")
    for k in range(n):
        if ls.out.rudder_order_valid:  # STANDBY: no order, the gear holds the last one
            ship.order = ls.out.rudder_order / RAD
        ship.advance(ts, rng.gauss(0.0, 0.0005))
        cmd, arg = 0, 0
        if k == start:
            cmd = io.CMD_ENGAGE
            trial_at = k + rng.randint(50, 300)
            abort_kind = rng.choice(aborts)
            abort_at = trial_at + rng.randint(1, rng.choice((300, 5500))) if abort_kind != "none" else -1
        elif k == trial_at:
            cmd, arg = io.CMD_TRIAL, rng.choice((0, 0, 175, 350, 10, -5, 2000, 40000, -175, -524, -873, -40000))
        elif k == abort_at and abort_kind == "lost":
            lost = rng.randint(5, 40)
        elif k == abort_at:
            cmd = rng.choice((io.CMD_STANDBY, io.CMD_SET_HEADING, io.CMD_CHANGE_HEADING, io.CMD_TRIAL,
                              io.CMD_ENGAGE, io.CMD_OVERRIDE_RUDDER, io.CMD_ACK, io.CMD_SET_RUDDER_LIMIT))
            arg = rng.randint(-3000, 3000) if cmd != io.CMD_SET_RUDDER_LIMIT else rng.randint(0, 7000)
            if cmd == io.CMD_SET_HEADING:
                arg = rng.randint(0, 62831)
        elif k > trial_at > 0 and ls.out.mode != io.MODE_TRIAL and start < trial_at:
            if ls.out.mode != io.MODE_STANDBY:  # left to AUTO or OVERRIDE: stand by first
                cmd = io.CMD_STANDBY
            start = k + rng.randint(20, 100)
        fresh = 1
        if lost > 0:
            lost -= 1
            fresh = 0
        elif rng.random() < 0.01:
            fresh = 0
        hdg = int(round((ship.psi + rng.gauss(0, 0.0005)) * RAD)) % 62832
        yield _inputs(
            heading=hdg, heading_fresh=fresh,
            rot=max(-(1 << 31), min((1 << 31) - 1, int(round(ship.r / ROT_UNIT)))), rot_fresh=fresh,
            stw=max(0, min(65535, int(round((u + rng.gauss(0, 0.02)) * 100)))),
            stw_fresh=1 if k % 10 == 0 else 0,
            rudder=max(-32768, min(32767, int(round(ship.delta * RAD)))), rudder_fresh=1,
            cmd=cmd, cmd_arg=arg, overrun=0)


def nav_sequences(rng: random.Random, n: int, ls: Lockstep | None = None) -> Iterator[tuple[int, ...]]:
    """NAV mode (firmware/core/track.py) on the design's Nomoto ship with a plotter: a route of random legs
    (4 legs of 600-2000 m, 30-160 deg turns either way), the ship's position integrated, cross-track error and bearings sent at
    1 Hz, legs sequenced at the arrival circle or the perpendicular; engage and NAV, now and then the position
    lost for a while (NAV falls back to AUTO: NAV again), heading orders, acknowledgements, a radius, an XTE
    limit or a lookahead set; the last waypoint ends the track. Needs the lockstep."""
    from firmware.design.banks import paper_bank
    from firmware.design.sim import NomotoShip

    if ls is None:
        raise ValueError("nav_sequences needs the lockstep")
    ts = ls.cfg.ts_ms / 1000.0
    p = rng.choice(paper_bank().points)
    ship = NomotoShip(K=p.K, T=p.T, psi=rng.uniform(0, 2 * math.pi))
    u = p.speed
    north, east = 0.0, 0.0
    b = ship.psi
    off = rng.choice((-400.0, 400.0))  # the ship starts off the track (steep intercepts: course difference)
    route = [(north - off * math.sin(b), east + off * math.cos(b))]
    for _ in range(4):
        d = rng.uniform(600.0, 2000.0)
        route.append((route[-1][0] + d * math.cos(b), route[-1][1] + d * math.sin(b)))
        b += math.radians(rng.uniform(30.0, 160.0)) * rng.choice((-1, 1))
    leg = 0
    lost = 0
    for k in range(n):
        if ls.out.rudder_order_valid:
            ship.order = ls.out.rudder_order / RAD
        ship.advance(ts, rng.gauss(0.0, 0.0002))
        u = 1.5 if 1500 < k % 4000 < 1800 else p.speed  # and slow now and then (the low speed alarm)
        north += u * ts * math.cos(ship.psi)
        east += u * ts * math.sin(ship.psi) + 0.2 * ts  # and a current
        a, w = route[leg], route[leg + 1]
        btk = math.atan2(w[1] - a[1], w[0] - a[0])
        xte = -(north - a[0]) * math.sin(btk) + (east - a[1]) * math.cos(btk)
        dist = math.hypot(w[0] - north, w[1] - east)
        perp = (w[0] - north) * math.cos(btk) + (w[1] - east) * math.sin(btk) <= 0.0
        last = leg + 2 >= len(route)
        if (dist < 200.0 or perp) and not last:
            leg += 1
        nxt = 0.0
        if not last:
            c = route[leg + 2] if leg + 2 < len(route) else w
            nxt = math.atan2(c[1] - w[1], c[0] - w[0])
        cmd, arg = 0, 0
        if k == 5:
            cmd = io.CMD_ENGAGE
        elif k == 10 or (k % 600 == 0 and ls.out.mode == io.MODE_AUTO):
            cmd = io.CMD_NAV
        elif k % 5000 == 2500:
            lost = rng.randint(20, 120)
        elif k % 3100 == 1700:
            cmd, arg = rng.choice(((io.CMD_ACK, 0), (io.CMD_SET_RADIUS, rng.randint(300, 4000)),
                                   (io.CMD_SET_XTE_LIMIT, rng.randint(-100, 20000)),
                                   (io.CMD_SET_LOOKAHEAD, rng.choice((0, 5, 300, 2000, 70000))),
                                   (io.CMD_CHANGE_HEADING, rng.randint(-3000, 3000)), (io.CMD_ENGAGE, 0)))
        nav: dict[str, int] = {}
        if lost > 0:
            lost -= 1
        elif k % 10 == 0:
            nav = {"xte": int(round(xte * 100)), "xte_fresh": 1,
                   "btk": int(round((btk % (2 * math.pi)) * RAD)) % 62832,
                   "bwp": int(round((math.atan2(w[1] - east, w[0] - north) % (2 * math.pi)) * RAD)) % 62832,
                   "dwp": int(round(dist * 100)), "bnx": int(round((nxt % (2 * math.pi)) * RAD)) % 62832,
                   "bnx_ok": 0 if last else 1,
                   "arrival": (io.NAV_ARRIVAL if dist < 200.0 else 0) | (io.NAV_PERPENDICULAR if perp else 0),
                   "nav_fresh": 1}
        hdg = int(round((ship.psi % (2 * math.pi) + rng.gauss(0, 0.0005)) * RAD)) % 62832
        yield _inputs(
            heading=hdg, heading_fresh=0 if rng.random() < 0.01 else 1,
            rot=max(-(1 << 31), min((1 << 31) - 1, int(round(ship.r / ROT_UNIT)))), rot_fresh=1,
            stw=max(0, min(65535, int(round((u + rng.gauss(0, 0.02)) * 100)))),
            stw_fresh=1 if k % 10 == 0 else 0,
            rudder=max(-32768, min(32767, int(round(ship.delta * RAD)))), rudder_fresh=1,
            cmd=cmd, cmd_arg=arg, overrun=0, **nav)


SOURCES: dict[str, Source] = {
    "random": random_inputs,
    "faults": fault_sequences,
    "closed_loop": closed_loop,
    "trial": trial_sequences,
    "nav": nav_sequences,
}


def random_config(core: CCore, rng: random.Random, base: io.Config) -> io.Config:
    """A valid configuration around the design's: random bank size, thresholds, gains and settings, each in
    the domain the design produces (filter pole and prefilter gain in [0, 1), shifts 0..62)."""
    cfg = config_from_values(core, py_values(core.config, base))
    n = rng.randint(1, io.MAX_POINTS)
    cfg.n_points = n
    cfg.default_point = rng.randrange(n)
    thr = sorted(rng.sample(range(100, 3000), n - 1)) if n > 1 else []
    cfg.thr = tuple(thr + [0] * (io.MAX_POINTS - len(thr)))
    cfg.hyst = rng.choice((0, 5, 20, 50))
    cfg.dwell_ticks = rng.choice((0, 1, 10, 100))

    def mant() -> int:
        return rng.choice((-1, 1)) * rng.randint(1 << 29, (1 << 30) - 1)

    for name in ("kp", "ki", "kd", "db", "cap"):
        ms = [mant() if rng.random() < 0.95 else 0 for _ in range(io.MAX_POINTS)]
        ss = [rng.randint(20, 62) for _ in range(io.MAX_POINTS)]
        if name == "cap":
            ms = [abs(m) for m in ms]
        setattr(cfg, name + "_m", tuple(ms))
        setattr(cfg, name + "_s", tuple(ss))
    for name in ("da", "pf", "pz"):  # |value| < 1: m < 2^30 with s >= 30
        setattr(cfg, name + "_m", tuple(rng.randint(0, (1 << 30) - 1) for _ in range(io.MAX_POINTS)))
        setattr(cfg, name + "_s", tuple(rng.randint(30, 62) for _ in range(io.MAX_POINTS)))
    cfg.rudder_limit = rng.randint(0, 7000)
    cfg.off_heading_limit = rng.randint(0, 40000)
    cfg.off_heading_delay = rng.randint(0, 7000)
    cfg.rot_preset = rng.randint(0, 3_000_000)
    cfg.two_dof = rng.randrange(2)
    cfg.bumpless = rng.randrange(2)
    cfg.freeze_window = rng.choice((1, 2, 10, 50, 255))
    cfg.heading_timeout = rng.randint(0, 30)
    cfg.stw_timeout = rng.randint(0, 100)
    cfg.rudder_timeout = rng.randint(0, 40)
    cfg.steer_rate = rng.randint(0, 400000)
    cfg.steer_tol = rng.randint(0, 1000)
    cfg.steer_delay = rng.randint(0, 60)
    # the planned law (half the random configurations run the paper's PID)
    cfg.law = rng.randrange(2)
    cfg.weather = rng.randint(0, 9)
    cfg.order_rate = rng.randint(1, 400000)
    cfg.order_db = rng.choice((0, 1, 800, 20000))
    cfg.turn_mode = rng.choice((0, 1, 1, 2))  # 2: not a turn mode (reset() takes it as rate)
    cfg.radius = rng.choice((0, 50, 1500, 30000, 65535, rng.randint(0, 65535)))
    for name in ("wf", "rq"):
        setattr(cfg, name + "_m", rng.randint(0, (1 << 30) - 1))
        setattr(cfg, name + "_s", rng.randint(30, 62) if name == "wf" else rng.randint(20, 40))
    for name in ("rm", "am", "fr", "fa", "gp", "gd", "gi"):
        ms = [mant() if rng.random() < 0.95 else 0 for _ in range(io.MAX_POINTS)]
        if name in ("rm", "am"):
            ms = [abs(m) for m in ms]
        setattr(cfg, name + "_m", tuple(ms))
        setattr(cfg, name + "_s", tuple(rng.randint(20, 62) for _ in range(io.MAX_POINTS)))
    # the sea law (weather = auto): its gains, filters and the detector's thresholds
    for name in ("sp", "sd", "qt"):
        ms = [mant() if rng.random() < 0.95 else 0 for _ in range(io.MAX_POINTS)]
        setattr(cfg, name + "_m", tuple(ms))
        setattr(cfg, name + "_s", tuple(rng.randint(20, 62) for _ in range(io.MAX_POINTS)))
    for name in ("qf", "sf", "sw", "vf", "rd"):
        setattr(cfg, name + "_m", rng.randint(0, (1 << 30) - 1))
        setattr(cfg, name + "_s", rng.randint(30, 62))
    cfg.ac = tuple(rng.choice((1, (1 << 31) - 1, rng.randint(1, 1 << 20))) for _ in range(io.MAX_POINTS))
    cfg.sa0 = rng.choice((0, 1, 50000, 500000, rng.randint(0, 1 << 30)))
    cfg.se2 = rng.choice((0, 1, 600000, 1000000, rng.randint(0, 1 << 30)))
    cfg.swh = rng.choice((0, -1, -220000, rng.randint(-(1 << 31), (1 << 31) - 1)))
    for name in ("sag", "seg"):
        setattr(cfg, name + "_m", rng.randint(0, (1 << 30) - 1))
        setattr(cfg, name + "_s", rng.randint(10, 62))
    # track control (NAV mode)
    cfg.nl0 = tuple(rng.randint(0, 65535) for _ in range(io.MAX_POINTS))
    cfg.nlt = tuple(rng.randint(0, 255) for _ in range(io.MAX_POINTS))
    cfg.nld = tuple(rng.choice((0, 30, 200, 65535)) for _ in range(io.MAX_POINTS))
    cfg.ni_m = tuple(rng.randint(0, (1 << 30) - 1) for _ in range(io.MAX_POINTS))
    cfg.ni_s = tuple(rng.randint(20, 62) for _ in range(io.MAX_POINTS))
    cfg.nbmax = rng.choice((0, 1, 14297737, 100_000_000))
    cfg.nav_timeout = rng.randint(0, 100)
    cfg.xte_limit = rng.randint(0, 65535)
    cfg.lookahead = rng.choice((0, 0, 5, 500, 65535))
    cfg.ncdl = rng.randint(0, 40000)
    cfg.numin = rng.randint(0, 2000)
    # the sea law's wave filter (change 19 at seaway): f and g below 1, q up to 4; from a generator of its own
    # seeded by this draw's values, so that the main stream (and the plans' coverage) stays that of main
    sub = random.Random(cfg.numin * 65536 + cfg.ncdl)
    cfg.nf = sub.randint(0, (1 << 30) - 1)
    cfg.ng = sub.randint(0, (1 << 30) - 1)
    cfg.nq = sub.randint(0, (1 << 31) - 1)
    return cfg


def plain_config(base: io.Config) -> io.Config:
    """``base`` with the paper's plain switching and law: no hysteresis, no dwell, no bumpless re-seeding,
    the paper's PID (the default configuration runs the planned law)."""
    cfg = io.Config()
    for name in io.Config.__slots__:
        setattr(cfg, name, getattr(base, name))
    cfg.hyst = 0
    cfg.dwell_ticks = 0
    cfg.bumpless = 0
    cfg.law = io.LAW_PAPER  # plain switching is the paper's rule: with the paper's PID
    return cfg


@dataclass
class Segment:
    source: str
    ticks: int
    seed: int
    config: str  # "default" | "random" | "plain"


NAV_TICKS = 20_000  # the lockstep's NAV segment (a route of 4 legs at a bank speed, position lost, the end)
TRIAL_TICKS = 20_000  # the lockstep's sea-trial segment (about two whole trials at Ts = 0.1 s, and aborts)


def plan(total: int, seed: int, segment: int = 5000) -> list[Segment]:
    """Split ``total`` ticks into segments: a third closed loop, a third faults, a third random; of every
    four segments, one on a random configuration (bumpless 0 or 1) and one on the design's configuration
    with plain switching (``plain_config``)."""
    rng = random.Random(seed)
    out: list[Segment] = []
    names = ("closed_loop", "faults", "random")
    kinds = ("default", "plain", "default", "random")
    i = 0
    while sum(s.ticks for s in out) < total:
        n = min(segment, total - sum(s.ticks for s in out))
        out.append(Segment(names[i % 3], n, rng.randrange(1 << 30), kinds[i % 4]))
        i += 1
    if total >= 50_000:  # and sea trials (whole ones and aborted ones) on the default configuration
        out.append(Segment("trial", TRIAL_TICKS, rng.randrange(1 << 30), "default"))
        out.append(Segment("nav", NAV_TICKS, rng.randrange(1 << 30), "default"))  # and NAV mode
    return out


def segment_config(core: CCore, seg: Segment, rng: random.Random, base: io.Config) -> io.Config:
    if seg.config == "random":
        return random_config(core, rng, base)
    if seg.config == "plain":
        return plain_config(base)
    return base


def run_lockstep(core: CCore, segments: Sequence[Segment], progress: Callable[[int], None] | None = None,
                 record: list[tuple[io.Config | None, list[tuple[int, ...]]]] | None = None) -> Result:
    """Every segment from a fresh reset; ``record`` collects (config or None for the default, inputs)."""
    base = default_config()
    total = Result()
    for seg in segments:
        rng = random.Random(seg.seed)
        cfg = segment_config(core, seg, rng, base)
        boot = rng.choice((0, 0, 0, io.ALARM_SETTINGS_CORRUPT))
        ls = Lockstep(core, cfg, boot)
        ins: list[tuple[int, ...]] = []
        for vals in SOURCES[seg.source](rng, seg.ticks, ls):
            ls.step(vals)
            if record is not None:
                ins.append(vals)
        if record is not None:
            record.append((None if seg.config == "default" else cfg, ins))
        ls.result.coverage.switches += ls.st.switches
        total.merge(ls.result)
        if progress:
            progress(seg.ticks)
    return total


# ---- the runners (ap_run on the host, with sanitizers, on the Cortex-M4) -----------------------------------

def python_reference(core: CCore, cfg: io.Config, boot: int,
                     inputs: Sequence[Sequence[int]]) -> tuple[tuple[int, ...], list[harness.Tick]]:
    """The Python core over a vector sequence: (state after reset, [(outputs, state) per tick])."""
    st, inp, out = io.State(), io.Inputs(), io.Outputs()
    pycore.reset(cfg, st, boot)
    init = py_values(core.state, st)
    ticks = []
    for vals in inputs:
        for name, v in zip(INPUT_NAMES, vals, strict=True):
            setattr(inp, name, v)
        pycore.step(cfg, st, inp, out)
        ticks.append((py_values(core.outputs, out), py_values(core.state, st)))
    return init, ticks


Reference = tuple[tuple[int, ...], list[harness.Tick]]


def reference_for(core: CCore, vectors: Path) -> Reference:
    """The Python core over a vector file (its configuration, or the default one)."""
    vec = harness.read_vectors(vectors, core)
    cfg = default_config() if vec.config is None else config_from_values(core, vec.config)
    return python_reference(core, cfg, vec.boot_alarms, vec.inputs)


def compare_output_file(core: CCore, vectors: Path, output: Path,
                        reference: Reference | None = None) -> Result:
    """An ``ap_run`` output file against the Python core (``reference``, computed when not given)."""
    ref_init, ref = reference if reference is not None else reference_for(core, vectors)
    init, got = harness.read_outputs(output, core)
    res = Result(ticks=len(ref))
    if init != ref_init:
        res.mismatched_ticks += 1
        res.add(Mismatch(0, "reset", diff_fields(core.state, ref_init, init)))
    if len(got) != len(ref):
        raise ValueError(f"{output}: {len(got)} ticks, expected {len(ref)}")
    for k, ((po, ps), (co, cs)) in enumerate(zip(ref, got, strict=True), start=1):
        if po != co or ps != cs:
            res.mismatched_ticks += 1
            if po != co:
                res.add(Mismatch(k, "outputs", diff_fields(core.outputs, po, co)))
            if ps != cs:
                res.add(Mismatch(k, "state", diff_fields(core.state, ps, cs)))
    return res


def run_runner(target: str, vectors: Path, output: Path, repeat: int = 1, timeout: float = 600.0) -> dict:
    """Run ``ap_run`` for ``target`` ("host", "san" or "cortex-m4"); returns its JSON summary line."""
    if target == "cortex-m4":
        cmd = harness.qemu_command(vectors, output, repeat)
    else:
        exe = harness.HOST_RUNNER if target == "host" else harness.SAN_RUNNER
        cmd = [str(exe), str(vectors), str(output), str(repeat)]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout, env=harness.runner_env(),
                          check=False)
    if proc.returncode != 0:
        raise RuntimeError(
            f"{target} runner exited {proc.returncode}:\n{proc.stdout[-2000:]}{proc.stderr[-4000:]}")
    lines = [ln for ln in proc.stdout.splitlines() if ln.startswith("{")]
    if not lines:
        raise RuntimeError(f"{target} runner printed no summary:\n{proc.stdout[-2000:]}")
    summary: dict = json.loads(lines[-1])
    return summary


def check_runner(core: CCore, target: str, vectors: Path, repeat: int = 1,
                 reference: Reference | None = None) -> tuple[Result, dict]:
    with tempfile.TemporaryDirectory(prefix="ap_run_") as tmp:
        out = Path(tmp) / "out.bin"
        summary = run_runner(target, vectors, out, repeat)
        return compare_output_file(core, vectors, out, reference), summary


def write_segment_vectors(core: CCore, path: Path, cfg: io.Config | None, inputs: Sequence[Sequence[int]],
                          boot: int = 0) -> int:
    cfg_vals = None if cfg is None else py_values(core.config, cfg)
    return harness.write_vectors(path, core, inputs, cfg_vals, boot)


# ---- the fuzz script ---------------------------------------------------------------------------------------

def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m firmware.c.equivalence",
        description="Fuzz the C port against the Python core (host, ctypes, lockstep).")
    parser.add_argument("--ticks", type=int, default=1_000_000, help="ticks to compare (default 1,000,000)")
    parser.add_argument("--seed", type=int, default=1, help="random seed (default 1)")
    parser.add_argument("--no-build", action="store_true", help="use the existing build/host/libapcore.so")
    parser.add_argument("--vectors", type=Path, action="append", default=[], metavar="FILE.apv",
                        help="also compare a vector file tick by tick (repeatable): a recorded stand "
                             "crossing, `python -m stand.c_vectors record FILE.apv` (about 46,000 ticks)")
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    args = parser.parse_args(argv)
    if args.ticks <= 0:
        print("equivalence: error: --ticks must be positive", file=sys.stderr)
        return 2
    for path in args.vectors:
        if not path.is_file():
            print(f"equivalence: error: --vectors {path}: no such file", file=sys.stderr)
            return 2
    core = harness.load(build=not args.no_build)
    check_layout(core)
    t0 = time.monotonic()
    done = [0]

    def progress(n: int) -> None:
        done[0] += n
        if not args.json and sys.stderr.isatty():
            print(f"\r{done[0]:>10,} / {args.ticks:,} ticks", end="", file=sys.stderr)

    res = run_lockstep(core, plan(args.ticks, args.seed), progress)
    for path in args.vectors:
        vec = harness.read_vectors(path, core)
        cfg = default_config() if vec.config is None else config_from_values(core, vec.config)
        ls = Lockstep(core, cfg, vec.boot_alarms)
        for vals in vec.inputs:
            ls.step(vals)
        if not args.json:
            print(f"{path}: {ls.result.ticks} ticks, {ls.result.mismatched_ticks} mismatches")
        res.merge(ls.result)
    dt = time.monotonic() - t0
    if not args.json and sys.stderr.isatty():
        print(file=sys.stderr)
    if args.json:
        print(json.dumps({"ticks": res.ticks, "mismatched_ticks": res.mismatched_ticks,
                          "seconds": round(dt, 1), "first": [str(m) for m in res.first]}))
    else:
        for m in res.first:
            print(m)
        print(f"covered: {res.coverage.summary()}")
        print(f"host (ctypes lockstep): {res.ticks} ticks, {res.mismatched_ticks} mismatches ({dt:.0f} s)")
    return 0 if res.mismatched_ticks == 0 else 1


if __name__ == "__main__":
    raise SystemExit(main())
