"""The float twin behind the core's interface: ``TwinCore(design).step(cfg, st, inp, out)``.

The same call as ``firmware.core.autopilot.step(cfg, st, inp, out)``, so that the autopilot node can run on
either (``AutopilotNode(step_fn=TwinCore(design).step)``, ``autopilot run --core twin``): it reads the same
integer ``Inputs`` (wire units, as the HAL fills them from the bus), converts them to SI, steps the float
twin (``firmware.twin.Twin``) and writes every ``Outputs`` field the core writes, in wire units.

Floats are fine here: this is the twin, not the core (which stays integer only).

* ``cfg``: the core's configuration the node built (boot settings, thresholds, timeouts, ``bumpless``,
  ``two_dof``); its coefficients come from ``design.discrete`` unquantised, so ``cfg`` must describe the
  same bank and task period as ``design`` (checked on the first step: point count, Ts, thresholds and
  coefficient tables; the settings may differ, e.g. a stored rudder limit).
* ``st``: the node calls ``autopilot.reset(cfg, st, boot_alarms)`` on it before the first step; the twin
  takes the boot alarms from it (``st.unacked``, e.g. settings corrupt) on its first step. After every step
  it mirrors the integer-valued part of its state into ``st`` (mode, controller, candidate and dwell,
  switches, heading to steer, order, ages, alarms, runtime settings, tick count); the float states (ramp,
  prefilter, integrator, derivative) have no integer twin and are left as they are. The node reads only
  ``out`` after a step (``firmware/node.py``), never ``st``.
* Every alarm bit the core raises is modelled (off heading, heading lost, heading frozen, speed log lost,
  steering failure, task overrun; settings corrupt comes from the boot alarms), each with the core's rule
  evaluated in floats: a threshold met with equality may decide one tick apart.
* The inputs are converted as the core reads them: headings above the turn wrap, a ``*_fresh`` flag
  other than 0 means a fresh sample.
"""

from __future__ import annotations

import math

from firmware.core import io as cio
from firmware.core.io import Config, Inputs, Outputs, State
from firmware.design.config import Design

from .twin import ROT_RAD_S, STW_M_S, TWO_PI, WIRE_RAD, Twin


def _round(x: float) -> int:
    """Round half up, as the core's right shifts do."""
    return math.floor(x + 0.5)


def _s16(x: int) -> int:
    return -32768 if x < -32768 else 32767 if x > 32767 else x


def _s32(x: int) -> int:
    return -(1 << 31) if x < -(1 << 31) else (1 << 31) - 1 if x > (1 << 31) - 1 else x


def rad_to_heading(x: float) -> int:
    """A heading in rad to the wire (0.0001 rad, 0..HEADING_FULL-1)."""
    return _round((x % TWO_PI) / WIRE_RAD) % cio.HEADING_FULL


class TwinCore:
    """A stateful step function over the core's records, running the float twin."""

    def __init__(self, design: Design) -> None:
        self.design = design
        self.twin: Twin | None = None
        self._cfg: Config | None = None

    def _start(self, cfg: Config, st: State) -> Twin:
        d = self.design
        if cfg.n_points != len(d.discrete) or cfg.ts_ms != int(round(d.ts * 1000)):
            raise ValueError(f"TwinCore: cfg ({cfg.n_points} points, Ts {cfg.ts_ms} ms) is not the design's "
                             f"({len(d.discrete)} points, Ts {d.ts} s)")
        tables = [n for n in Config.__slots__ if n == "thr" or n[-2:] in ("_m", "_s")]
        other = [n for n in tables if getattr(cfg, n) != getattr(d.config, n)]
        if other:
            raise ValueError(f"TwinCore: cfg is not the design's bank (tables {', '.join(other[:4])} differ)")
        self._cfg = cfg
        self.twin = Twin(d, cfg, boot_alarms=int(st.unacked))
        return self.twin

    def step(self, cfg: Config, st: State, inp: Inputs, out: Outputs) -> None:
        """One control tick, the same call as ``firmware.core.autopilot.step``."""
        t = self.twin if self.twin is not None else self._start(cfg, st)
        h = inp.heading
        if h >= cio.HEADING_FULL:
            h -= cio.HEADING_FULL
        t.step_si(
            h * WIRE_RAD if inp.heading_fresh else None,
            inp.stw * STW_M_S if inp.stw_fresh else None,
            inp.rudder * WIRE_RAD if inp.rudder_fresh else None,
            inp.rot * ROT_RAD_S if inp.rot_fresh else None,
            int(inp.cmd), int(inp.cmd_arg), bool(inp.overrun),
            inp.xte * 0.01 if inp.xte_fresh else None,
            (inp.btk * WIRE_RAD, inp.bwp * WIRE_RAD, inp.dwp * 0.01,
             inp.bnx * WIRE_RAD if inp.bnx_ok else None, int(inp.arrival)) if inp.nav_fresh else None,
        )
        standby = t.mode == cio.MODE_STANDBY
        lim = t.rudder_limit_w
        order = 0 if standby else max(-lim, min(lim, _s16(_round(t.order / WIRE_RAD))))
        if t.mode == cio.MODE_OVERRIDE:  # the manual order is passed through as given (clamped to the gear)
            order = _s16(_round(t.order / WIRE_RAD))
        out.rudder_order = order
        out.rudder_order_valid = 0 if standby else 1
        out.mode = t.mode
        out.controller = t.point
        out.heading_to_steer = rad_to_heading(t.hts)
        out.setpoint = rad_to_heading(t.sp)
        out.alarms = t.active  # the condition alone, as the core
        out.alarms_unacked = t.unacked
        out.rudder_limit = lim
        out.rudder_limit_exceeded = 1 if t.exceeded else 0
        out.off_heading_limit = t.off_heading_limit_w
        out.off_heading_exceeded = 1 if t.offh else 0
        out.switches = t.switches
        out.settings_dirty = 1 if t.dirty else 0
        out.off_heading_delay = t.off_heading_delay
        out.rot_preset = t.rot_preset_w
        out.heading_error = _s32(_round(t.e / WIRE_RAD))
        out.turn_mode = t.turn_mode
        out.radius = t.radius_w
        out.xte_limit = t.xte_limit_w
        out.lookahead = t.nla_w
        status = 0
        if t.heading_ok:
            status |= cio.STATUS_HEADING_VALID
        if t.stw_age <= cfg.stw_timeout:
            status |= cio.STATUS_SPEED_VALID
        if t.rudder_age <= cfg.rudder_timeout:
            status |= cio.STATUS_RUDDER_VALID
        if t.frozen:
            status |= cio.STATUS_INTEGRATOR_FROZEN
        if t.refused:
            status |= cio.STATUS_ENGAGE_REFUSED
        if t.mode == cio.MODE_TURN or (t.mode == cio.MODE_NAV and t.ntr != 0):
            status |= cio.STATUS_TURNING
        if cfg.two_dof:
            status |= cio.STATUS_TWO_DOF
        out.status = status
        self._mirror(st, t, order)

    @staticmethod
    def _mirror(st: State, t: Twin, order: int) -> None:
        """The integer-valued part of the twin's state into the core's State record."""
        st.mode = t.mode
        st.point = t.point
        st.cand = t.cand
        st.cand_ticks = t.cand_ticks
        st.switches = t.switches
        st.hts = rad_to_heading(t.hts)
        st.order = order
        st.frozen = 1 if t.frozen else 0
        st.heading = rad_to_heading(t.heading)
        st.heading_age = t.heading_age
        st.rot = _s32(_round(t.rot_in / ROT_RAD_S))
        st.rot_age = t.rot_age
        st.stw = _round(t.stw / STW_M_S)
        st.stw_age = t.stw_age
        st.rudder = _s16(_round(t.rudder / WIRE_RAD))
        st.rudder_age = t.rudder_age
        st.freeze_ticks = t.freeze_ticks
        st.offh_ticks = t.offh_ticks
        st.steer_ticks = t.steer_ticks
        st.active = t.active
        st.unacked = t.unacked
        st.rudder_limit = t.rudder_limit_w
        st.off_heading_limit = t.off_heading_limit_w
        st.off_heading_delay = t.off_heading_delay
        st.offh_delay_ticks = t.offh_delay_ticks
        st.rot_preset = t.rot_preset_w
        st.turn_mode = t.turn_mode
        st.radius = t.radius_w

