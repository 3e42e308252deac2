"""Recording a stand run and computing its control-quality figures (metrics.json).

`Recorder.tick()` is called every control period with the stand's snapshot: it keeps streaming figures
that need every tick (rudder rate and travel, controller switches, alarm edges) and, every `every_s` of sim
time, one row of the time series (timeseries.csv). `compute()` turns both into the metrics object.

Definitions (also in docs/stand.md):

* heading error = heading - heading to steer (the operator's or navigator's preset), wrapped to +-180 deg;
  only while the autopilot is engaged (AUTO or TURN).
* a course change is a step of the heading to steer of at least `COURSE_CHANGE_MIN_DEG`; its overshoot is the
  largest excursion of the heading beyond the new heading to steer, in the direction of the turn, before the
  next change (0 if the heading never passes it).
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
        if ro is not None and ro == ro and abs(ro) > self.max_rudder_order:
            self.max_rudder_order = abs(float(ro))
        ctrl = snap.get("controller")
        if ctrl is not None and ctrl == ctrl and engaged(snap.get("mode")):
            ctrl = int(ctrl) + CONTROLLER_BASE
            self.controllers.add(ctrl)
            if self._last_ctrl is not None and ctrl != self._last_ctrl:
                self.switches += 1
                self.switch_times.append((t, self._last_ctrl, ctrl))
            self._last_ctrl = ctrl
        bits = alarm_bits(snap.get("alarms"))
        if bits != self._last_alarms:
            raised = bits & ~self._last_alarms
            cleared = self._last_alarms & ~bits
            for name in alarm_list(raised):
                self.alarms.append({"t_s": round(t, 3), "alarm": name, "state": "raised"})
            for name in alarm_list(cleared):
                self.alarms.append({"t_s": round(t, 3), "alarm": name, "state": "cleared"})
            self._last_alarms = bits
        if t + 1e-9 >= self.next_t:
            self.next_t = t + self.every_s
            self.sample(snap, leg, speed_order, bits)

    def sample(self, snap: Mapping[str, Any], leg: int, speed_order: float | None, bits: int) -> None:
        hd = _deg(snap.get("heading"))
        hts = _deg(snap.get("heading_to_steer"))
        mode = snap.get("mode")
        err = wrap180(hd - hts) if engaged(mode) and hd == hd and hts == hts else math.nan
        ctrl = snap.get("controller")
        self.rows.append(
            (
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
        )

    # --- output ------------------------------------------------------------------------------------------

    def columns(self) -> dict[str, list[Any]]:
        cols: dict[str, list[Any]] = {c: [] for c in COLUMNS}
        for row in self.rows:
            for c, v in zip(COLUMNS, row, strict=True):
                cols[c].append(v)
        return cols

    def write_csv(self, path: Path) -> None:
        with path.open("w", newline="", encoding="utf-8") as fh:
            w = csv.writer(fh)
            w.writerow(COLUMNS)
            for row in self.rows:
                w.writerow(
                    [
                        "" if isinstance(v, float) and v != v else (f"{v:.6g}" if isinstance(v, float) else v)
                        for v in row
                    ]
                )


def read_csv(path: Path) -> dict[str, list[Any]]:
    """timeseries.csv back into columns (numbers as float, mode as str)."""
    cols: dict[str, list[Any]] = {c: [] for c in COLUMNS}
    with path.open(encoding="utf-8") as fh:
        for row in csv.DictReader(fh):
            for c in COLUMNS:
                v = row.get(c, "")
                if c == "mode":
                    cols[c].append(v)
                else:
                    cols[c].append(float(v) if v not in ("", None) else math.nan)
    return cols


# --- metrics -----------------------------------------------------------------------------------------------


def course_changes(
    t: list[float], hts: list[float], heading: list[float], err: list[float]
) -> list[dict[str, Any]]:
    """Steps of the heading to steer and their overshoot, time to settle."""
    idx = [
        i
        for i in range(1, len(t))
        if hts[i] == hts[i] and hts[i - 1] == hts[i - 1] and abs(wrap180(hts[i] - hts[i - 1])) >= 1e-6
    ]
    steps: list[tuple[int, float, float]] = []  # (index, from, to) merged over small re-aims
    for i in idx:
        steps.append((i, hts[i - 1], hts[i]))
    big = [s for s in steps if abs(wrap180(s[2] - s[1])) >= COURSE_CHANGE_MIN_DEG]
    out: list[dict[str, Any]] = []
    for k, (i, a, b) in enumerate(big):
        change = wrap180(b - a)
        end = big[k + 1][0] if k + 1 < len(big) else len(t)
        sign = 1.0 if change > 0 else -1.0
        over = 0.0
        settle = None
        inside_since = None
        for j in range(i, end):
            e = err[j]
            if e != e:
                continue
            over = max(over, sign * e)
            if abs(e) <= SETTLE_BAND_DEG:
                if inside_since is None:
                    inside_since = t[j]
                elif settle is None and t[j] - inside_since >= SETTLE_HOLD_S:
                    settle = inside_since - t[i]
            else:
                inside_since = None
        out.append(
            {
                "t_s": round(t[i], 3),
                "from_deg": round(a % 360.0, 2),
                "to_deg": round(b % 360.0, 2),
                "change_deg": round(change, 2),
                "overshoot_deg": round(max(over, 0.0), 3),
                "settle_s": None if settle is None else round(settle, 1),
            }
        )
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
    changes = course_changes(t, hts, hd, err)
    straight = [e for e, m in zip(err, mask, strict=True) if m]
    metrics: dict[str, Any] = {
        "legs": out_legs,
        "course_changes": changes,
        "max_overshoot_deg": _r(max((c["overshoot_deg"] for c in changes), default=0.0)),
        "heading_rms_deg": _r(_rms(straight)),
        "heading_max_deg": _r(max((abs(e) for e in straight), default=None) if straight else None),
        "max_rudder_deg": _r(rec.max_rudder * DEG),
        "max_rudder_order_deg": _r(rec.max_rudder_order * DEG),
        "max_rudder_rate_deg_s": _r(rec.max_rate * DEG),
        "rudder_mean_abs_deg": _r(rec.abs_sum / rec.ticks * DEG if rec.ticks else None),
        "rudder_travel_deg": _r(rec.travel * DEG, 1),
        "controllers_used": sorted(rec.controllers),
        "switches": rec.switches,
        "alarms": rec.alarms,
        "sim_time_s": _r(sim_time_s, 3),
        "wall_time_s": _r(wall_time_s, 3),
        "real_time_factor": _r(sim_time_s / wall_time_s if wall_time_s > 0 else None, 1),
        "ticks": rec.ticks,
    }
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
        lg["switches"] = sum(
            1 for s in switch_times if legs and legs[i]["t_start"] <= s[0] < (legs[i]["t_end"] or math.inf)
        )
