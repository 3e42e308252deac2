"""The core's records: inputs, outputs, configuration and state; all fixed-size records of ints.

Mirrored field for field by the C port (``firmware/c/ap_core.h``). Units (wire units, NMEA 2000):

* heading, heading to steer, setpoint: uint16, 0.0001 rad, 0..62831 (one turn = ``HEADING_FULL`` = 62832)
* rudder (order, feedback, limit): int16, 0.0001 rad, positive = starboard
* rate of turn: int32, 3.125e-8 rad/s, positive = turning to starboard
* speed through water: uint16, 0.01 m/s

Internally the core works in *fine* units: heading and rudder angles in 0.0001 rad / 2**FINE_SHIFT
(int32), the integrator in fine / 2**ISHIFT (int64). See docs/firmware.md for the full Q-format table.
"""

from __future__ import annotations

# --- sizes and scalings ----------------------------------------------------------------------------------
MAX_POINTS = 6  # working points (controllers) per bank; tables are padded with zeros
FINE_SHIFT = 12  # fine unit = 0.0001 rad / 4096 (about 2.4e-8 rad)
ISHIFT = 16  # integrator state = fine / 65536 (int64)
HEADING_FULL = 62832  # wire units per turn (2*pi / 0.0001 = 62831.85, rounded up)
HEADING_HALF = 31416
FULL_FINE = HEADING_FULL << FINE_SHIFT  # 257 359 872, fits int32
HALF_FINE = HEADING_HALF << FINE_SHIFT
AGE_MAX = 65535  # ages saturate here (ticks)
COUNT_MAX = 2147483647
RQ = 8  # planned law: reference rate in fine / 2**RQ per tick, its acceleration in fine / 2**RQ per tick^2
SPEED_W_SHIFT = 12  # planned law: speed interpolation weight, Q12 (0..4096 between two working points)
REM_MAX = FULL_FINE  # planned law: at most one full turn still to go (repeated relative changes are capped)

# --- control laws (Config.law) ---------------------------------------------------------------------------
LAW_PAPER = 0  # the paper's PID on the heading error (setpoint ramp + prefilter when two_dof = 1)
LAW_PLANNED = 1  # the planned turn: reference model, Nomoto feedforward, rate damping, wave filter (default)
WEATHER_AUTO = 8  # Config.weather: 0 off, 1..7 manual yaw deadband (level * WEATHER_STEP), 8 automatic
WEATHER_STEP = 44  # 0.0001 rad (0.25 deg) of yaw deadband per manual level
WEATHER_AUTO_MAX = 349  # 0.0001 rad (2 deg): the automatic deadband's ceiling

# --- operator commands (Inputs.cmd); cmd_arg in wire units -----------------------------------------------
CMD_NONE = 0
CMD_ENGAGE = 1  # STANDBY/OVERRIDE -> AUTO; the actual heading becomes the heading to steer (arg unused)
CMD_STANDBY = 2  # -> STANDBY (no rudder orders)
CMD_SET_HEADING = 3  # arg: heading to steer, 0.0001 rad (0..62831); AUTO/TURN only
CMD_CHANGE_HEADING = 4  # arg: signed change, 0.0001 rad, positive = to starboard; AUTO/TURN only
CMD_SET_RUDDER_LIMIT = 5  # arg: 0.0001 rad, clamped to [RUDDER_LIMIT_MIN, cfg.rudder_max]
CMD_SET_OFF_HEADING_LIMIT = 6  # arg: 0.0001 rad, clamped to [OFF_HEADING_MIN, HEADING_HALF]
CMD_OVERRIDE_RUDDER = 7  # arg: rudder order, 0.0001 rad; enters OVERRIDE (manual passthrough)
CMD_ACK = 8  # acknowledge all alarms (latched bits of alarms no longer active are cleared)
CMD_SET_ROT = 9  # arg: preset rate of turn, 3.125e-8 rad/s (magnitude used)
CMD_SET_OFF_HEADING_DELAY = 10  # arg: delay in 0.1 s
CMD_TRIAL = 11  # arg: PRBS amplitude, 0.0001 rad (0 = default); AUTO only: the sea trial (trial.py)
CMD_SET_HEADING_STBD = 12  # arg: heading to steer (0..62831), reached turning to starboard (planned law)
CMD_SET_HEADING_PORT = 13  # arg: heading to steer (0..62831), reached turning to port (planned law)
CMD_SET_RADIUS = 14  # arg: preset radius of turn, m (magnitude used), clamped to [RADIUS_MIN, RADIUS_MAX]
CMD_SET_TURN_MODE = 15  # arg: TURN_RATE (turns at the preset rate of turn) or TURN_RADIUS (at U / radius)
CMD_NAV = 16  # NAV mode (track control, track.py): from AUTO/TURN, or engaging first; the planned law only
CMD_SET_XTE_LIMIT = 17  # arg: cross-track error limit, m, clamped to [XTE_LIMIT_MIN, XTE_LIMIT_MAX]
CMD_SET_LOOKAHEAD = 18  # arg: NAV lookahead, m (0: automatic, the working point's), at most LOOKAHEAD_MAX
CMD_COUNT = 19

RUDDER_LIMIT_MIN = 175  # 1 degree
OFF_HEADING_MIN = 175

# --- turn mode (Config.turn_mode, CMD_SET_TURN_MODE): what sets the planned turn's rate ------------------
TURN_RATE = 0  # the preset rate of turn (CMD_SET_ROT)
TURN_RADIUS = 1  # the preset radius: rate = speed through water / radius (CMD_SET_RADIUS)
RADIUS_MIN = 50  # m
RADIUS_MAX = 30000  # m (16.2 NM)
RAD_SHIFT = 4  # State.rad_k: reference rate per 0.01 m/s of speed, Q(RQ) fine per tick / 2**RAD_SHIFT

# --- modes (Outputs.mode) --------------------------------------------------------------------------------
MODE_STANDBY = 0
MODE_AUTO = 1  # heading hold
MODE_TURN = 2  # course change at the preset rate of turn (returns to AUTO when the ramp reaches the target)
MODE_OVERRIDE = 3  # manual rudder order passthrough
MODE_TRIAL = 4  # sea trial: the autopilot applies the trial's rudder pattern, then STANDBY (trial.py)
MODE_NAV = 5  # track control: the heading to steer from the plotter's track (track.py), turns on the radius

# --- alarm bits (Outputs.alarms, Outputs.alarms_unacked) -------------------------------------------------
ALARM_OFF_HEADING = 1 << 0
ALARM_HEADING_LOST = 1 << 1
ALARM_SPEED_LOST = 1 << 2  # a warning: the current controller is kept
ALARM_STEERING_FAILURE = 1 << 3
ALARM_TASK_OVERRUN = 1 << 4
ALARM_SETTINGS_CORRUPT = 1 << 5  # raised at boot by the settings store (passed to reset())
ALARM_HEADING_FROZEN = 1 << 6  # fresh headings bit-identical for cfg.freeze_window ticks while turning
ALARM_XTE = 1 << 7  # NAV: |cross-track error| above the operator's limit
ALARM_COURSE_DIFF = 1 << 8  # NAV: heading and the track's bearing differ by more than cfg.ncdl
ALARM_END_OF_TRACK = 1 << 9  # NAV ended at the last waypoint (AUTO on the last track); until acknowledged
ALARM_POSITION_LOST = 1 << 10  # NAV ended: no fresh track inputs (AUTO, the heading held); until acknowledged
ALARM_LOW_SPEED = 1 << 11  # NAV: speed through water below cfg.numin
ALARM_COURSE_CHANGE = 1 << 12  # NAV: the early course-change warning, one minute before the wheel-over point
ALARM_WHEEL_OVER = 1 << 13  # NAV: at the wheel-over point, while the turn onto the next leg lasts
ALARM_COUNT = 14

# --- track control (NAV mode, track.py) ------------------------------------------------------------------
NAV_ARRIVAL = 1  # Inputs.arrival: the arrival circle entered (129284)
NAV_PERPENDICULAR = 2  # Inputs.arrival: the perpendicular through the waypoint passed (129284)
XTE_LIMIT_MIN = 10  # m
XTE_LIMIT_MAX = 10000  # m
LOOKAHEAD_MAX = 10000  # m

# --- frozen heading plausibility: "the ship must be turning" (docs/firmware.md) ---------------------------
FREEZE_ROT = 27925  # |rate of turn| above this, 3.125e-8 rad/s (0.05 deg/s)
FREEZE_RUDDER = 873  # or |rudder feedback| above this, 0.0001 rad (5 deg)

# --- status bits (Outputs.status) ------------------------------------------------------------------------
STATUS_HEADING_VALID = 1 << 0
STATUS_SPEED_VALID = 1 << 1
STATUS_RUDDER_VALID = 1 << 2
STATUS_INTEGRATOR_FROZEN = 1 << 3
STATUS_ENGAGE_REFUSED = 1 << 4  # ENGAGE this tick without a valid heading
STATUS_TURNING = 1 << 5
STATUS_TWO_DOF = 1 << 6


class Inputs:
    """One tick's inputs. ``*_fresh`` = 1 when the HAL got a new valid sample since the previous tick."""

    __slots__ = (
        "heading", "heading_fresh", "rot", "rot_fresh", "stw", "stw_fresh",
        "rudder", "rudder_fresh", "cmd", "cmd_arg", "overrun",
        "xte", "xte_fresh", "btk", "bwp", "dwp", "bnx", "bnx_ok", "arrival", "nav_fresh",
    )

    def __init__(self) -> None:
        self.heading = 0  # uint16, 0.0001 rad
        self.heading_fresh = 0
        self.rot = 0  # int32, 3.125e-8 rad/s
        self.rot_fresh = 0
        self.stw = 0  # uint16, 0.01 m/s
        self.stw_fresh = 0
        self.rudder = 0  # int16, 0.0001 rad (feedback)
        self.rudder_fresh = 0
        self.cmd = CMD_NONE
        self.cmd_arg = 0  # int32
        self.overrun = 0  # 1: the previous tick overran its period (HAL)
        # the chart plotter's track (NAV mode): 129283 / 129284 (or APB, XTE, RMB) in their wire units
        self.xte = 0  # int32, cross-track error, 0.01 m, positive = right of the track (steer to port)
        self.xte_fresh = 0
        self.btk = 0  # uint16, bearing origin -> destination (the track), 0.0001 rad true
        self.bwp = 0  # uint16, bearing position -> destination, 0.0001 rad true
        self.dwp = 0  # int32, distance to the destination, 0.01 m
        self.bnx = 0  # uint16, the next leg's bearing (destination -> the waypoint after), 0.0001 rad true
        self.bnx_ok = 0  # 1: bnx is known (the route)
        self.arrival = 0  # NAV_ARRIVAL | NAV_PERPENDICULAR bits (129284)
        self.nav_fresh = 0  # 1: btk, bwp, dwp, bnx, bnx_ok, arrival are a new sample


class Outputs:
    """One tick's outputs. ``rudder_order_valid = 0`` (STANDBY): the HAL sends no rudder order."""

    __slots__ = (
        "rudder_order", "rudder_order_valid", "mode", "controller", "heading_to_steer", "setpoint",
        "alarms", "alarms_unacked", "rudder_limit", "rudder_limit_exceeded", "off_heading_limit",
        "off_heading_exceeded", "switches", "settings_dirty", "status", "off_heading_delay", "rot_preset",
        "heading_error", "turn_mode", "radius",
        "xte_limit", "lookahead",
    )

    def __init__(self) -> None:
        self.rudder_order = 0  # int16, 0.0001 rad
        self.rudder_order_valid = 0
        self.mode = MODE_STANDBY
        self.controller = 0  # active working point, 0..n_points-1
        self.heading_to_steer = 0  # uint16, preset heading
        self.setpoint = 0  # uint16, the reference the feedback loop follows (after the setpoint path)
        self.alarms = 0  # bits: the condition is active now (whether acknowledged or not)
        self.alarms_unacked = 0  # bits: raised and not yet acknowledged (active or rectified)
        self.rudder_limit = 0  # int16, 0.0001 rad
        self.rudder_limit_exceeded = 0  # 1: the controller asked for more than the limit (order clamped)
        self.off_heading_limit = 0  # 0.0001 rad
        self.off_heading_exceeded = 0  # 1: |setpoint - heading| above the limit now (before the delay)
        self.switches = 0  # controller switch events since boot
        self.settings_dirty = 0  # 1 on a tick where a persistent setting changed (the node saves)
        self.status = 0  # STATUS_* bits
        self.off_heading_delay = 0  # 0.1 s
        self.rot_preset = 0  # 3.125e-8 rad/s
        self.heading_error = 0  # int32, setpoint - heading, 0.0001 rad (wrapped)
        self.turn_mode = TURN_RATE  # TURN_RATE / TURN_RADIUS (persistent setting)
        self.radius = 0  # preset radius of turn, m (persistent setting)
        self.xte_limit = 0  # NAV: cross-track error limit, m (persistent setting)
        self.lookahead = 0  # NAV: the operator's lookahead, m, 0 = automatic (persistent setting)


class Config:
    """Constant configuration: the generated tables of the active bank plus the boot settings.

    Built by ``firmware.design.config.build_config`` (design side, floats allowed there); ``const`` in C.
    Each coefficient is a mantissa ``*_m`` (int32) and a right shift ``*_s`` (value = m / 2**s), one per
    working point, padded to MAX_POINTS.
    """

    __slots__ = (
        "ts_ms", "n_points", "default_point", "thr", "hyst", "dwell_ticks",
        "kp_m", "kp_s", "ki_m", "ki_s", "kd_m", "kd_s", "da_m", "da_s", "db_m", "db_s",
        "pf_m", "pf_s", "pz_m", "pz_s", "cap_m", "cap_s",
        "rudder_max", "rudder_limit", "off_heading_limit", "off_heading_delay", "bumpless", "rot_preset",
        "two_dof",
        "freeze_window", "heading_timeout", "stw_timeout", "rudder_timeout",
        "steer_rate", "steer_tol", "steer_delay",
        "law", "weather", "order_rate", "order_db", "wf_m", "wf_s", "rq_m", "rq_s",
        "rm_m", "rm_s", "am_m", "am_s", "fr_m", "fr_s", "fa_m", "fa_s", "gp_m", "gp_s", "gd_m", "gd_s",
        "gi_m", "gi_s",
        "us", "ui_m", "ui_s",
        "turn_mode", "radius",
        "sp_m", "sp_s", "sd_m", "sd_s", "qt_m", "qt_s", "qf_m", "qf_s", "sf_m", "sf_s", "sw_m", "sw_s",
        "sa0", "sag_m", "sag_s", "se2", "seg_m", "seg_s",
        "swh",
        "nl0", "nlt", "nld", "ni_m", "ni_s", "nbmax", "nav_timeout", "xte_limit", "lookahead", "ncdl",
        "numin",
        "vf_m", "vf_s",
        "rd_m", "rd_s",
        "ac",
        "nf", "nq", "ng",
    )

    def __init__(self) -> None:
        z: tuple[int, ...] = (0, 0, 0, 0, 0, 0)
        self.ts_ms = 100  # task period, ms
        self.n_points = 1
        self.default_point = 0  # controller used before the first valid speed
        self.thr = z  # stw thresholds, 0.01 m/s: point i chosen for stw <= thr[i] (i < n_points-1)
        self.hyst = 0  # hysteresis on each threshold, 0.01 m/s
        self.dwell_ticks = 0  # a new controller must be indicated this many ticks before the switch
        self.kp_m = z  # Kp (dimensionless)
        self.kp_s = z
        self.ki_m = z  # Ki*Ts/2 (trapezoidal integrator), per tick
        self.ki_s = z
        self.kd_m = z  # Kd, s
        self.kd_s = z
        self.da_m = z  # derivative filter pole a = (2g - Ts)/(2g + Ts)
        self.da_s = z
        self.db_m = z  # derivative filter gain b = 2/(2g + Ts), 1/s
        self.db_s = z
        self.pf_m = z  # prefilter 1/(1 + 3*beta*s): alpha = 1 - exp(-Ts/(3 beta))
        self.pf_s = z
        self.pz_m = z  # prefilter zero: setpoint = pf + c (ramp - pf); c = 1/3: (1 + beta s)/(1 + 3 beta s)
        self.pz_s = z
        self.cap_m = z  # turning capability: fine units per tick per 0.0001 rad of rudder limit
        self.cap_s = z
        self.rudder_max = 6109  # gear's mechanical limit, 0.0001 rad (35 deg)
        self.rudder_limit = 3491  # boot rudder limit, 0.0001 rad (20 deg)
        self.off_heading_limit = 1745  # 0.0001 rad (10 deg)
        self.off_heading_delay = 100  # 0.1 s (10 s)
        self.bumpless = 1  # 1: a controller switch re-seeds the integrator; 0: the paper's plain switching
        self.rot_preset = 167552  # 3.125e-8 rad/s (0.3 deg/s)
        self.two_dof = 1  # 1: setpoint path (preset rate of turn + prefilter); 0: the paper's 1-DOF
        self.freeze_window = 50  # ticks (<= 255) of unmoved fresh headings while turning: "heading frozen"
        self.heading_timeout = 10  # ticks without a fresh heading before "heading lost"
        self.stw_timeout = 50  # ticks without a fresh speed before "speed log lost"
        self.rudder_timeout = 20  # ticks without a fresh rudder feedback before "steering failure"
        self.steer_rate = 0  # slowest acceptable gear rate, fine units per tick
        self.steer_tol = 349  # 0.0001 rad (2 deg): feedback may lag the slow-gear model by this much
        self.steer_delay = 30  # ticks the lag must persist before "steering failure"
        # the planned law (law = LAW_PLANNED; docs/firmware.md "The planned law"); rates Q(RQ) fine per tick
        self.law = LAW_PLANNED
        self.weather = 0  # yaw deadband: 0 off, 1..7 manual levels (WEATHER_STEP each), WEATHER_AUTO
        self.order_rate = 0  # the gear's rate: the rudder order moves at most this much, fine per tick
        self.order_db = 0  # the order changes only when the law asks for this much more, fine (no dither)
        self.wf_m = 0  # wave filter on the feedback path: alpha = 1 - exp(-Ts / tau_w)
        self.wf_s = 0
        self.rq_m = 0  # rate of turn (3.125e-8 rad/s) -> reference rate units (Q(RQ) fine per tick)
        self.rq_s = 0
        self.rm_m = z  # r_max per 0.0001 rad of rudder limit: c * K * limit (Q(RQ) fine per tick)
        self.rm_s = z
        self.am_m = z  # a_max per 0.0001 rad of rudder limit (Q(RQ) fine per tick^2)
        self.am_s = z
        self.fr_m = z  # feedforward 1/K: fine rudder per Q(RQ) fine per tick of reference rate
        self.fr_s = z
        self.fa_m = z  # feedforward T/K: fine rudder per Q(RQ) fine per tick^2 of reference acceleration
        self.fa_s = z
        self.gp_m = z  # Kp on the reference's heading error (fine rudder per fine heading)
        self.gp_s = z
        self.gd_m = z  # damping: fine rudder per Q(RQ) fine per tick of rate error (r_r - r measured)
        self.gd_s = z
        self.gi_m = z  # weather helm integrator: Ki * Ts per tick
        self.gi_s = z
        # the planned law's speed following: the feedforward and the reference's limits interpolated in the
        # measured speed between the working points (no step at a controller switch)
        self.us = z  # the working points' speeds, 0.01 m/s (increasing)
        self.ui_m = z  # segment i (points i, i+1): 2**SPEED_W_SHIFT / (us[i+1] - us[i]) per 0.01 m/s
        self.ui_s = z
        # turns by radius (issue 12): the boot turn mode and preset radius (settings)
        self.turn_mode = TURN_RATE
        self.radius = 1852  # m (1 NM)
        # the sea law (weather = WEATHER_AUTO; docs/firmware.md "Heading keeping in a seaway")
        self.sp_m = z  # Kp of the sea design (fine rudder per fine heading)
        self.sp_s = z
        self.sd_m = z  # damping of the sea design (as gd)
        self.sd_s = z
        self.qt_m = z  # the helm observer: T / tau_q of the point's Nomoto model
        self.qt_s = z
        self.qf_m = 0  # the helm observer's two filters: alpha = 1 - exp(-Ts / tau_q)
        self.qf_s = 0
        self.sf_m = 0  # the yaw-activity detector's rate filter: alpha = 1 - exp(-Ts / tau_s)
        self.sf_s = 0
        self.sw_m = 0  # the sea law's second wave filter stage (and the error's): 1 - exp(-Ts / tau_sw)
        self.sw_s = 0
        self.sa0 = 0  # yaw activity (Q(RQ) fine per tick) up to which the law is the calm one
        self.sag_m = 0  # activity above sa0 -> sea weight 0..256
        self.sag_s = 0
        self.se2 = 0  # the low-frequency heading error (fine) at which the calm law is back in full
        self.seg_m = 0  # (se2 - |error|) -> 0..256 between se1 and se2
        self.seg_s = 0
        self.swh = 0  # the yaw activity the sea law restarts at after engage and a turn (hold-off; < sa0)
        # track control (NAV mode, track.py; docs/firmware.md "Track control")
        self.nl0 = z  # lookahead: the ship-length part, m, per point
        self.nlt = z  # lookahead: the speed part, s (<= 255), per point: D = nl0 + U nlt
        self.nld = z  # the wheel-over point's lead, s, per point (the turn's build-up)
        self.ni_m = z  # the cross-track integral: fine heading per tick per 0.01 m of error
        self.ni_s = z
        self.nbmax = 0  # the cross-track integral's bound, fine
        self.nav_timeout = 50  # ticks without a fresh cross-track error or navigation data: position lost
        self.xte_limit = 50  # m: the boot cross-track error limit (settings)
        self.lookahead = 0  # m: the boot lookahead (settings; 0 = automatic)
        self.ncdl = 3491  # 0.0001 rad (20 deg): the course difference alarm's limit
        self.numin = 200  # 0.01 m/s: the low speed alarm below this
        self.vf_m = 0  # planned law: the speed filter's alpha 1 - exp(-Ts / tau_v) (the reference's limits)
        self.vf_s = 0
        self.rd_m = 0  # planned law: the damping's rate-error filter alpha 1 - exp(-Ts / tau_d) (gyro noise)
        self.rd_s = 0
        self.ac = (2147483647,) * MAX_POINTS  # planned law, per point: a_max's cap (gear), Q(RQ) fine/tick^2
        # the sea law's wave filter (weather = auto, core change 14): a 2nd-order low-pass at w_p with a notch
        # zero at the wave band's w_z, (s^2 + w_z^2)/w_z^2 * w_p^2/(s^2 + q w_p s + w_p^2), as a state
        # variable filter: f = w_p Ts, q = 2 zeta_p, g = (w_p / w_z)^2 (fb2 its low-pass, fb3 its band-pass);
        # each Q(planned.NOTCH_SHIFT) (a constant shift: inline in C)
        self.nf = 0
        self.nq = 0
        self.ng = 0


class State:
    """The controller's whole mutable state (RAM): a fixed number of int fields (the C struct < 256 bytes)."""

    __slots__ = (
        "mode", "point", "cand", "cand_ticks", "switches",
        "hts", "ramp", "pf", "e_prev", "ed", "integ", "u", "order", "frozen",
        "heading", "heading_age", "rot", "rot_age", "stw", "stw_age", "rudder", "rudder_age",
        "freeze_ticks", "offh_ticks", "steer_model", "steer_ticks", "active", "unacked",
        "rudder_limit", "off_heading_limit", "off_heading_delay", "offh_delay_ticks", "rot_preset",
        "rot_step",
        "pr", "rr", "rem", "fb", "hr", "wdb",
        "tcnt",  # TRIAL's tick counter here, beside the int32s: no padding before wn (C State 256 B)
        "fb3",  # the sea law's wave filter (change 20) in the 4 B before wn that State.ticks left (change 21)
        "wn", "we",
        "tph", "tbit", "tsg", "tlf", "tamp", "tsec", "tbias", "thdg",
        "turn_mode", "radius", "rad_k",
        "sr", "sr2", "se", "fb2", "qr1", "qr2", "qu1", "qu2",
        "xte", "dwp", "nbeta", "xte_age", "btk", "bwp", "bnx", "nav_age", "xte_limit", "nla", "ntk",
        "nxv", "narr", "ntr", "nev",
        "vf",
        "rd",
        "vf2",
        "nrt", "nob", "nbo", "nbk",
    )

    def __init__(self) -> None:
        self.clear()

    def clear(self) -> None:
        """Every field to its power-on value (C: ``ap_state_clear``). `autopilot.reset` starts from it and
        then applies the configuration (controller, settings, boot alarms)."""
        self.mode = MODE_STANDBY
        self.point = 0  # active controller
        self.cand = 0  # candidate controller indicated by the speed
        self.cand_ticks = 0  # ticks the candidate has been indicated
        self.switches = 0
        self.hts = 0  # heading to steer, uint16 wire
        self.ramp = 0  # rate-limited heading to steer, fine (0..FULL_FINE-1)
        self.pf = 0  # prefiltered setpoint, fine (0..FULL_FINE-1)
        self.e_prev = 0  # previous error, fine
        self.ed = 0  # filtered error derivative, fine per second
        self.integ = 0  # integrator, fine / 2**ISHIFT (int64)
        self.u = 0  # last clamped controller output, fine
        self.order = 0  # last rudder order, wire
        self.frozen = 0  # integrator frozen (heading lost)
        self.heading = 0
        self.heading_age = AGE_MAX
        self.rot = 0
        self.rot_age = AGE_MAX
        self.stw = 0
        self.stw_age = AGE_MAX
        self.rudder = 0
        self.rudder_age = AGE_MAX
        self.freeze_ticks = 0  # ticks the heading has not moved while turning (held at cfg.freeze_window)
        self.offh_ticks = 0
        self.steer_model = 0  # slow-gear model position, fine
        self.steer_ticks = 0
        self.active = 0  # alarm conditions active now
        self.unacked = 0  # alarms latched, not acknowledged
        self.rudder_limit = 0  # runtime settings (initialised from cfg by reset())
        self.off_heading_limit = 0
        self.off_heading_delay = 0  # 0.1 s
        self.offh_delay_ticks = 0
        self.rot_preset = 0
        self.rot_step = 0  # preset rate of turn, fine units per tick
        self.pr = 0  # planned law: reference heading, fine (0..FULL_FINE-1)
        self.rr = 0  # reference rate, Q(RQ) fine per tick
        self.rem = 0  # signed angle still to turn to the heading to steer, fine (|rem| <= REM_MAX)
        self.fb = 0  # wave-filtered feedback (P + damping), fine rudder
        self.hr = 0  # rate of turn from the heading (when the gyro's rate is not fresh), Q(RQ) fine per tick
        self.wdb = 0  # automatic weather: the yaw activity, mean |sr - sr2| while holding (Q(RQ))
        self.wn = 0  # weather helm, earth frame: its north and east components, fine / 2**ISHIFT (int64);
        self.we = 0  # the helm at heading psi = wn cos(psi) + we sin(psi) (planned law: st.integ)
        self.tph = 0  # TRIAL: phase (trial.TRIAL_NONE, _PRBS, _RELAY, _END)
        self.tcnt = 0  # TRIAL: ticks in the phase (PRBS: in the bit)
        self.tbit = 0  # TRIAL: PRBS bits done / relay switches done
        self.tsg = 0  # TRIAL: rudder sign, +1 starboard / -1 port
        self.tlf = 0  # TRIAL: the PRBS's 7-bit LFSR
        self.tamp = 0  # TRIAL: PRBS amplitude, 0.0001 rad
        self.tsec = 0  # TRIAL: ticks per second
        self.tbias = 0  # TRIAL: the rudder the pattern is applied about (the weather helm), 0.0001 rad
        self.thdg = 0  # TRIAL: the held heading (at the start), uint16 wire
        self.turn_mode = TURN_RATE  # runtime turn mode (initialised from cfg by reset())
        self.radius = 0  # runtime preset radius of turn, m
        self.rad_k = 0  # radius turns: reference rate per 0.01 m/s, Q(RQ) fine per tick / 2**RAD_SHIFT
        self.sr = 0  # automatic weather: the rate error r_r - r low-passed over tau_s, Q(RQ) fine per tick
        self.sr2 = 0  # automatic weather: sr low-passed over tau_sw (the activity is |sr - sr2|)
        self.se = 0  # automatic weather: the heading error low-passed over tau_sw, fine
        self.fb2 = 0  # the sea law's second wave filter stage, fine rudder
        self.qr1 = 0  # the helm observer: the measured rate through its first and second filter, Q(RQ)
        self.qr2 = 0
        self.qu1 = 0  # the helm observer: the order through its first and second filter, fine rudder
        self.qu2 = 0
        self.xte = 0  # NAV: the last cross-track error, 0.01 m (clamped to track.NAV_XMAX)
        self.xte_age = AGE_MAX
        self.btk = 0  # NAV: the last navigation data (track bearing, bearing and distance to the waypoint,
        self.bwp = 0  # the next leg's bearing and whether it is known, the arrival bits)
        self.dwp = 0
        self.bnx = 0
        self.nxv = 0
        self.narr = 0
        self.nav_age = AGE_MAX
        self.nbeta = 0  # NAV: the cross-track integral, fine heading (|nbeta| <= cfg.nbmax); in a NAV turn
        # the old leg's current along it over U (track.along_ratio, fine): the crab it makes at sin(turned)
        self.ntr = 0  # NAV: track.NTR_TRACK keeping the track, NTR_TURN turning onto the next leg
        self.nev = 0  # NAV: event alarms raised until acknowledged (track.NEV_END, NEV_LOST)
        self.xte_limit = 0  # runtime cross-track error limit, m (initialised from cfg by reset())
        self.nla = 0  # runtime lookahead, m, 0 = automatic
        self.ntk = 0  # NAV: the turn's new leg bearing, 0.0001 rad
        self.vf = 0  # planned law: the speed through water low-passed (reference's limits), 0.01 m/s Q(VF_Q)
        self.rd = 0  # planned law: the rate error r_r - r low-passed for the damping (Q(RQ) fine per tick)
        self.vf2 = 0  # planned law: vf low-passed once more (vf2 - vf: the speed's trend), 0.01 m/s Q(VF_Q)
        self.nrt = 0  # NAV turn (ntr NTR_TURN): the reference's rate on the arc (track.turn_step), Q(RQ) fine
        # per tick; 0: the rate still building up (at U/R). Otherwise (NTR_TRACK, NTR_AFTER) the current along
        # the plotter's leg (track._along_current), 0.01 m/s Q(track.NCA_Q), + = with the leg: one word, two
        # phases (the C State within 256 B)
        self.nbo = 0  # NAV turn: the old leg's crab angle (its cross-track integral), 16 wire units, <= 127
        self.nob = 0  # NAV turn: the old leg's bearing, 0.0001 rad
        self.nbk = 0  # NAV turn: how far inside the arc its end is aimed (track.wheel_over), m, 0..255
        self.fb3 = 0  # the sea law's wave filter (weather = auto): the notch low-pass's band-pass state
