"""The float twin: the same discretised controller as the core, in double precision, to measure what fixed
point costs.

Same difference equations, same order of operations, same setpoint path (preset rate of turn, turning
capability cap, step-invariant prefilter), same speed scheduling (thresholds, hysteresis, dwell), same
anti-windup and bumpless transfer; SI inputs (rad, m/s) without quantisation, unquantised coefficients
(``Design.discrete``). Not modelled (they do not change the rudder order in a healthy run): alarms and
supervision, OVERRIDE, the settings commands other than the rudder limit.
"""

from __future__ import annotations

import math

from firmware.core import io as cio
from firmware.design.config import Design

TWO_PI = 2.0 * math.pi


def _wrap(a: float) -> float:
    return (a + math.pi) % TWO_PI - math.pi


class Twin:
    def __init__(self, design: Design) -> None:
        self.d = design
        self.cfg = design.config
        self.ts = design.ts
        self.mode = cio.MODE_STANDBY
        self.point = self.cfg.default_point
        self.cand = self.point
        self.cand_ticks = 0
        self.switches = 0
        self.hts = 0.0
        self.ramp = 0.0
        self.pf = 0.0
        self.sp = 0.0
        self.e_prev = 0.0
        self.ed = 0.0
        self.integ = 0.0
        self.u = 0.0
        self.rudder_limit = self.cfg.rudder_limit * 1e-4
        self.rot = self.cfg.rot_preset * 3.125e-8
        self.thr = [t * 0.01 for t in self.cfg.thr[: self.cfg.n_points - 1]]
        self.hyst = self.cfg.hyst * 0.01
        self.order = 0.0
        self.exceeded = False

    def _indicated(self, stw: float, hyst: float) -> int:
        i = self.point
        n = self.cfg.n_points
        while i < n - 1 and stw > self.thr[i] + hyst:
            i += 1
        while i > 0 and stw <= self.thr[i - 1] - hyst:
            i -= 1
        return i

    def _schedule(self, stw: float) -> bool:
        hyst = 0.0 if self.mode == cio.MODE_STANDBY else self.hyst
        c = self._indicated(stw, hyst)
        if c == self.point:
            self.cand, self.cand_ticks = c, 0
            return False
        if c == self.cand:
            self.cand_ticks += 1
        else:
            self.cand, self.cand_ticks = c, 1
        if self.cand_ticks >= self.cfg.dwell_ticks or self.mode == cio.MODE_STANDBY:
            self.point, self.cand_ticks = c, 0
            self.switches += 1
            return True
        return False

    def tick(self, heading: float, stw: float, rudder: float, cmd: int = 0, arg: int = 0) -> float | None:
        heading = heading % TWO_PI
        if cmd == cio.CMD_ENGAGE and self.mode == cio.MODE_STANDBY:
            self.mode = cio.MODE_AUTO
            self.hts = self.ramp = self.pf = heading
            self.e_prev = self.ed = 0.0
            self.u = max(-self.rudder_limit, min(self.rudder_limit, rudder))
            self.integ = self.u
        elif cmd == cio.CMD_STANDBY:
            self.mode = cio.MODE_STANDBY
        elif cmd == cio.CMD_SET_HEADING and self.mode != cio.MODE_STANDBY:
            self.hts = (arg * 1e-4) % TWO_PI
        elif cmd == cio.CMD_CHANGE_HEADING and self.mode != cio.MODE_STANDBY:
            self.hts = (self.hts + arg * 1e-4) % TWO_PI
        elif cmd == cio.CMD_SET_RUDDER_LIMIT:
            self.rudder_limit = max(cio.RUDDER_LIMIT_MIN, min(self.cfg.rudder_max, arg)) * 1e-4
        switched = self._schedule(stw)
        if self.mode == cio.MODE_STANDBY:
            self.hts = self.ramp = self.pf = self.sp = heading
            self.integ = self.ed = self.e_prev = self.u = 0.0
            return None
        p = self.point
        dp = self.d.discrete[p]
        # setpoint path
        if self.cfg.two_dof:
            step = self.rot * self.ts
            cap = dp.cap * self.rudder_limit / 1e-4 / 4096.0 * 1e-4  # fine/tick per wire unit -> rad/tick
            if 0 < cap < step:
                step = cap
            dd = _wrap(self.hts - self.ramp)
            if dd > step:
                self.ramp = (self.ramp + step) % TWO_PI
            elif dd < -step:
                self.ramp = (self.ramp - step) % TWO_PI
            else:
                self.ramp = self.hts
            self.pf = (self.pf + dp.alpha * _wrap(self.ramp - self.pf)) % TWO_PI
        else:
            self.ramp = self.pf = self.hts
        # PID
        lim = self.rudder_limit
        sp = (self.pf + dp.pz * _wrap(self.ramp - self.pf)) % TWO_PI
        self.sp = sp
        e = _wrap(sp - heading)
        self.ed = dp.a * self.ed + dp.b * (e - self.e_prev)
        pterm = dp.kp * e
        dterm = dp.kd * self.ed
        if switched:
            self.integ = max(-lim, min(lim, self.u - pterm - dterm))
        else:
            inc = dp.ki * (e + self.e_prev)
            pre = pterm + self.integ + dterm
            if not ((pre >= lim and inc > 0) or (pre <= -lim and inc < 0)):
                self.integ = max(-lim, min(lim, self.integ + inc))
        u = pterm + self.integ + dterm
        self.exceeded = abs(u) > lim
        self.u = max(-lim, min(lim, u))
        self.e_prev = e
        self.mode = cio.MODE_TURN if self.ramp != self.hts else cio.MODE_AUTO
        self.order = self.u
        return self.order

    @property
    def setpoint(self) -> float:
        return self.sp

    @property
    def controller(self) -> int:
        return self.point
