"""The float twin: the same discretised controller as the core, in double precision, to measure what fixed
point costs (and, behind ``firmware.twin_core.TwinCore``, to run a whole stand on it).

Same difference equations, same order of operations as ``firmware.core.autopilot.step``: input ages,
operator command, speed scheduling (thresholds, hysteresis, dwell; bumpless re-seeding or the paper's plain
switching, ``Config.bumpless``), setpoint path (preset rate of turn, turning-capability cap, step-invariant
prefilter and its zero), PID with anti-windup, supervision (off heading, heading lost, heading frozen,
speed log lost, steering failure, task overrun; latched until acknowledged). SI values in floats (rad, rad/s,
m/s) without quantisation, unquantised coefficients (``Design.discrete``). The integer-valued settings
(rudder limit, off-heading limit and delay, preset rate of turn) are kept in their wire units as well, as the
operator set them.

Two entry points: ``tick(heading, stw, rudder, cmd, arg)`` (every sample fresh, no rate of turn; the design
tools' interface, returns the order in rad or None in STANDBY) and ``step_si(...)`` (each sample or None
when no fresh one arrived this tick, the rate of turn, the overrun flag: what ``TwinCore`` uses).

With ``Config.law = LAW_PLANNED`` (the default) the planned law (``firmware/core/planned.py``) in floats:
reference heading, rate and acceleration (rad, rad/s, rad/s^2) from the design's ``PlannedGains`` and the
fractions in ``firmware.design.config``, the same feedforward, damping, wave filter, deadband, integrator and
order rate limit and deadband.

Where the float twin may differ from the core by one tick or one wire unit: comparisons on quantities the
core quantises (the ramp reaching the heading to steer, the off-heading limit, the steering-check model),
and the wrap of headings at 2 pi instead of the core's 62832 wire units (1.5e-5 rad).
"""

from __future__ import annotations

import math

from firmware.core import io as cio
from firmware.core import planned
from firmware.core import track as ctk
from firmware.core import trial as ctr
from firmware.core.autopilot import OFF_HEADING_DELAY_MAX, ROT_MAX, ROT_MIN
from firmware.core.io import Config
from firmware.design.config import (
    ACCEL_FRACTION,
    DAMP_TAU_S,
    HELM_TAU_S,
    RATE_FRACTION,
    SEA_ACT0_DEG_S,
    SEA_ACT1_DEG_S,
    SEA_ERR1_DEG,
    SEA_ERR2_DEG,
    SEA_HOLD,
    SEA_LP_RAD_S,
    SEA_LP_ZETA,
    SEA_NOTCH_RAD_S,
    SEA_RATE_TAU_S,
    SEA_WAVE_TAU_S,
    SPEED_TAU_S,
    WAVE_TAU_S,
    Design,
    accel_cap,
)

TWO_PI = 2.0 * math.pi
WIRE_RAD = 1e-4  # heading and rudder wire unit, rad
ROT_RAD_S = 3.125e-8  # rate-of-turn wire unit, rad/s
STW_M_S = 0.01  # speed wire unit, m/s
FINE_RAD = WIRE_RAD / (1 << cio.FINE_SHIFT)
_EPS = 1e-9  # speed comparisons on the 0.01 m/s grid decide as the core's integer ones do


def _wrap(a: float) -> float:
    return (a + math.pi) % TWO_PI - math.pi


def _clamp(x: float, lo: float, hi: float) -> float:
    return lo if x < lo else hi if x > hi else x


def _iclamp(x: int, lo: int, hi: int) -> int:
    return lo if x < lo else hi if x > hi else x


class Twin:
    """The float controller. ``cfg`` (default ``design.config``) gives the boot settings, thresholds,
    timeouts and switching options; ``design.discrete`` the coefficients."""

    def __init__(self, design: Design, cfg: Config | None = None, boot_alarms: int = 0) -> None:
        cfg = design.config if cfg is None else cfg
        if cfg.n_points != len(design.discrete):
            raise ValueError(f"cfg has {cfg.n_points} points, the design {len(design.discrete)}")
        self.d = design
        self.cfg = cfg
        self.ts = cfg.ts_ms / 1000.0
        self.mode = cio.MODE_STANDBY
        self.point = _iclamp(cfg.default_point, 0, cfg.n_points - 1)
        self.cand = self.point
        self.cand_ticks = 0
        self.switches = 0
        self.hts = 0.0
        self.ramp = 0.0
        self.pf = 0.0
        self.sp = 0.0
        self.e = 0.0
        self.e_prev = 0.0
        self.ed = 0.0
        self.integ = 0.0
        self.u = 0.0
        self.order = 0.0
        self.frozen = False
        self.exceeded = False
        self.offh = False
        # the latest samples (SI) and their ages in ticks
        self.heading = 0.0
        self.heading_age = cio.AGE_MAX
        self.rot_in = 0.0
        self.rot_age = cio.AGE_MAX
        self.stw = 0.0
        self.stw_age = cio.AGE_MAX
        self.rudder = 0.0
        self.rudder_age = cio.AGE_MAX
        self.freeze_ticks = 0
        self.offh_ticks = 0
        self.steer_model = 0.0
        self.steer_ticks = 0
        self.active = 0
        self.unacked = boot_alarms
        self.refused = False  # ENGAGE refused this tick (no valid heading)
        self.dirty = False  # a persistent setting changed this tick
        self.heading_ok = False
        # runtime settings: wire units as set, and the SI values the law uses
        self.rudder_limit_w = _iclamp(cfg.rudder_limit, cio.RUDDER_LIMIT_MIN, cfg.rudder_max)
        self.off_heading_limit_w = _iclamp(cfg.off_heading_limit, cio.OFF_HEADING_MIN, cio.HEADING_HALF)
        self.off_heading_delay = _iclamp(cfg.off_heading_delay, 0, OFF_HEADING_DELAY_MAX)
        self.offh_delay_ticks = self._delay_ticks(self.off_heading_delay)
        self.rot_preset_w = _iclamp(cfg.rot_preset, ROT_MIN, ROT_MAX)
        self.turn_mode = cio.TURN_RADIUS if cfg.turn_mode == cio.TURN_RADIUS else cio.TURN_RATE
        self.radius_w = _iclamp(cfg.radius, cio.RADIUS_MIN, cio.RADIUS_MAX)  # m
        # NAV mode (firmware/core/track.py) in floats: the plotter's track (m, rad), its ages, the integral
        self.xte = 0.0
        self.xte_age = cio.AGE_MAX
        self.btk = self.bwp = self.dwp = self.bnx = 0.0
        self.nxv = False
        self.narr = 0
        self.nav_age = cio.AGE_MAX
        self.nbeta = 0.0
        self.ntr = ctk.NTR_TRACK
        self.ntk = 0.0
        self.nev = 0
        self.nrt = 0.0  # a NAV turn: the reference's rate on the arc (rad/s; 0: still building up), the old
        # leg's integral and bearing, how far inside the arc its end is aimed (track.turn_step)
        self.nbo = 0.0
        self.nob = 0.0
        self.nbk = 0.0  # m
        self.nca = 0.0  # the current along the plotter's leg, m/s (track._along_current; the core's nrt)
        self.nrho = 0.0  # in a NAV turn: that current over U, rad (the core's nbeta in a turn)
        self.xte_limit_w = _iclamp(abs(cfg.xte_limit), cio.XTE_LIMIT_MIN, cio.XTE_LIMIT_MAX)
        self.nla_w = 0
        self._set_lookahead(cfg.lookahead)
        self.thr = [t * STW_M_S for t in cfg.thr[: cfg.n_points - 1]]
        self.hyst = cfg.hyst * STW_M_S
        self.steer_rate = cfg.steer_rate * FINE_RAD
        self.steer_tol = cfg.steer_tol * WIRE_RAD
        self.ticks = 0
        # the planned law: reference heading, rate, remaining signed angle; filter states (SI)
        self.pr = 0.0
        self.rr = 0.0
        self.rem = 0.0
        self.fb = 0.0
        self.hr = 0.0
        self.wdb = 0.0
        self.wn = 0.0  # the weather helm's north and east components: helm = wn cos(psi) + we sin(psi)
        self.we = 0.0
        self.order_rate = cfg.order_rate * FINE_RAD  # rad per tick
        self.order_db = cfg.order_db * FINE_RAD
        self.wf = 1.0 - math.exp(-self.ts / WAVE_TAU_S)
        # the TRIAL mode (firmware/core/trial.py): phase, ticks, bits/switches, sign, LFSR; SI amplitudes
        self.tph = ctr.TRIAL_NONE
        self.tcnt = 0
        self.tbit = 0
        self.tsg = 0
        self.tlf = 0
        self.tamp = 0.0
        self.tsec = 1
        self.tbias = 0.0
        self.thdg = 0.0
        # the sea law (weather = auto): detector, second wave filter stage, helm observer (SI)
        self.sr = self.sr2 = self.se = self.fb2 = 0.0
        self.qr1 = self.qr2 = self.qu1 = self.qu2 = 0.0
        self.qf = 1.0 - math.exp(-self.ts / HELM_TAU_S)
        self.sf = 1.0 - math.exp(-self.ts / SEA_RATE_TAU_S)
        self.sw = 1.0 - math.exp(-self.ts / SEA_WAVE_TAU_S)
        # the sea law's wave filter (core change 14): a state variable filter, low-pass fb2, band-pass fb3
        self.fb3 = 0.0
        self.nf = 2.0 * math.sin(0.5 * SEA_LP_RAD_S * self.ts)
        self.nq = 2.0 * SEA_LP_ZETA
        self.ng = (SEA_LP_RAD_S / SEA_NOTCH_RAD_S) ** 2
        self.vf = 0.0  # the speed through water low-passed for the reference's limits (planned.speed_filter)
        self.vf2 = 0.0  # vf low-passed once more: vf2 - vf is the speed's trend (planned._brake_accel)
        self.vfa = 1.0 - math.exp(-self.ts / SPEED_TAU_S)
        self.rd = 0.0  # the damping's rate error low-passed (planned.planned_step, the gyro's noise)
        self.rda = 1.0 - math.exp(-self.ts / DAMP_TAU_S)
        # a_max's cap per point (design accel_cap, from the boot rudder limit and the gear's rate)
        self.acap = [accel_cap(g.K, g.T) for g in design.planned]

    # ---- runtime settings in SI ----------------------------------------------------------------------
    @property
    def rudder_limit(self) -> float:
        return self.rudder_limit_w * WIRE_RAD

    @property
    def off_heading_limit(self) -> float:
        return self.off_heading_limit_w * WIRE_RAD

    @property
    def rot(self) -> float:
        return self.rot_preset_w * ROT_RAD_S

    def _set_lookahead(self, arg: int) -> None:
        a = abs(arg)
        self.nla_w = _iclamp(a, ctk.NAV_LA_MIN, cio.LOOKAHEAD_MAX) if a != 0 else 0

    def _position_ok(self) -> bool:
        return self.xte_age <= self.cfg.nav_timeout and self.nav_age <= self.cfg.nav_timeout

    def _set_heading(self, h: float) -> None:
        """The planned law's absolute heading to steer, the short way (planned.set_heading)."""
        self.hts = h % TWO_PI
        d = _wrap(self.hts - self.pr)
        self.rem = math.pi if d <= -math.pi + 1e-12 else d

    def _nav(self) -> int:
        """NAV mode in floats (firmware/core/track.py step): line of sight with the integral, the wheel-over
        point, the turn on the radius; returns the alarm bits of the conditions now."""
        cfg = self.cfg
        al = 0
        if not self._position_ok():
            if self.ntr == ctk.NTR_TURN:
                self.nca = 0.0  # track.leave_nav
            self.mode, self.ntr = cio.MODE_AUTO, ctk.NTR_TRACK
            self.nev |= ctk.NEV_LOST
            self._set_heading(self.hts)
            return al
        arrived = self.narr & (cio.NAV_ARRIVAL | cio.NAV_PERPENDICULAR)
        if arrived and not self.nxv and self.ntr != ctk.NTR_TURN:
            self.mode, self.ntr = cio.MODE_AUTO, ctk.NTR_TRACK
            self.nev |= ctk.NEV_END
            self._set_heading(self.btk)
            return al
        p = self.point
        if self.ntr == ctk.NTR_TURN:
            al |= cio.ALARM_WHEEL_OVER
            if self.rem == 0 and self.rr == 0:
                self.ntr = ctk.NTR_AFTER
                # the integral on the new leg (track._crab_onto_new); the current along it from its fixes
                bmax = cfg.nbmax * FINE_RAD
                d = self.ntk - self.nob
                self.nbeta = _clamp(self.nbo * math.cos(d) + self.nrho * math.sin(d), -bmax, bmax)
                self.nca = 0.0
            elif self.nav_age == 0:
                self._turn_step()
        elif (self.ntr == ctk.NTR_TRACK and self.nxv
              and abs(_wrap(self.bnx - self.btk)) >= ctk.NAV_TURN_MIN * WIRE_RAD):
            d = _wrap(self.bnx - self.btk)
            a = min(abs(d), ctk.NAV_TURN_MAX * WIRE_RAD)
            y = self.dwp * math.sin(_wrap(self.bnx - self.bwp)) * (1.0 if d >= 0 else -1.0)
            eps = y - self.radius_w * (1.0 - math.cos(a))  # track.wheel_over: short of the arc's start
            # the rate the reference builds up: U/R, or its rate at the rudder limit (track.rmax_nav)
            g = self.d.planned[p]
            q = min(self.stw / max(self.d.bank.points[p].speed, 1e-3), ctk.NAV_AQ_MAX / 256.0)
            rs = min(self.stw / self.radius_w, RATE_FRACTION * g.K * self.rudder_limit * q)
            lead = self.stw * (cfg.nld[p] + self._ramp_s(rs))
            if eps <= lead * math.sin(a):
                self.nbk = min(255.0, lead * rs * self._ramp_s(rs) / 2.0)
                d = _wrap(self.bnx - self.btk)
                self.ntr, self.ntk = ctk.NTR_TURN, self.bnx
                lim = 127 * 16 * WIRE_RAD  # track: the old leg's crab angle in 16 wire units, at most 127
                self.nbo, self.nob = _clamp(self.nbeta, -lim, lim), self.btk
                bmax = cfg.nbmax * FINE_RAD  # and the current along the old leg across the new one
                self.nrho = self._along_ratio()
                crab = _clamp(self.nbo * math.cos(d) + self.nrho * math.sin(d), -bmax, bmax)
                self.hts = (self.bnx + crab) % TWO_PI
                dd = _wrap(self.hts - self.pr)
                if d < 0 and dd > 0:
                    dd -= TWO_PI
                if d >= 0 and dd < 0:
                    dd += TWO_PI
                self.rem = dd
                self.nrt = 0.0  # U/R while the rate builds up
                al |= cio.ALARM_WHEEL_OVER
            elif eps <= (lead + self.stw * ctk.NAV_WARN_S) * math.sin(a):
                al |= cio.ALARM_COURSE_CHANGE
        if self.ntr != ctk.NTR_TURN:
            bt, e = self.btk, self.xte
            dl = self._lookahead_m()
            if self.ntr == ctk.NTR_AFTER:
                bt, e = self.ntk, self._new_leg_xte()
                if abs(_wrap(self.btk - self.ntk)) < ctk.NAV_LEG_TOL * WIRE_RAD:
                    self.ntr = ctk.NTR_TRACK
                else:  # not sequenced yet: aimed NAV_AFTER beyond the new leg (track.step)
                    e += (ctk.NAV_AFTER if _wrap(self.ntk - self.nob) > 0 else -ctk.NAV_AFTER) / 100.0
            corr = _clamp(math.atan2(e, dl), -ctk.NAV_LOS_MAX * FINE_RAD, ctk.NAV_LOS_MAX * FINE_RAD)
            if self.heading_ok and self.ntr == ctk.NTR_TRACK and abs(e) < dl / (1 << ctk.NAV_BAND_SHIFT):
                ki = cfg.ni_m[p] / 2.0 ** cfg.ni_s[p] * FINE_RAD * 100.0  # rad per tick per m
                bmax = cfg.nbmax * FINE_RAD
                self.nbeta = _clamp(self.nbeta - ki * e, -bmax, bmax)
            h = (bt - corr + self.nbeta) % TWO_PI
            if abs(_wrap(h - self.hts)) >= ctk.NAV_STEP * WIRE_RAD:
                self._set_heading(h)
            if self.heading_ok and abs(_wrap(self.heading - bt)) > cfg.ncdl * WIRE_RAD:
                al |= cio.ALARM_COURSE_DIFF
        if abs(self.xte) > self.xte_limit_w:
            al |= cio.ALARM_XTE
        if self.stw * 100.0 < cfg.numin - _EPS:
            al |= cio.ALARM_LOW_SPEED
        return al

    def _lookahead_m(self) -> float:
        if self.nla_w:
            return float(self.nla_w)
        p = self.point
        d = self.cfg.nl0[p] + self.stw * self.cfg.nlt[p]
        return _clamp(d, ctk.NAV_DMIN / 100.0, ctk.NAV_XMAX / 100.0)

    def _new_leg_xte(self) -> float:
        """track.new_leg_xte: the error from the turn's new leg (m), the plotter's once it has sequenced."""
        if abs(_wrap(self.btk - self.ntk)) < ctk.NAV_LEG_TOL * WIRE_RAD:
            return self.xte
        return self.dwp * math.sin(_wrap(self.ntk - self.bwp))

    def _ramp_s(self, r: float) -> float:
        """track.ramp_ticks in seconds: half the time the reference builds the rate r up at a_max."""
        # the point's a_max times (U / U_p)**2, at most its cap (track.amax_nav)
        g = self.d.planned[self.point]
        q = min(self.stw / max(self.d.bank.points[self.point].speed, 1e-3), ctk.NAV_AQ_MAX / 256.0)
        amax = max(1e-12, min(ACCEL_FRACTION * g.K / g.T * self.rudder_limit * q * q, self.acap[self.point]))
        return min(abs(r) / (2.0 * amax), ctk.NAV_RAMP_MAX * self.ts)

    def _along_ratio(self) -> float:
        """track.along_ratio: the along-track current over the speed through the water (rad), within nbmax."""
        bmax = self.cfg.nbmax * FINE_RAD
        return _clamp(self.nca / max(self.stw, 0.005), -bmax, bmax)

    def _turn_step(self) -> None:
        """track.turn_step in floats: the NAV turn's rate that keeps the ship on the arc."""
        rs = max(1e-12, self.stw / self.radius_w)
        if self.nrt == 0.0:
            if abs(self.rr) >= rs * 15.0 / 16.0:  # built up: the arc kept from the next fix
                self.nrt = rs
            return
        y = self._new_leg_xte() * (1.0 if self.rem >= 0 else -1.0)
        phi = _wrap(self.heading - self.nob)
        # the drift angle on the arc, NAV_SLIP / 1000 L / R, the turn's way (track.turn_step)
        slip = ctk.NAV_SLIP / 1000.0 * self.cfg.nl0[self.point] / self.radius_w
        slip = slip if self.rem >= 0 else -slip
        crab = self.nbo * math.cos(phi) + self.nrho * math.sin(phi) + slip
        rho = abs(_wrap(self.ntk - (self.heading - crab)))
        eps = y - self.radius_w * (1.0 - math.cos(rho)) - self.nbk
        corr = math.atan2(eps, self._lookahead_m())
        if math.cos(rho) > ctk.NAV_ARC_COS / 16384.0:  # the turn's last 30 deg: the gain 2**NAV_ARC_LOW times
            corr = corr * (1 << ctk.NAV_ARC_LOW)
        r = rs * (1.0 - corr / FINE_RAD / 2.0 ** ctk.NAV_ARC_SHIFT)
        k = 1 << ctk.NAV_ARC_MIN_SHIFT
        self.nrt = _clamp(r, rs / k, rs * k)

    def _turn_rate(self) -> float:
        """The planned turn's preset rate (rad/s): the preset rate of turn, or U / R in radius mode (and in a
        NAV turn)."""
        if self.mode == cio.MODE_NAV and self.ntr == ctk.NTR_TURN and self.nrt != 0.0:
            return self.nrt
        if self.turn_mode == cio.TURN_RADIUS or (self.mode == cio.MODE_NAV and self.ntr != ctk.NTR_TRACK):
            return self.stw / self.radius_w
        return self.rot

    def _delay_ticks(self, delay_ds: int) -> int:
        return max(1, int(delay_ds * 100 / self.cfg.ts_ms))

    # ---- scheduling ------------------------------------------------------------------------------------
    def _indicated(self, stw: float, hyst: float) -> int:
        i = self.point
        n = self.cfg.n_points
        while i < n - 1 and stw > self.thr[i] + hyst + _EPS:
            i += 1
        while i > 0 and stw <= self.thr[i - 1] - hyst + _EPS:
            i -= 1
        return i

    def _schedule(self) -> bool:
        if self.stw_age > self.cfg.stw_timeout:  # speed log lost: keep the controller
            self.cand, self.cand_ticks = self.point, 0
            return False
        hyst = 0.0 if self.mode == cio.MODE_STANDBY else self.hyst
        c = self._indicated(self.stw, hyst)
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

    # ---- commands ----------------------------------------------------------------------------------------
    def _engage(self) -> None:
        self.mode = cio.MODE_AUTO
        self.hts = self.ramp = self.pf = self.heading
        self.e_prev = self.ed = 0.0
        self.frozen = False
        rud = self.rudder if self.rudder_age <= self.cfg.rudder_timeout else self.order
        lim = self.rudder_limit
        self.u = self.integ = self.order = _clamp(rud, -lim, lim)
        self.wn = self.integ * math.cos(self.heading)  # the weather helm in the earth frame (planned law)
        self.we = self.integ * math.sin(self.heading)
        self.offh_ticks = 0
        self.steer_model = self.u
        self.steer_ticks = 0
        self.pr, self.rr, self.rem, self.fb, self.hr = self.heading, 0.0, 0.0, 0.0, 0.0
        self.wdb = -math.radians(SEA_ACT0_DEG_S) * SEA_HOLD  # the sea law held off after engage
        self.sr = self.sr2 = self.se = self.fb2 = self.fb3 = self.qr1 = self.qr2 = 0.0
        self.qu1 = self.qu2 = self.u
        self.vf = self.stw
        self.rd = 0.0
        self.vf2 = self.stw

    # ---- the TRIAL mode (the core's trial.py in floats; the same integer schedule) ------------------------
    def _trial_sign(self) -> int:
        lf = self.tlf
        b = ((lf >> 6) ^ (lf >> 5)) & 1
        self.tlf = ((lf << 1) | b) & 127
        return 1 if b else -1

    def _trial_start(self, arg: int) -> None:
        amp = ctr.TRIAL_AMP if arg == 0 else abs(arg)
        self.tamp = _iclamp(amp, ctr.TRIAL_AMP_MIN, ctr.TRIAL_AMP_MAX) * WIRE_RAD
        if arg < 0:  # the two-level PRBS: negative (the flag)
            self.tamp = -self.tamp
        self.mode = cio.MODE_TRIAL
        self.tph, self.tcnt, self.tbit = ctr.TRIAL_PRBS, 0, 0
        self.tsec = max(1, min(1000, int(1000 // self.cfg.ts_ms)))
        lim = self.rudder_limit
        self.tbias = _clamp(self.integ, -lim, lim)  # the weather helm the heading hold had reached
        self.thdg = self.heading
        self.tlf = ctr.TRIAL_SEED
        self.tsg = self._trial_sign()

    def _trial_abort(self) -> None:
        if self.tph != ctr.TRIAL_END:
            self.tph, self.tcnt = ctr.TRIAL_END, 0

    def _trial(self) -> None:
        if not self.heading_ok:
            self._trial_abort()
        self.tcnt += 1
        e = _wrap(self.heading - self.thdg) if self.heading_ok else 0.0
        ew = math.floor(e / WIRE_RAD + 0.5)  # the bounds compared in whole wire units, as the core's headings
        amp = 0.0
        if self.tph == ctr.TRIAL_PRBS and self.tcnt >= ctr.TRIAL_HOLD_S * self.tsec:
            self.tcnt = 0
            self.tbit += 1
            if self.tbit >= ctr.TRIAL_BITS:
                self.tph, self.tbit = ctr.TRIAL_RELAY, 0
                self.tsg = -1 if ew > 0 else 1
            else:
                self.tsg = self._trial_sign()
        if self.tph == ctr.TRIAL_PRBS:
            amp = self.tamp
            if amp < 0:  # the two-level PRBS: the LFSR's level bit
                amp = -amp * (ctr.TRIAL_LEVEL2 if self.tlf & ctr.TRIAL_LEVEL_BIT else 1)
            if self.tsg > 0 and ew > ctr.TRIAL_BOUND:
                self.tsg = -1
            elif self.tsg < 0 and ew < -ctr.TRIAL_BOUND:
                self.tsg = 1
        elif self.tph == ctr.TRIAL_RELAY:
            amp = ctr.TRIAL_RELAY_AMP * WIRE_RAD
            bound = ctr.TRIAL_RELAY_BOUND
            if (self.tsg > 0 and ew > bound) or (self.tsg < 0 and ew < -bound):
                self.tsg = -self.tsg
                self.tbit += 1
            if self.tbit >= ctr.TRIAL_SWITCHES or self.tcnt >= ctr.TRIAL_RELAY_S * self.tsec:
                self._trial_abort()
        if self.tph == ctr.TRIAL_END:
            self.order = 0.0
            if self.tcnt >= ctr.TRIAL_END_S * self.tsec:
                self.mode, self.tph, self.tcnt = cio.MODE_STANDBY, ctr.TRIAL_NONE, 0
        else:
            lim = self.rudder_limit
            self.order = _clamp(self.tbias + self.tsg * amp, -lim, lim)
        self.u = self.order
        self.e = -e

    def _command(self, cmd: int, arg: int) -> None:
        auto = self.mode in (cio.MODE_AUTO, cio.MODE_TURN, cio.MODE_NAV)
        if self.mode == cio.MODE_NAV and cmd in (cio.CMD_ENGAGE, cio.CMD_SET_HEADING, cio.CMD_CHANGE_HEADING,
                                                 cio.CMD_SET_HEADING_STBD, cio.CMD_SET_HEADING_PORT):
            if self.ntr == ctk.NTR_TURN:
                self.nca = 0.0  # track.leave_nav
            self.mode, self.ntr = cio.MODE_AUTO, ctk.NTR_TRACK  # a heading order in NAV: heading mode
            if cmd == cio.CMD_ENGAGE:
                return
        if self.mode == cio.MODE_TRIAL and cmd in (cio.CMD_STANDBY, cio.CMD_SET_HEADING,
                                                   cio.CMD_CHANGE_HEADING, cio.CMD_TRIAL,
                                                   cio.CMD_SET_HEADING_STBD, cio.CMD_SET_HEADING_PORT):
            self._trial_abort()  # a steering command ends the trial: midships, then STANDBY
            return
        if cmd == cio.CMD_ENGAGE:
            if not auto:
                if self.heading_ok:
                    self._engage()
                else:
                    self.refused = True
        elif cmd == cio.CMD_STANDBY:
            self.mode = cio.MODE_STANDBY
        elif cmd == cio.CMD_SET_HEADING:
            if auto:
                self.hts = (_iclamp(arg, 0, cio.HEADING_FULL - 1) * WIRE_RAD) % TWO_PI
                if self.cfg.law == cio.LAW_PLANNED:
                    d = _wrap(self.hts - self.pr)
                    self.rem = math.pi if d <= -math.pi + 1e-12 else d  # exactly 180 deg: to starboard
        elif cmd == cio.CMD_CHANGE_HEADING:
            if auto:
                d = _iclamp(arg, 1 - cio.HEADING_HALF, cio.HEADING_HALF - 1) * WIRE_RAD
                if self.cfg.law == cio.LAW_PLANNED:  # the signed angle still to turn, at most one turn
                    d = _clamp(d, -TWO_PI - self.rem, TWO_PI - self.rem)
                    self.rem += d
                self.hts = (self.hts + d) % TWO_PI
        elif cmd == cio.CMD_SET_RUDDER_LIMIT:
            self.rudder_limit_w = _iclamp(arg, cio.RUDDER_LIMIT_MIN, self.cfg.rudder_max)
            self.dirty = True
        elif cmd == cio.CMD_SET_OFF_HEADING_LIMIT:
            self.off_heading_limit_w = _iclamp(arg, cio.OFF_HEADING_MIN, cio.HEADING_HALF)
            self.dirty = True
        elif cmd == cio.CMD_OVERRIDE_RUDDER:
            self.mode = cio.MODE_OVERRIDE
            self.order = _iclamp(arg, -self.cfg.rudder_max, self.cfg.rudder_max) * WIRE_RAD
            self.u = self.order
        elif cmd == cio.CMD_ACK:
            self.unacked = 0
            self.nev = 0
        elif cmd == cio.CMD_SET_ROT:
            self.rot_preset_w = _iclamp(abs(arg), ROT_MIN, ROT_MAX)
            self.dirty = True
        elif cmd == cio.CMD_SET_OFF_HEADING_DELAY:
            self.off_heading_delay = _iclamp(arg, 0, OFF_HEADING_DELAY_MAX)
            self.offh_delay_ticks = self._delay_ticks(self.off_heading_delay)
            self.dirty = True
        elif cmd == cio.CMD_TRIAL:
            if self.mode == cio.MODE_AUTO and self.heading_ok:
                self._trial_start(arg)
        elif cmd in (cio.CMD_SET_HEADING_STBD, cio.CMD_SET_HEADING_PORT):
            if auto:
                self.hts = (_iclamp(arg, 0, cio.HEADING_FULL - 1) * WIRE_RAD) % TWO_PI
                if self.cfg.law == cio.LAW_PLANNED:  # the named way, the long way if need be
                    d = _wrap(self.hts - self.pr)
                    if d <= -math.pi + 1e-12:
                        d = math.pi
                    if cmd == cio.CMD_SET_HEADING_STBD and d < 0:
                        d += TWO_PI
                    elif cmd == cio.CMD_SET_HEADING_PORT and d > 0:
                        d -= TWO_PI
                    self.rem = d
        elif cmd == cio.CMD_SET_RADIUS:
            self.radius_w = _iclamp(abs(arg), cio.RADIUS_MIN, cio.RADIUS_MAX)
            self.dirty = True
        elif cmd == cio.CMD_SET_TURN_MODE:
            if arg in (cio.TURN_RATE, cio.TURN_RADIUS):
                self.turn_mode = arg
                self.dirty = True
        elif cmd == cio.CMD_NAV:
            if self.mode != cio.MODE_NAV:
                ok = self.heading_ok and self._position_ok() and self.cfg.law == cio.LAW_PLANNED
                if ok and not auto:
                    self._engage()
                if ok:
                    if self.ntr == ctk.NTR_TURN:
                        self.nca = 0.0  # track.engage_nav
                    self.mode, self.ntr, self.nbeta, self.nev = cio.MODE_NAV, ctk.NTR_TRACK, 0.0, 0
                else:
                    self.refused = True
        elif cmd == cio.CMD_SET_XTE_LIMIT:
            self.xte_limit_w = _iclamp(abs(arg), cio.XTE_LIMIT_MIN, cio.XTE_LIMIT_MAX)
            self.dirty = True
        elif cmd == cio.CMD_SET_LOOKAHEAD:
            self._set_lookahead(arg)
            self.dirty = True

    # ---- the control law -------------------------------------------------------------------------------
    def _setpoint_path(self) -> None:
        dp = self.d.discrete[self.point]
        if not self.cfg.two_dof:
            self.ramp = self.pf = self.hts
            return
        step = self.rot * self.ts
        cap = dp.cap * self.rudder_limit_w * FINE_RAD  # fine/tick per wire unit of limit -> rad/tick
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

    def _pid(self, e: float, switched: bool) -> None:
        dp = self.d.discrete[self.point]
        lim = self.rudder_limit
        self.ed = dp.a * self.ed + dp.b * (e - self.e_prev)
        pterm = dp.kp * e
        dterm = dp.kd * self.ed
        if switched and self.cfg.bumpless:
            self.integ = _clamp(self.u - pterm - dterm, -lim, lim)
        else:
            inc = dp.ki * (e + self.e_prev)
            pre = pterm + self.integ + dterm
            if not ((pre >= lim and inc > 0) or (pre <= -lim and inc < 0)):
                self.integ = _clamp(self.integ + inc, -lim, lim)
        u = pterm + self.integ + dterm
        self.exceeded = abs(u) > lim
        self.u = _clamp(u, -lim, lim)
        self.e_prev = e
        self.order = self.u

    def _brake_accel(self, amax: float) -> float:
        """The brake planned with a_max at the speed the ship will have when it has braked
        (planned._brake_accel): while the speed falls (its trend vf2 - vf beyond TREND_DB), extrapolated
        |rr| / a_max ahead; never below the slowest working point's a_max."""
        d = min(self.vf2 - self.vf - planned.TREND_DB / 2**planned.VF_Q / 100.0,
                planned.TREND_MAX / 2**planned.VF_Q / 100.0)
        if d <= 0.0 or amax <= 0.0:
            return amax
        tb = min(abs(self.rr) / amax, planned.BRAKE_TICKS_MAX * self.ts)  # s
        ub = max(0.0, self.vf - d - d * tb * self.vfa / self.ts)
        lo = min(amax, self._coef0_am() * self.rudder_limit)
        return min(amax, max(lo, self._at_speed(ub)[1] * self.rudder_limit))

    def _coef0_am(self) -> float:
        g = self.d.planned[0]
        return ACCEL_FRACTION * g.K / g.T

    def _at_speed(self, speed: float | None = None) -> tuple[float, float]:
        """The reference's limits at the measured speed (planned.speed_segment, at_speed): r_max and a_max per
        rad of rudder limit, linear in the speed between the working points."""
        pts = self.d.planned
        speeds = [p.speed for p in self.d.bank.points]

        def coef(i: int) -> tuple[float, float]:
            g = pts[i]
            return RATE_FRACTION * g.K, ACCEL_FRACTION * g.K / g.T

        if self.stw_age > self.cfg.stw_timeout or len(pts) < 2:
            return coef(self.point)
        u = self.vf if speed is None else speed
        if u <= speeds[0]:
            return coef(0)
        lo = 0
        while lo < len(pts) - 2 and u > speeds[lo + 1]:
            lo += 1
        if u >= speeds[lo + 1]:
            return coef(lo + 1)
        w = (u - speeds[lo]) / (speeds[lo + 1] - speeds[lo])
        a, b = coef(lo), coef(lo + 1)
        return a[0] + w * (b[0] - a[0]), a[1] + w * (b[1] - a[1])

    def _planned(self) -> None:
        """The planned law in floats (firmware/core/planned.py)."""
        cfg, ts = self.cfg, self.ts
        g = self.d.planned[self.point]
        lim = self.rudder_limit
        if not self.heading_ok or self.frozen:  # the reference stops with the ship
            self.rem = _clamp(self.rem + _wrap(self.pr - self.heading), -TWO_PI, TWO_PI)
            self.pr, self.rr = self.heading, 0.0
        rm = self.rot_in if self.rot_age <= cfg.heading_timeout else self.hr
        target = 0.0
        if not self.heading_ok:
            self.frozen = True
            self.fb = 0.0
            self.rd = 0.0
        else:
            rs = self._turn_rate()
            if self.frozen:  # recovery: from the measured heading and rate of turn
                self.rr = _clamp(rm, -rs, rs)
                self.frozen = False
            hold = (self.u >= lim and self.rr > 0) or (self.u <= -lim and self.rr < 0)
            if self.stw_age > cfg.stw_timeout:  # the speed low-passed (planned.speed_filter)
                self.vf = self.vf2 = self.stw
            else:
                self.vf += self.vfa * (self.stw - self.vf)
                self.vf2 += self.vfa * (self.vf - self.vf2)
            c_rm, c_am = self._at_speed()
            rmax = min(rs, c_rm * lim)
            amax = min(c_am * lim, self.acap[self.point])  # the gear reaches the braking rudder in time
            rem, rr = self.rem, self.rr
            vb = math.sqrt(2.0 * self._brake_accel(amax) * abs(rem))
            cruise = vb >= rmax
            v = min(rmax, vb)
            if rem < 0:
                v = -v
            if hold and ((rem > 0 and rm < v) or (rem < 0 and rm > v)):
                v = rm  # the reference waits for a ship that cannot follow
                cruise = False
            gap = v - rr
            if cruise and v * rr > 0 and abs(gap) <= amax * ts * 2 ** planned.CRUISE_SHIFT:
                dv = gap / 2 ** planned.CRUISE_SHIFT  # cruising near r_max: the gap closed smoothly
            else:
                a = amax * ts * (2 ** planned.HOLD_SHIFT if hold else 1)  # waiting: down to the ship's faster
                dv = _clamp(gap, -a, a)
            if hold and ((dv > 0 and rr >= 0) or (dv < 0 and rr <= 0)):
                dv = 0.0
            nr = rr + dv
            step = nr * ts
            if (rem > 0 and step >= rem) or (rem < 0 and step <= rem) or (rem == 0 and abs(nr) <= amax * ts):
                self.pr, self.rem, nr = (self.pr + rem) % TWO_PI, 0.0, 0.0
            else:
                self.pr, self.rem = (self.pr + step) % TWO_PI, rem - step
            acc = 0.0 if hold else (nr - rr) / ts  # waiting: no acceleration feedforward
            self.rr = nr
            turning = self.rem != 0 or self.rr != 0
            e = _wrap(self.pr - self.heading)
            if 0 < cfg.weather < cio.WEATHER_AUTO:
                db = cfg.weather * cio.WEATHER_STEP * WIRE_RAD
                e = e - _clamp(e, -db, db)
            w = helm = 0.0
            if cfg.weather >= cio.WEATHER_AUTO:  # the detector and the helm observer: automatic setting only
                w = self._sea_weight(rm, turning, e)
                helm = self._helm(g.K, g.T, rm)
            ff = (g.T * acc + self.rr) / g.K
            self.rd += self.rda * (self.rr - rm - self.rd)  # the damping's rate error low-passed
            raw = g.kp * e + g.kd * self.rd
            if w > 0.0:  # the sea law's feedback, blended in by the sea weight
                gs = self.d.sea[self.point]
                raw += w * (gs.kp * e + gs.kd * (self.rr - rm) - raw)
            self.fb += self.wf * (raw - self.fb)
            # the sea law's wave filter: a low-pass with a notch in the wave band (core change 14; automatic
            # setting only)
            fb = self.fb
            if cfg.weather >= cio.WEATHER_AUTO:
                self.fb2 += self.nf * self.fb3
                hp = self.fb - self.fb2 - self.nq * self.fb3
                self.fb3 += self.nf * hp
                fb = self.fb + w * (self.fb2 + self.ng * hp - self.fb)
            hc, hs = math.cos(self.heading), math.sin(self.heading)
            self.integ = _clamp(self.wn * hc + self.we * hs, -lim, lim)  # the helm follows the heading
            pre = ff + fb + self.integ
            if not turning:
                inc = g.ki * ts * e
                if not ((pre >= lim and inc > 0) or (pre <= -lim and inc < 0)):
                    self.wn = _clamp(self.wn + inc * hc, -lim, lim)
                    self.we = _clamp(self.we + inc * hs, -lim, lim)
                    self.integ = _clamp(self.wn * hc + self.we * hs, -lim, lim)
                if w > 0.0:  # the weather helm pulled towards the helm observer's (at this heading)
                    inc = _clamp(w * (helm - self.integ) / 128.0, -lim, lim)  # planned.PULL_SHIFT 15
                    self.wn = _clamp(self.wn + inc * hc, -lim, lim)
                    self.we = _clamp(self.we + inc * hs, -lim, lim)
                    self.integ = _clamp(self.wn * hc + self.we * hs, -lim, lim)
            target = ff + fb + self.integ
            self.exceeded = abs(target) > lim
            target = _clamp(target, -lim, lim)
        du = target - self.u
        if abs(du) >= self.order_db or target in (0.0, lim, -lim):
            self.u += _clamp(du, -self.order_rate, self.order_rate)
        self.u = _clamp(self.u, -lim, lim)
        self.order = self.u

    def _sea_weight(self, rm: float, turning: bool, e: float) -> float:
        """Automatic weather (planned._sea_weight): the sea weight 0..1 from the yaw activity (rad/s)."""
        self.sr += self.sf * (self.rr - rm - self.sr)
        self.sr2 += self.sw * (self.sr - self.sr2)
        if not turning:
            if self.mode == cio.MODE_TURN:  # the turn has just ended: the calm law brings it home
                self.wdb = -math.radians(SEA_ACT0_DEG_S) * SEA_HOLD
            self.wdb += (abs(self.sr - self.sr2) - self.wdb) / 1024.0
        self.se += self.sw * (e - self.se)
        a0, a1 = math.radians(SEA_ACT0_DEG_S), math.radians(SEA_ACT1_DEG_S)
        e1, e2 = math.radians(SEA_ERR1_DEG), math.radians(SEA_ERR2_DEG)
        w = _clamp((self.wdb - a0) / (a1 - a0), 0.0, 1.0)
        return w * _clamp((e2 - abs(self.se)) / (e2 - e1), 0.0, 1.0)

    def _helm(self, K: float, T: float, rm: float) -> float:
        """The helm observer (planned._helm): u - (T dr/dt + r)/K through two filters of HELM_TAU_S."""
        a = self.qf
        self.qr1 += a * (rm - self.qr1)
        self.qr2 += a * (self.qr1 - self.qr2)
        self.qu1 += a * (self.u - self.qu1)
        self.qu2 += a * (self.qu1 - self.qu2)
        return self.qu2 - (self.qr2 + T / HELM_TAU_S * (self.qr1 - self.qr2)) / K

    # ---- supervision ---------------------------------------------------------------------------------------
    def _turning(self) -> bool:
        if self.rot_age <= self.cfg.heading_timeout and abs(self.rot_in) > cio.FREEZE_ROT * ROT_RAD_S:
            return True
        return self.rudder_age <= self.cfg.rudder_timeout and abs(self.rudder) > cio.FREEZE_RUDDER * WIRE_RAD

    def _steering_failed(self) -> bool:
        cfg = self.cfg
        if self.rudder_age > cfg.rudder_timeout:
            return True
        order, fb, m, rate = self.order, self.rudder, self.steer_model, self.steer_rate
        d = order - m
        if d > rate:
            m += rate
        elif d < -rate:
            m -= rate
        else:
            m = order
        lag_fb = abs(order - fb)
        lag_m = abs(order - m)
        if lag_fb < lag_m:
            m, lag_m = fb, lag_fb
        self.steer_model = m
        self.steer_ticks = self.steer_ticks + 1 if lag_fb > lag_m + self.steer_tol else 0
        return self.steer_ticks > cfg.steer_delay

    # ---- one tick ------------------------------------------------------------------------------------------
    def step_si(self, heading: float | None, stw: float | None, rudder: float | None,
                rot: float | None = None, cmd: int = 0, arg: int = 0, overrun: bool = False,
                xte: float | None = None,
                nav: tuple[float, float, float, float | None, int] | None = None) -> None:
        """One tick: each sample (rad, m/s, rad, rad/s) or None when no fresh one arrived; the plotter's
        cross-track error (m, positive right of the track) and navigation data (track bearing, bearing and
        distance to the destination, the next leg's bearing or None, the arrival bits)."""
        cfg = self.cfg
        self.refused = False
        self.dirty = False
        self.ticks += 1
        moved = False
        if heading is not None:
            h = heading % TWO_PI
            moved = h != self.heading
            if self.heading_age <= 1:  # the planned law's fallback rate of turn
                self.hr += (_wrap(h - self.heading) / self.ts - self.hr) / 8.0
            self.heading, self.heading_age = h, 0
        elif self.heading_age < cio.AGE_MAX:
            self.heading_age += 1
        if rot is not None:
            self.rot_in, self.rot_age = rot, 0
        elif self.rot_age < cio.AGE_MAX:
            self.rot_age += 1
        if stw is not None:
            self.stw, self.stw_age = stw, 0
        elif self.stw_age < cio.AGE_MAX:
            self.stw_age += 1
        if rudder is not None:
            self.rudder, self.rudder_age = rudder, 0
        elif self.rudder_age < cio.AGE_MAX:
            self.rudder_age += 1
        if xte is not None:
            self.xte, self.xte_age = _clamp(xte, -ctk.NAV_XMAX / 100.0, ctk.NAV_XMAX / 100.0), 0
        elif self.xte_age < cio.AGE_MAX:
            self.xte_age += 1
        if nav is not None:
            btk = nav[0] % TWO_PI
            if (self.nav_age < min(cfg.nav_timeout, ctk.NCA_AGE_MAX) and self.ntr == ctk.NTR_TRACK
                    and self.stw > 0.0 and abs(_wrap(btk - self.btk)) < 0.5 * WIRE_RAD):
                # track._along_current: the ground speed towards the destination less the water speed
                ds = self.dwp - _clamp(nav[2], 0.0, ctk.NAV_XMAX / 100.0)  # towards the destination
                ds = _clamp(ds, -ctk.NCA_DS_MAX / 100.0, ctk.NCA_DS_MAX / 100.0)
                v = ds / ((self.nav_age + 1) * self.ts) - self.stw * math.cos(self.heading - nav[1])
                lim = ctk.NCA_MAX / 100.0 / (1 << ctk.NCA_Q)
                if abs(v) <= lim:  # else a jump, not a current
                    self.nca += (v - self.nca) / (1 << ctk.NCA_SHIFT)
            self.btk, self.bwp = btk, nav[1] % TWO_PI
            self.dwp = _clamp(nav[2], 0.0, ctk.NAV_XMAX / 100.0)
            self.nxv = nav[3] is not None
            self.bnx = (nav[3] or 0.0) % TWO_PI
            self.narr = nav[4] & (cio.NAV_ARRIVAL | cio.NAV_PERPENDICULAR)
            self.nav_age = 0
        elif self.nav_age < cio.AGE_MAX:
            self.nav_age += 1
        if moved:
            self.freeze_ticks = 0
        elif self.freeze_ticks < cfg.freeze_window:
            if self.heading_age <= cfg.heading_timeout and self._turning():
                self.freeze_ticks += 1
            else:
                self.freeze_ticks = 0
        frozen_hdg = self.freeze_ticks >= cfg.freeze_window
        self.heading_ok = self.heading_age <= cfg.heading_timeout and not frozen_hdg

        if cmd != 0:
            self._command(cmd, arg)
        switched = self._schedule()

        active = 0
        self.exceeded = False
        self.e = 0.0
        self.sp = self.pf
        if self.mode == cio.MODE_STANDBY:
            if self.heading_ok:  # the setpoint output stays the previous prefilter state (as the core's)
                self.hts = self.ramp = self.pf = self.pr = self.heading
            self.integ = self.ed = self.e_prev = self.u = self.order = 0.0
            self.frozen = False
            self.offh_ticks = self.steer_ticks = 0
            self.steer_model = self.rudder
        elif self.mode == cio.MODE_OVERRIDE:
            self.integ = self.ed = 0.0
            self.offh_ticks = 0
        elif self.mode == cio.MODE_TRIAL:
            self._trial()
            self.sp = self.thdg
            self.offh_ticks = 0
            if not self.heading_ok:
                active |= cio.ALARM_HEADING_LOST
                if frozen_hdg:
                    active |= cio.ALARM_HEADING_FROZEN
        elif cfg.law == cio.LAW_PLANNED:
            if self.mode == cio.MODE_NAV:
                active |= self._nav()
            self._planned()
            self.sp = self.pr
            if self.heading_ok:
                self.e = _wrap(self.sp - self.heading)
            else:
                active |= cio.ALARM_HEADING_LOST
                if frozen_hdg:
                    active |= cio.ALARM_HEADING_FROZEN
            if self.mode != cio.MODE_NAV:
                self.mode = cio.MODE_TURN if (self.rem != 0 or self.rr != 0) else cio.MODE_AUTO
        else:
            self._setpoint_path()
            dp = self.d.discrete[self.point]
            self.sp = (self.pf + dp.pz * _wrap(self.ramp - self.pf)) % TWO_PI
            if self.heading_ok:
                e = _wrap(self.sp - self.heading)
                if self.frozen:
                    self.e_prev, self.ed, self.frozen = e, 0.0, False
                self._pid(e, switched)
                self.e = e
            else:  # heading lost (or frozen): integrator frozen, rudder to midships
                self.frozen = True
                self.u = self.order = 0.0
                active |= cio.ALARM_HEADING_LOST
                if frozen_hdg:
                    active |= cio.ALARM_HEADING_FROZEN
            self.mode = cio.MODE_TURN if self.ramp != self.hts else cio.MODE_AUTO

        self.offh = False
        if self.nev & ctk.NEV_END:
            active |= cio.ALARM_END_OF_TRACK
        if self.nev & ctk.NEV_LOST:
            active |= cio.ALARM_POSITION_LOST
        if self.mode in (cio.MODE_AUTO, cio.MODE_TURN, cio.MODE_NAV):
            # the core's rule: the heading error as reported (whole wire units) above the limit (wire units)
            if self.heading_ok and math.floor(abs(self.e) / WIRE_RAD + 0.5) > self.off_heading_limit_w:
                self.offh = True
                self.offh_ticks += 1
            else:
                self.offh_ticks = 0
            if self.offh_ticks > self.offh_delay_ticks:
                active |= cio.ALARM_OFF_HEADING
            if self.stw_age > cfg.stw_timeout:
                active |= cio.ALARM_SPEED_LOST
        if self.mode != cio.MODE_STANDBY and self._steering_failed():
            active |= cio.ALARM_STEERING_FAILURE
        if overrun:
            active |= cio.ALARM_TASK_OVERRUN
        self.unacked |= active & ~self.active
        self.active = active

    def tick(self, heading: float, stw: float, rudder: float, cmd: int = 0, arg: int = 0,
             rot: float | None = None) -> float | None:
        """Every sample fresh (the rate of turn when given): the rudder order in rad, or None in STANDBY."""
        self.step_si(heading, stw, rudder, rot, cmd, arg)
        if self.mode == cio.MODE_STANDBY:
            return None
        return self.order

    @property
    def alarms(self) -> int:
        return self.active | self.unacked

    @property
    def setpoint(self) -> float:
        return self.sp

    @property
    def controller(self) -> int:
        return self.point
