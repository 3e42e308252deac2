"""Recording a stand run and computing its control-quality figures (metrics.json).

`Recorder.tick()` is called every control period with the stand's snapshot: it keeps streaming figures
that need every tick (rudder rate and travel, controller switches, alarm edges) and, every `every_s` of sim
time, one row of the time series (timeseries.csv). `compute()` turns both into the metrics object.

Definitions (also in docs/stand.md):

* heading error = heading - heading to steer (the operator's or navigator's preset), wrapped to +-180 deg;
  only while the autopilot is engaged (AUTO or TURN).
* a course change is a step of the heading to steer of at least `COURSE_CHANGE_MIN_DEG`; its overshoot is the
  largest excursion of the heading beyond the farthest heading to steer of the change (re-aims in the turn
  included), in the direction of the turn, while the change is judged: until the next change, and once it has
  settled until the next step of the heading to steer or SETTLE_MAX_S (0 if the heading never passes it);
  the smaller steps after it (a navigator's re-aims) are judged on their own (`heading_orders`).
* "straight legs" are the engaged samples outside course-change transients. A transient lasts from the step
  until the error has stayed within `SETTLE_BAND_DEG` for `SETTLE_HOLD_S` (at most `SETTLE_MAX_S`).
* rudder use: mean absolute rudder angle and total travel (sum of |change| of the measured angle, every tick).
"""

from __future__ import annotations

import csv
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from firmware.core import io as _io  # names of modes and alarm bits (the stand may import the firmware)

MODE_NAMES = {getattr(_io, n): n[5:] for n in dir(_io) if n.startswith("MODE_")}
ALARM_NAMES = {
    getattr(_io, n): n[6:].lower() for n in dir(_io) if n.startswith("ALARM_") and n != "ALARM_COUNT"
}

# Controllers are numbered 1..n as in the paper (Table 1, Figure 9): the firmware core's 0-based `controller`
# output + 1, in the time series, the metrics, the plots and the report.
CONTROLLER_BASE = 1
COURSE_CHANGE_MIN_DEG = 5.0
HEADING_ORDERS = {"heading": 0, "change": 0, "heading_starboard": 1, "heading_port": -1}  # Recorder.order
RADIUS_STEADY = (0.3, 0.7)  # radius_turns: the steady part of a turn, as fractions of the change
SETTLE_BAND_DEG = 2.0
SETTLE_HOLD_S = 60.0
SETTLE_MAX_S = 1800.0
DEG = 180.0 / math.pi

COLUMNS = (
    "t",
    "heading_deg",
    "heading_to_steer_deg",
    "setpoint_deg",
    "error_deg",
    "rudder_order_deg",
    "rudder_angle_deg",
    "stw_m_s",
    "rpm",
    "controller",
    "mode",
    "alarms",
    "lat",
    "lon",
    "leg",
    "speed_order_m_s",
)
#: the heading's low-frequency part (the plant's heading without its wave-frequency yaw, `Plant.wave_yaw`):
#: a column after COLUMNS, only in runs whose sea has a wave-frequency yaw (the `resonator` wave model's)
LF_COLUMN = "heading_lf_deg"


def wrap180(deg: float) -> float:
    return (deg + 180.0) % 360.0 - 180.0


def mode_name(mode: Any) -> str:
    if mode is None:
        return ""
    if isinstance(mode, str):
        return mode.upper()
    try:
        return MODE_NAMES.get(int(mode), str(mode))
    except (TypeError, ValueError):
        return str(mode)


_ENGAGED: dict[Any, bool] = {}


def engaged(mode: Any) -> bool:
    try:
        return _ENGAGED[mode]  # asked every tick, for the few values a mode takes
    except (KeyError, TypeError):
        pass
    on = mode_name(mode) in ("AUTO", "TURN", "HEADING", "NAV", "TRACK")
    try:
        _ENGAGED[mode] = on
    except TypeError:
        pass
    return on


def alarm_bits(alarms: Any) -> int:
    """Alarms as a bit mask (an int from the firmware core, or a list/str of names)."""
    if alarms is None:
        return 0
    if isinstance(alarms, bool):
        return int(alarms)
    if isinstance(alarms, int):
        return alarms
    if isinstance(alarms, float):
        return 0 if math.isnan(alarms) else int(alarms)
    names = alarms.split("|") if isinstance(alarms, str) else list(alarms)
    rev = {v: k for k, v in ALARM_NAMES.items()}
    bits = 0
    for n in names:
        n = str(n).strip().lower()
        if n:
            bits |= rev.get(n, 1 << 15)
    return bits


def alarm_list(bits: int) -> list[str]:
    return [name for bit, name in sorted(ALARM_NAMES.items()) if bits & bit] + (
        ["unknown"] if bits & ~sum(ALARM_NAMES) else []
    )


def _f(v: Any) -> float:
    if v is None:
        return math.nan
    try:
        return float(v)
    except (TypeError, ValueError):
        return math.nan


def _deg(v: Any) -> float:
    return _f(v) * DEG


@dataclass
class Recorder:
    every_s: float = 1.0
    rows: list[tuple[Any, ...]] = field(default_factory=list)
    next_t: float = 0.0
    # streaming figures
    ticks: int = 0
    max_rudder: float = 0.0
    max_rudder_order: float = 0.0
    max_rate: float = 0.0
    travel: float = 0.0
    abs_sum: float = 0.0
    leg_travel: dict[int, float] = field(default_factory=dict)
    leg_abs: dict[int, list[float]] = field(default_factory=dict)  # leg -> [sum |delta|, count]
    controllers: set[int] = field(default_factory=set)
    switches: int = 0
    switch_times: list[tuple[float, int, int]] = field(default_factory=list)
    alarms: list[dict[str, Any]] = field(default_factory=list)
    events: list[dict[str, Any]] = field(default_factory=list)
    _last_rudder: float | None = None
    _last_t: float | None = None
    _last_ctrl: int | None = None
    _last_alarms: int = 0
    _last_unacked: int = 0
    max_order_rate: float = 0.0  # rad/s, of the rudder order between consecutive ticks (order steps)
    _last_order: float | None = None
    _last_order_t: float | None = None
    orders: list[dict[str, Any]] = field(default_factory=list)
    #: the rows carry LF_COLUMN (the snapshots carry `heading_lf`; decided at the first row)
    lf: bool | None = None

    def column_names(self) -> tuple[str, ...]:
        return COLUMNS + (LF_COLUMN,) if self.lf else COLUMNS

    def order(self, t: float, kind: str, value: float) -> None:
        """An order of the heading to steer as the operator (or navigator) gave it: kind "heading" (absolute,
        deg, the short way), "heading_port" / "heading_starboard" (absolute, deg, that way round) or "change"
        (relative, deg, + = starboard, any size); or kind "radius" (m: the turns after it by radius).
        course_changes() takes each change's commanded direction from these, radius_turns() the radius."""
        key = {"change": "delta_deg", "radius": "radius_m"}.get(kind, "heading_deg")
        self.orders.append({"t_s": round(t, 3), "kind": kind, key: float(value)})

    def _alarm_edges(self, t: float, bits: int, unacked: int | None) -> None:
        """Alarm events from the autopilot's two alarm sets (65300: `alarms` = the active conditions alone,
        `alarmsUnacked` = raised and not yet acknowledged): raised (a bit appears in either), acknowledged
        (it leaves the unacknowledged set), cleared (it leaves `alarms`: the condition went, acknowledged or
        not). Older run folders carried `alarms` = active or unacknowledged; there an alarm whose condition
        went while unacknowledged shows `cleared` at its acknowledgement."""
        ts = round(t, 3)
        old_u = self._last_unacked
        raised = (bits & ~self._last_alarms) | ((unacked & ~old_u) if unacked is not None else 0)
        acked = (old_u & ~unacked) if unacked is not None else 0
        cleared = self._last_alarms & ~bits
        for name in alarm_list(raised):
            self.alarms.append({"t_s": ts, "alarm": name, "state": "raised"})
        for name in alarm_list(acked):
            self.alarms.append({"t_s": ts, "alarm": name, "state": "acknowledged"})
        for name in alarm_list(cleared):
            self.alarms.append({"t_s": ts, "alarm": name, "state": "cleared"})
        self._last_alarms = bits
        if unacked is not None:
            self._last_unacked = unacked

    def note(self, t: float, what: str) -> None:
        """An event of the run (timeline action, navigator order) for the report."""
        self.events.append({"t_s": round(t, 3), "event": what})

    def tick(self, snap: Mapping[str, Any], leg: int = 0, speed_order: float | None = None) -> None:
        t = float(snap.get("t", 0.0))
        self.ticks += 1
        rud = snap.get("rudder_angle")
        if rud is not None and rud == rud:
            rud = float(rud)
            a = abs(rud)
            if a > self.max_rudder:
                self.max_rudder = a
            self.abs_sum += a
            la = self.leg_abs.setdefault(leg, [0.0, 0.0])
            la[0] += a
            la[1] += 1
            if self._last_rudder is not None and self._last_t is not None and t > self._last_t:
                d = abs(rud - self._last_rudder)
                self.travel += d
                self.leg_travel[leg] = self.leg_travel.get(leg, 0.0) + d
                rate = d / (t - self._last_t)
                if rate > self.max_rate:
                    self.max_rate = rate
            self._last_rudder = rud
            self._last_t = t
        ro = snap.get("rudder_order")
        if ro is not None and ro == ro:
            ro = float(ro)
            if abs(ro) > self.max_rudder_order:
                self.max_rudder_order = abs(ro)
            if self._last_order is not None and self._last_order_t is not None and t > self._last_order_t:
                rate = abs(ro - self._last_order) / (t - self._last_order_t)
                if rate > self.max_order_rate:
                    self.max_order_rate = rate
            self._last_order = ro
            self._last_order_t = t
        else:
            self._last_order = None  # STANDBY: no order; the next one is no step
        ctrl = snap.get("controller")
        if ctrl is not None and ctrl == ctrl and engaged(snap.get("mode")):
            ctrl = int(ctrl) + CONTROLLER_BASE
            self.controllers.add(ctrl)
            if self._last_ctrl is not None and ctrl != self._last_ctrl:
                self.switches += 1
                self.switch_times.append((t, self._last_ctrl, ctrl))
            self._last_ctrl = ctrl
        bits = alarm_bits(snap.get("alarms"))
        ua = snap.get("alarms_unacked")
        unacked = alarm_bits(ua) if ua is not None else None
        if bits != self._last_alarms or (unacked is not None and unacked != self._last_unacked):
            self._alarm_edges(t, bits, unacked)
        if t + 1e-9 >= self.next_t:
            self.next_t = t + self.every_s
            self.sample(snap, leg, speed_order, bits)

    def sample(self, snap: Mapping[str, Any], leg: int, speed_order: float | None, bits: int) -> None:
        hd = _deg(snap.get("heading"))
        hts = _deg(snap.get("heading_to_steer"))
        mode = snap.get("mode")
        err = wrap180(hd - hts) if engaged(mode) and hd == hd and hts == hts else math.nan
        ctrl = snap.get("controller")
        if self.lf is None:
            self.lf = "heading_lf" in snap
        row: tuple[Any, ...] = (
                round(float(snap.get("t", 0.0)), 3),
                hd % 360.0 if hd == hd else hd,
                hts % 360.0 if hts == hts else hts,
                _deg(snap.get("setpoint")) % 360.0,
                err,
                _deg(snap.get("rudder_order")),
                _deg(snap.get("rudder_angle")),
                _f(snap.get("stw")),
                _f(snap.get("rpm")),
                int(ctrl) + CONTROLLER_BASE if ctrl is not None and ctrl == ctrl else -1,
                mode_name(mode),
                bits,
                _f(snap.get("lat")),
                _f(snap.get("lon")),
                leg,
                _f(speed_order),
            )
        if self.lf:
            lf = _deg(snap.get("heading_lf"))
            row += (lf % 360.0 if lf == lf else lf,)
        self.rows.append(row)

    # --- output ------------------------------------------------------------------------------------------

    def columns(self) -> dict[str, list[Any]]:
        names = self.column_names()
        cols: dict[str, list[Any]] = {c: [] for c in names}
        for row in self.rows:
            for c, v in zip(names, row, strict=True):
                cols[c].append(v)
        return cols

    def write_csv(self, path: Path) -> None:
        with path.open("w", newline="", encoding="utf-8") as fh:
            w = csv.writer(fh)
            w.writerow(self.column_names())
            for row in self.rows:
                w.writerow(
                    [
                        "" if isinstance(v, float) and v != v else (f"{v:.6g}" if isinstance(v, float) else v)
                        for v in row
                    ]
                )


def read_csv(path: Path) -> dict[str, list[Any]]:
    """timeseries.csv back into columns (numbers as float, mode as str); LF_COLUMN when the file has it."""
    with path.open(encoding="utf-8") as fh:
        reader = csv.DictReader(fh)
        names = COLUMNS + (LF_COLUMN,) if LF_COLUMN in (reader.fieldnames or ()) else COLUMNS
        cols: dict[str, list[Any]] = {c: [] for c in names}
        for row in reader:
            for c in names:
                v = row.get(c, "")
                if c == "mode":
                    cols[c].append(v)
                else:
                    cols[c].append(float(v) if v not in ("", None) else math.nan)
    return cols


# --- metrics -----------------------------------------------------------------------------------------------

# Orders of the heading to steer that follow one another within this many seconds are one course change
# (repeated change-heading presses: +90 three times in 20 s is one change of +270 deg).
COURSE_CHANGE_MERGE_S = 30.0
# An operator's order reaches the autopilot's heading to steer on the bus within this many seconds.
ORDER_LAG_S = 5.0
WITHIN_DEG = 1.0  # "within 1 deg of the new heading for good"


def unwrap(deg: list[float]) -> list[float]:
    """The heading as a continuous angle (no jump at 0/360): each sample's shortest step from the previous
    valid one added up; NaN samples stay NaN."""
    out: list[float] = []
    prev = None
    acc = math.nan
    for d in deg:
        if d != d:
            out.append(math.nan)
            continue
        acc = d if prev is None else acc + wrap180(d - prev)
        prev = d
        out.append(acc)
    return out


def _first_motion(series: list[float], i: int, end: int, ref: float, min_deg: float = 5.0) -> float:
    """+1 / -1: the way `series` (deg) first moves more than `min_deg` from `ref` in [i, end); 0: never."""
    for j in range(i, end):
        v = series[j]
        if v == v:
            d = wrap180(v - ref)
            if abs(d) > min_deg:
                return 1.0 if d > 0 else -1.0
    return 0.0


def heading_orders(
    t: list[float],
    hts: list[float],
    heading: list[float],
    err: list[float],
    orders: list[dict[str, Any]] | None = None,
    setpoint: list[float] | None = None,
) -> tuple[list[dict[str, Any]], list[dict[str, Any]]]:
    """Course changes, each judged in its commanded direction: overshoot, settling, time to within 1 deg.

    A course change is a step of the heading to steer (the autopilot's, off the bus) of at least
    COURSE_CHANGE_MIN_DEG, or a run of the operator's relative changes (repeated presses) that follow each
    other within COURSE_CHANGE_MERGE_S, of that size in all. Its commanded change (`change_deg`, signed,
    may exceed 180 in size) is the sum of the operator's relative changes when `orders` (Recorder.orders)
    name them, so a +180 press is +180 and three +90 presses are +270; a preset goes the short way, and one
    exactly 180 deg away the way the autopilot's setpoint (else the heading) first moves by 5 deg. Beside a
    commanded change, `applied_deg` is the change the heading to steer made (today's core takes +-180 as
    +-179.9946). The heading and the heading to steer are unwrapped (the latter along the judged direction
    of each of its steps, small re-aims included), so the error is measured along the commanded turn:
    overshoot is how far the heading went past the heading to steer in the commanded direction before the
    next course change (past the farthest heading to steer of the change so far: a small re-aim back against
    the turn is not overshoot); a ship that turned the other way shows `as_ordered` false (and never settles,
    its error being 360 deg minus the change).

    Each order is judged while it lasts: until the next course change, and once the ship has settled on it
    (SETTLE_BAND_DEG for SETTLE_HOLD_S) until the next step of the heading to steer (a navigator's re-aim, a
    small press: judged on its own) or SETTLE_MAX_S after settling, whichever comes first; later excursions
    are heading keeping (`heading_max_deg`), not this change's overshoot. Re-aims during the turn, before
    the ship has settled, stay part of the change.

    Returns (course changes, small orders): the second list holds the steps of the heading to steer under
    COURSE_CHANGE_MIN_DEG made after a change's judgment ended (the navigator's re-aims), each `{t_s,
    change_deg, overshoot_deg}`, judged the same way until the next step.
    """
    n = len(t)
    hu = unwrap(heading)
    pending = sorted(orders or [], key=lambda o: float(o["t_s"]))
    used = [False] * len(pending)

    def step_delta(i: int) -> tuple[float, float | None]:
        """(the step's move in its judged direction, the change the operator commanded or None)."""
        d = wrap180(hts[i] - hts[i - 1])
        rel: list[float] = []
        absolute = False
        way = 0  # an absolute order's named direction: +1 starboard, -1 port
        for k, o in enumerate(pending):
            to = float(o["t_s"])
            kind = o.get("kind")
            if used[k] or kind not in HEADING_ORDERS or to > t[i] + 1e-9 \
                    or t[i] - to > ORDER_LAG_S + (t[i] - t[i - 1]):
                continue
            used[k] = True
            if kind == "change":
                rel.append(float(o["delta_deg"]))
            else:
                absolute = True
                way = HEADING_ORDERS[kind]
        if rel and not absolute:
            cmd = sum(rel)
            if abs(wrap180(cmd - d)) < 1.0:  # the autopilot took it (perhaps a hair short: 180 -> 179.9946)
                return cmd + wrap180(d - cmd), cmd
        if absolute and way != 0 and not rel:  # the named way round, the long way if need be
            cmd = d + 360.0 if way > 0 and d < 0 else d - 360.0 if way < 0 and d > 0 else d
            return cmd, cmd
        if abs(abs(d) - 180.0) < 0.01:
            end = min(n, i + 600)
            s = _first_motion(setpoint, i, end, setpoint[i - 1]) if setpoint is not None else 0.0
            if s == 0.0 and heading[i - 1] == heading[i - 1]:
                s = _first_motion(heading, i, end, heading[i - 1])
            if s == 0.0:
                s = 1.0 if d > 0 else -1.0
            return s * abs(d), None
        return d, None

    # the heading to steer unwrapped along the judged direction of its steps; the course changes
    su = [math.nan] * n
    acc = math.nan
    groups: list[dict[str, Any]] = []
    for i in range(n):
        h = hts[i]
        if h != h:
            continue
        if acc != acc:
            acc = h
        elif i > 0 and hts[i - 1] == hts[i - 1] and abs(wrap180(h - hts[i - 1])) >= 1e-6:
            move, cmd = step_delta(i)
            acc += move
            g = groups[-1] if groups else None
            if (
                g is not None
                and cmd is not None
                and g["commanded"] is not None
                and t[i] - g["t_last"] <= COURSE_CHANGE_MERGE_S
            ):
                g.update(applied=g["applied"] + move, commanded=g["commanded"] + cmd, t_last=t[i], last=i,
                         presses=g["presses"] + 1)
            else:
                groups.append({"i": i, "last": i, "t_last": t[i], "applied": move, "presses": 1,
                               "commanded": cmd})
        su[i] = acc
    big = [
        g
        for g in groups
        if abs(g["commanded"] if g["commanded"] is not None else g["applied"]) >= COURSE_CHANGE_MIN_DEG
    ]
    # where the heading to steer steps (any size: a course change, a press, a navigator's re-aim)
    stepped_at = [False] * n
    for i in range(1, n):
        if hts[i] == hts[i] and hts[i - 1] == hts[i - 1] and abs(wrap180(hts[i] - hts[i - 1])) >= 1e-6:
            stepped_at[i] = True

    def judge(i: int, last: int, end: int, sign: float, offset: float) -> dict[str, Any]:
        """Overshoot, settling and time to within 1 deg of the order that starts at sample i (its last press
        at `last`), judged until `end` or until the order is over (`OVERSHOOT_WINDOW`): once the ship has
        settled, the next step of the heading to steer (a navigator's re-aim, a new order) starts a judgment
        of its own, and SETTLE_MAX_S after settling an excursion is heading keeping, not this order's."""
        inside_since = None
        settled_at = None
        settle = None
        last_out = None
        last_in = None
        first = None
        over = 0.0
        stop = end
        far = -math.inf  # the farthest heading to steer so far, along the commanded turn
        for j in range(i, end):
            if settled_at is not None and j > last and (
                stepped_at[j] or t[j] - settled_at > SETTLE_MAX_S
            ):
                stop = j
                break
            if err[j] != err[j] or hu[j] != hu[j] or su[j] != su[j]:
                continue
            if first is None:
                first = j
            e = hu[j] - (su[j] + offset)  # along the commanded turn: sign * e > 0 is past the target
            # overshoot: past the farthest target of this change; a re-aim back (the navigator's 1 deg
            # against the turn) leaves the ship behind the new target by the re-aim, not past the turn
            far = max(far, sign * (su[j] + offset))
            over = max(over, sign * hu[j] - far)
            if abs(e) <= SETTLE_BAND_DEG:
                if inside_since is None:
                    inside_since = t[j]
                elif settle is None and t[j] - inside_since >= SETTLE_HOLD_S:
                    settle = inside_since - t[i]
                    settled_at = t[j]
            else:
                inside_since = None
            if abs(e) > WITHIN_DEG:
                last_out = j
            else:
                last_in = j
        within = None
        if last_in is not None and (last_out is None or last_out < last_in):
            within = (t[last_out + 1] if last_out is not None else t[first or i]) - t[i]
        return {"over": over, "settle": settle, "within": within, "stop": stop}

    def offset_at(i: int, end: int) -> tuple[int | None, float]:
        """The unwrapped heading to steer aligned with the unwrapped heading where the order at i starts."""
        j0 = next((j for j in range(i - 1, -1, -1) if hu[j] == hu[j]), None)
        if j0 is None:
            j0 = next((j for j in range(i, end) if hu[j] == hu[j]), None)
        if j0 is None:
            return None, 0.0
        return j0, hu[j0] + wrap180(hts[i - 1] - heading[j0]) - su[i - 1]

    out: list[dict[str, Any]] = []
    stops: list[int] = []  # where each course change's judgment ended
    for k, g in enumerate(big):
        i = g["i"]
        end = big[k + 1]["i"] if k + 1 < len(big) else n
        change = g["commanded"] if g["commanded"] is not None else g["applied"]
        sign = 1.0 if change > 0 else -1.0
        a, b = hts[i - 1], hts[g["last"]]
        j0, offset = offset_at(i, end)
        over = 0.0
        settle = None
        within = None
        turned = None
        stops.append(end)
        if j0 is not None:
            jd = judge(i, g["last"], end, sign, offset)
            over, settle, within = jd["over"], jd["settle"], jd["within"]
            stops[-1] = jd["stop"]
            last_valid = next((j for j in range(end - 1, i - 1, -1) if hu[j] == hu[j]), None)
            if last_valid is not None:
                turned = hu[last_valid] - hu[j0]
        # the other way (more than a course change's worth), or a full turn off the ordered one
        as_ordered = turned is None or (
            sign * turned > -COURSE_CHANGE_MIN_DEG and abs(turned - change) < 180.0
        )
        entry: dict[str, Any] = {
            "t_s": round(t[i], 3),
            "from_deg": round(a % 360.0, 2),
            "to_deg": round(b % 360.0, 2),
            "change_deg": round(change, 2),
            "presses": g["presses"],
            "overshoot_deg": round(max(over, 0.0), 3),
            "settle_s": None if settle is None else round(settle, 1),
            "within_1deg_s": None if within is None else round(within, 1),
            "turned_deg": None if turned is None else round(turned, 2),
            "as_ordered": bool(as_ordered),
        }
        if g["commanded"] is not None:
            # beside the commanded change, the change the autopilot took (never a silent clamp): the wire's
            # 0.0001 rad (0.0057 deg) per press, and today's core limit of +-179.9946 deg per press
            entry["commanded_deg"] = round(g["commanded"], 3)
            entry["applied_deg"] = round(g["applied"], 3)
        out.append(entry)
    # the smaller steps of the heading to steer once a course change is over (a navigator's re-aims at its
    # waypoint as the current sets the ship off, small presses): each judged on its own, until the next step
    steps = [j for j in range(1, n) if stepped_at[j]]
    big_at = [g["i"] for g in big]
    big_ids = {id(g) for g in big}
    small: list[dict[str, Any]] = []
    for g in groups:
        i = g["i"]
        if id(g) in big_ids:
            continue
        before = [m for m, bi in enumerate(big_at) if bi < i]
        if before and i < stops[before[-1]]:
            continue  # inside a course change's judgment: it belongs to the change (a re-aim in the turn)
        end = next((j for j in steps if j > g["last"]), n)
        move = g["commanded"] if g["commanded"] is not None else g["applied"]
        j0, offset = offset_at(i, end)
        if j0 is None or move == 0.0:
            continue
        jd = judge(i, g["last"], end, 1.0 if move > 0 else -1.0, offset)
        small.append({"t_s": round(t[i], 3), "change_deg": round(move, 2),
                      "overshoot_deg": round(max(jd["over"], 0.0), 3)})
    return out, small


def with_lf_overshoot(changes: list[dict[str, Any]],
                      lf_changes: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """The course changes with `overshoot_lf_deg` after `overshoot_deg`: the overshoot of the heading's
    low-frequency part (LF_COLUMN; `lf_changes`: heading_orders of the same orders on it, change for change).

    Fossen's split of the heading: its low-frequency part is the manoeuvre the control law governs, the
    wave-frequency yaw on top of it is the sea's, which no autopilot removes (its wave filter keeps the rudder
    from answering it); IMO's overshoot (MSC.64(67)) is the manoeuvre's. The raw overshoot (the measured
    heading, wave yaw included) stays `overshoot_deg`."""
    out = []
    for c, lc in zip(changes, lf_changes, strict=True):
        e: dict[str, Any] = {}
        for k, v in c.items():
            e[k] = v
            if k == "overshoot_deg":
                e["overshoot_lf_deg"] = lc["overshoot_deg"]
        out.append(e)
    return out


def course_changes(
    t: list[float],
    hts: list[float],
    heading: list[float],
    err: list[float],
    orders: list[dict[str, Any]] | None = None,
    setpoint: list[float] | None = None,
) -> list[dict[str, Any]]:
    """The course changes of `heading_orders` (its first list)."""
    return heading_orders(t, hts, heading, err, orders, setpoint)[0]


def fit_circle(x: list[float], y: list[float]) -> float | None:
    """The radius of the least-squares circle (Kasa's algebraic fit) through the points, or None."""
    import numpy as np

    if len(x) < 3:
        return None
    xa, ya = np.asarray(x), np.asarray(y)
    xa, ya = xa - xa.mean(), ya - ya.mean()  # centred: a well-conditioned system
    a = np.c_[2 * xa, 2 * ya, np.ones_like(xa)]
    c, *_ = np.linalg.lstsq(a, xa * xa + ya * ya, rcond=None)
    r2 = float(c[2] + c[0] ** 2 + c[1] ** 2)
    return math.sqrt(r2) if r2 > 0 else None


def radius_turns(cols: Mapping[str, list[Any]], changes: list[dict[str, Any]],
                 orders: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Each course change made after a "radius" order (the latest before it) of at least 30 deg: the radius
    achieved, from the track (a least-squares circle through the positions while the heading is between
    RADIUS_STEADY of the change: the steady part of the turn), beside the set one, and its error in %."""
    radii = sorted((float(o["t_s"]), float(o["radius_m"])) for o in orders if o.get("kind") == "radius")
    if not radii:
        return []
    t, hd, lat, lon = cols["t"], cols["heading_deg"], cols["lat"], cols["lon"]
    hu = unwrap(hd)
    out = []
    for k, c in enumerate(changes):
        t0 = float(c["t_s"])
        set_r = next((r for tr, r in reversed(radii) if tr <= t0 + 1e-9), None)
        change = float(c["change_deg"])
        if set_r is None or abs(change) < 30.0:
            continue
        t_end = float(changes[k + 1]["t_s"]) if k + 1 < len(changes) else math.inf
        idx = [i for i in range(len(t)) if t0 <= t[i] < t_end]
        i0 = next((i for i in idx if hu[i] == hu[i]), None)
        if i0 is None:
            continue
        lo, hi = RADIUS_STEADY
        sel = [i for i in idx if hu[i] == hu[i] and lat[i] == lat[i] and lon[i] == lon[i]
               and lo <= (hu[i] - hu[i0]) / change <= hi]
        lat0 = lat[sel[0]] if sel else 0.0
        ky = 111_120.0
        kx = ky * math.cos(math.radians(lat0))
        r = fit_circle([(lon[i] - lon[sel[0]]) * kx for i in sel], [(lat[i] - lat0) * ky for i in sel]) \
            if sel else None
        out.append({
            "t_s": c["t_s"], "change_deg": c["change_deg"], "radius_set_m": set_r,
            "radius_m": None if r is None else round(r, 1), "points": len(sel),
            "radius_error_pct": None if r is None else round(100.0 * (r - set_r) / set_r, 2),
            "as_ordered": c["as_ordered"],
        })
    return out


def straight_mask(t: list[float], hts: list[float], err: list[float]) -> list[bool]:
    """True for engaged samples outside course-change transients (every step of the heading to steer)."""
    n = len(t)
    mask = [e == e for e in err]
    i = 1
    while i < n:
        if hts[i] == hts[i] and hts[i - 1] == hts[i - 1] and abs(wrap180(hts[i] - hts[i - 1])) > 1e-6:
            start = t[i]
            inside_since = None
            j = i
            while j < n:
                if j > i and abs(wrap180(hts[j] - hts[j - 1])) > 1e-6:
                    break  # the next change starts its own transient
                e = err[j]
                if e == e and abs(e) <= SETTLE_BAND_DEG:
                    if inside_since is None:
                        inside_since = t[j]
                    if t[j] - inside_since >= SETTLE_HOLD_S:
                        break
                else:
                    inside_since = None
                if t[j] - start >= SETTLE_MAX_S:
                    break
                mask[j] = False
                j += 1
            i = max(j, i + 1)
        else:
            i += 1
    return mask


def _rms(xs: list[float]) -> float | None:
    return math.sqrt(sum(x * x for x in xs) / len(xs)) if xs else None


def _r(v: float | None, nd: int = 3) -> float | None:
    return None if v is None or v != v else round(v, nd)


def compute(
    rec: Recorder,
    legs: list[dict[str, Any]] | None = None,
    sim_time_s: float = 0.0,
    wall_time_s: float = 0.0,
    extra: Mapping[str, Any] | None = None,
) -> dict[str, Any]:
    """The metrics object. `legs`: [{"index", "from", "to", "t_start", "t_end", "distance_km"?}] or None
    (the whole run is then one leg from "start" to "end")."""
    from stand.route import inverse

    cols = rec.columns()
    t, hd, hts, err = cols["t"], cols["heading_deg"], cols["heading_to_steer_deg"], cols["error_deg"]
    mask = straight_mask(t, hts, err)
    if not legs:
        legs = [
            {
                "index": 0,
                "from": "start",
                "to": "end",
                "t_start": t[0] if t else 0.0,
                "t_end": t[-1] if t else 0.0,
            }
        ]
    out_legs = []
    for leg in legs:
        k = int(leg.get("index", 0))
        sel = [i for i in range(len(t)) if int(cols["leg"][i]) == k] if len(legs) > 1 else list(range(len(t)))
        dist = 0.0
        prev = None
        for i in sel:
            la, lo = cols["lat"][i], cols["lon"][i]
            if la == la and lo == lo:
                if prev is not None:
                    dist += inverse(prev[0], prev[1], la, lo)[0]
                prev = (la, lo)
        t0 = float(leg.get("t_start", 0.0))
        t1 = leg.get("t_end")
        t1 = float(t1) if t1 is not None else (t[sel[-1]] if sel else t0)
        errs = [err[i] for i in sel if mask[i]]
        speeds = [cols["stw_m_s"][i] for i in sel if cols["stw_m_s"][i] == cols["stw_m_s"][i]]
        la = rec.leg_abs.get(k, [0.0, 0.0]) if len(legs) > 1 else [rec.abs_sum, float(rec.ticks)]
        ctrl = sorted(
            {
                int(cols["controller"][i])
                for i in sel
                if cols["controller"][i] >= CONTROLLER_BASE and cols["mode"][i] in ("AUTO", "TURN")
            }
        )
        out_legs.append(
            {
                "from": leg.get("from", "start"),
                "to": leg.get("to", "end"),
                "distance_km": _r(dist / 1000.0, 2),
                "time_h": _r((t1 - t0) / 3600.0, 4),
                "arrived": leg.get("t_end") is not None,
                "mean_speed_m_s": _r((dist / (t1 - t0)) if t1 > t0 else None, 3),
                "mean_stw_m_s": _r(sum(speeds) / len(speeds) if speeds else None, 3),
                "heading_rms_deg": _r(_rms(errs)),
                "heading_max_deg": _r(max((abs(e) for e in errs), default=None) if errs else None),
                "rudder_mean_abs_deg": _r(la[0] / la[1] * DEG if la[1] else None),
                "rudder_travel_deg": _r(
                    (rec.leg_travel.get(k, 0.0) if len(legs) > 1 else rec.travel) * DEG, 1
                ),
                "controllers_used": ctrl,
            }
        )
    changes, small = heading_orders(t, hts, hd, err, rec.orders, cols["setpoint_deg"])
    lf = cols.get(LF_COLUMN)
    if lf is not None:
        changes = with_lf_overshoot(changes, heading_orders(t, hts, lf, err, rec.orders,
                                                            cols["setpoint_deg"])[0])
    straight = [e for e, m in zip(err, mask, strict=True) if m]
    metrics: dict[str, Any] = {
        "legs": out_legs,
        "course_changes": changes,
        "max_overshoot_deg": _r(max((c["overshoot_deg"] for c in changes), default=0.0)),
        **({"max_overshoot_lf_deg": _r(max((c["overshoot_lf_deg"] for c in changes), default=0.0))}
           if lf is not None else {}),
        "heading_rms_deg": _r(_rms(straight)),
        "heading_max_deg": _r(max((abs(e) for e in straight), default=None) if straight else None),
        "max_rudder_deg": _r(rec.max_rudder * DEG),
        "max_rudder_order_deg": _r(rec.max_rudder_order * DEG),
        "max_rudder_rate_deg_s": _r(rec.max_rate * DEG),
        "max_rudder_order_rate_deg_s": _r(rec.max_order_rate * DEG),
        "rudder_mean_abs_deg": _r(rec.abs_sum / rec.ticks * DEG if rec.ticks else None),
        "rudder_travel_deg": _r(rec.travel * DEG, 1),
        "rudder_travel_deg_h": _r(rec.travel * DEG * 3600.0 / sim_time_s if sim_time_s > 0 else None, 1),
        "controllers_used": sorted(rec.controllers),
        "switches": rec.switches,
        "alarms": rec.alarms,
        "off_heading_alarms": sum(
            1 for a in rec.alarms if a["alarm"] == "off_heading" and a["state"] == "raised"
        ),
        "changes_not_as_ordered": sum(1 for c in changes if not c["as_ordered"]),
        "within_1deg_max_s": max((c["within_1deg_s"] for c in changes if c["within_1deg_s"] is not None),
                                 default=None),
        "changes_never_within_1deg": sum(1 for c in changes if c["within_1deg_s"] is None),
        "orders": rec.orders[:2000],
        "sim_time_s": _r(sim_time_s, 3),
        "wall_time_s": _r(wall_time_s, 3),
        "real_time_factor": _r(sim_time_s / wall_time_s if wall_time_s > 0 else None, 1),
        "ticks": rec.ticks,
    }
    if small:  # only runs with small orders (a route's re-aims) carry these keys
        metrics["reaims"] = small[:2000]
        metrics["reaim_max_overshoot_deg"] = _r(max(r["overshoot_deg"] for r in small))
    rt = radius_turns(cols, changes, rec.orders)
    if rt:  # only runs with turns by radius carry these keys
        metrics["radius_turns"] = rt
        metrics["radius_error_max_pct"] = _r(max((abs(x["radius_error_pct"]) for x in rt
                                                  if x["radius_error_pct"] is not None), default=None), 2)
    if extra:
        metrics.update(extra)
    return metrics


def leg_details(
    metrics: dict[str, Any],
    legs: list[dict[str, Any]],
    waypoints: list[Any],
    leg_lengths_m: list[float],
    leg_courses: Mapping[int, float],
    switch_times: list[tuple[float, int, int]],
) -> None:
    """Per leg of a route, in place in ``metrics["legs"]``: the first heading order (``initial_bearing_deg``),
    the port-to-port bearing, the planned length, the course changes and their largest overshoot, the
    controller switches. ``legs`` as sailed (``t_start``, ``t_end``), ``waypoints`` the route's."""
    from stand import route as R

    for i, lg in enumerate(metrics["legs"]):
        lg["initial_bearing_deg"] = leg_courses.get(i)
        ports = R.legs(waypoints)
        if i < len(ports):
            a, b = ports[i][0], ports[i][-1]
            lg["port_bearing_deg"] = round(R.inverse(a.lat, a.lon, b.lat, b.lon)[1], 2)
        lg["planned_km"] = round(leg_lengths_m[i] / 1000.0, 2) if i < len(leg_lengths_m) else None
        cc = [
            c
            for c in metrics["course_changes"]
            if legs and legs[i]["t_start"] <= c["t_s"] < (legs[i]["t_end"] or math.inf)
        ]
        lg["course_changes"] = len(cc)
        lg["max_overshoot_deg"] = max((c["overshoot_deg"] for c in cc), default=None)
        if "max_overshoot_lf_deg" in metrics:
            lg["max_overshoot_lf_deg"] = max((c["overshoot_lf_deg"] for c in cc), default=None)
        if "reaims" in metrics:
            ra = [r["overshoot_deg"] for r in metrics["reaims"]
                  if legs and legs[i]["t_start"] <= r["t_s"] < (legs[i]["t_end"] or math.inf)]
            lg["reaims"] = len(ra)
            lg["reaim_max_overshoot_deg"] = max(ra, default=None)
        lg["switches"] = sum(
            1 for s in switch_times if legs and legs[i]["t_start"] <= s[0] < (legs[i]["t_end"] or math.inf)
        )
