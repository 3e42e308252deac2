"""`ship-plant run`'s timeline: events at simulated times (`--event T:ACTION[=ARG]`, `--timeline FILE`).

T is in simulated seconds from the start of the run (tick 0). An event acts at the first tick whose time is
T or later, before that tick's frames (in lockstep a run with the same events is the same run).

Plant events (act on the plant directly; the engine telegraph and the faults are not on the bus):

| action | ARG | what |
|---|---|---|
| `speed` | M_S | speed order, m/s (the engine telegraph: through the engine's calm-water speed table) |
| `stw` | M_S | speed-through-water order, m/s (the engine's speed governor holds it in a seaway) |
| `rpm` | RPM | shaft speed order, rpm |
| `dropout`, `freeze`, `nan` | SENSOR[,SECONDS] | sensor failure (gyro, log, gnss, rudder), SECONDS long |
| `spike` | SENSOR,MAGNITUDE[,COUNT] | COUNT readings (default 1), every value + MAGNITUDE (SI units) |
| `gear-stuck` | [SECONDS] | the steering gear stops moving |
| `gear-slow` | FACTOR[,SECONDS] | the gear's rate times FACTOR, 0 < FACTOR <= 1 |
| `clear` | SENSOR \\| gear[,stuck\\|slow] | clear a sensor's failure, or the gear's (all, or one) |

Operator events (sent over the bus by a bridge-panel node, `stand.panel.BridgePanel`, in the plant process):

| action | ARG | what |
|---|---|---|
| `engage`, `standby`, `ack` | - | mode AUTO, mode STANDBY, acknowledge alarms |
| `heading` | DEG | preset heading, degrees true, 0 <= DEG < 360 |
| `heading-change` | DEG | change the preset heading by DEG, -180..180 (+ = starboard) |
| `rudder-limit` | DEG | rudder limit, 0 < DEG <= 45 |

The timeline file is TOML, one table per event (`arg` optional; a string, or a number for one value)::

    [[event]]
    t = 20
    action = "engage"

    [[event]]
    t = 500
    action = "dropout"
    arg = "gyro,3"

Errors raise `TimelineError` (a `UsageError`: exit 2) naming the `--event` text or the file and line.
"""

from __future__ import annotations

import math
import re
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from bus.cli_common import UsageError

SENSORS = ("gyro", "log", "gnss", "rudder")
SENSOR_FAULTS = ("dropout", "freeze", "nan")
GEAR_FAULTS = ("stuck", "slow")
OPERATOR_ACTIONS = ("engage", "standby", "ack", "heading", "heading-change", "rudder-limit")
PLANT_ACTIONS = ("speed", "stw", "rpm", *SENSOR_FAULTS, "spike", "gear-stuck", "gear-slow", "clear")
ACTIONS = PLANT_ACTIONS + OPERATOR_ACTIONS
_NO_ARG = ("engage", "standby", "ack")


class TimelineError(UsageError):
    """A timeline event that cannot be run; the message names where it came from."""


@dataclass(frozen=True)
class Event:
    """One timeline entry. `params` holds the parsed argument (SI units for angles: rad)."""

    t: float
    action: str
    params: dict[str, Any] = field(default_factory=dict, hash=False, compare=True)
    text: str = ""  # as written: "500:dropout=gyro,3"
    where: str = ""  # "--event" or "FILE:LINE"
    derived: bool = False  # the automatic clear of a fault given with a duration
    order: int = 0

    @property
    def operator(self) -> bool:
        return self.action in OPERATOR_ACTIONS

    def describe(self) -> str:
        sep = " " if self.where.startswith("--") else ": "
        return f"{self.where}{sep}{self.text!r}"


def _number(s: str, what: str) -> float:
    try:
        v = float(s)
    except ValueError:
        raise ValueError(f"{what} {s!r} is not a number") from None
    if not math.isfinite(v):
        raise ValueError(f"{what} {s!r} must be finite")
    return v


def _duration(parts: list[str], i: int) -> float | None:
    if len(parts) <= i:
        return None
    d = _number(parts[i], "duration")
    if d <= 0:
        raise ValueError(f"duration {parts[i]!r} must be > 0 s")
    return d


def _sensor(s: str) -> str:
    if s not in SENSORS:
        raise ValueError(f"unknown sensor {s!r} (choose from {', '.join(SENSORS)})")
    return s


def _params(action: str, arg: str | None) -> dict[str, Any]:
    """The parameters of ACTION=ARG; ValueError with a short reason."""
    if action not in ACTIONS:
        raise ValueError(f"unknown action {action!r} (choose from {', '.join(ACTIONS)})")
    if action in _NO_ARG:
        if arg is not None:
            raise ValueError(f"{action} takes no argument")
        return {}
    if action == "gear-stuck":
        parts = [] if arg is None else arg.split(",")
        if len(parts) > 1:
            raise ValueError("gear-stuck takes at most one argument: [SECONDS]")
        return {"duration": _duration(parts, 0)}
    if arg is None or not arg.strip():
        raise ValueError(f"{action} needs an argument ({action}=...)")
    parts = [p.strip() for p in arg.split(",")]
    if action in ("speed", "stw"):
        if len(parts) != 1:
            raise ValueError(f"{action} takes one argument: M_S")
        v = _number(parts[0], action)
        if v <= 0:
            raise ValueError(f"{action} {parts[0]!r} must be > 0 m/s")
        return {"speed": v}
    if action == "rpm":
        if len(parts) != 1:
            raise ValueError("rpm takes one argument: RPM")
        return {"rpm": _number(parts[0], "rpm")}
    if action in SENSOR_FAULTS:
        if len(parts) > 2:
            raise ValueError(f"{action} takes SENSOR[,SECONDS]")
        return {"sensor": _sensor(parts[0]), "duration": _duration(parts, 1)}
    if action == "spike":
        if not 2 <= len(parts) <= 3:
            raise ValueError("spike takes SENSOR,MAGNITUDE[,COUNT]")
        count = 1
        if len(parts) == 3:
            if not re.fullmatch(r"[0-9]+", parts[2]) or int(parts[2]) < 1:
                raise ValueError(f"spike count {parts[2]!r} must be a whole number >= 1")
            count = int(parts[2])
        return {"sensor": _sensor(parts[0]), "magnitude": _number(parts[1], "spike magnitude"),
                "count": count}
    if action == "gear-slow":
        if len(parts) > 2:
            raise ValueError("gear-slow takes FACTOR[,SECONDS]")
        f = _number(parts[0], "rate factor")
        if not 0 < f <= 1:
            raise ValueError(f"rate factor {parts[0]!r} must be in (0, 1]")
        return {"factor": f, "duration": _duration(parts, 1)}
    if action == "clear":
        if parts[0] == "gear":
            if len(parts) > 2 or (len(parts) == 2 and parts[1] not in GEAR_FAULTS):
                raise ValueError("clear=gear takes an optional failure: stuck or slow")
            return {"target": "gear", "mode": parts[1] if len(parts) == 2 else None}
        if len(parts) != 1:
            raise ValueError("clear takes SENSOR or gear[,stuck|slow]")
        if parts[0] not in SENSORS:
            raise ValueError(f"unknown target {parts[0]!r} (choose from {', '.join(SENSORS)}, gear)")
        return {"target": parts[0], "mode": None}
    # operator actions with an angle
    if len(parts) != 1:
        raise ValueError(f"{action} takes one argument: DEG")
    deg = _number(parts[0], action)
    if action == "heading" and not 0 <= deg < 360:
        raise ValueError(f"heading {parts[0]!r} must be in [0, 360) degrees")
    if action == "heading-change" and not -180 <= deg <= 180:
        raise ValueError(f"heading change {parts[0]!r} must be in -180..180 degrees")
    if action == "rudder-limit" and not 0 < deg <= 45:
        raise ValueError(f"rudder limit {parts[0]!r} must be in (0, 45] degrees")
    return {"rad": math.radians(deg)}


def make_event(t: float, action: str, arg: str | None, *, text: str, where: str, order: int = 0) -> Event:
    """An event from its parts; TimelineError naming `where` and `text`."""
    try:
        if not math.isfinite(t) or t < 0:
            raise ValueError(f"time {t!r} must be a finite number of seconds >= 0")
        params = _params(action, arg)
    except ValueError as exc:
        sep = " " if where.startswith("--") else ": "
        raise TimelineError(f"{where}{sep}{text!r}: {exc}") from None
    return Event(t=float(t), action=action, params=params, text=text, where=where, order=order)


def parse_event(text: str, *, where: str = "--event", order: int = 0) -> Event:
    """`T:ACTION[=ARG]`, e.g. `500:dropout=gyro,3`."""
    head, sep, rest = text.strip().partition(":")
    if not sep or not rest:
        raise TimelineError(f"{where} {text!r}: expected T:ACTION[=ARG], e.g. 20:engage or 300:speed=9.0")
    try:
        t = _number(head.strip(), "time")
    except ValueError as exc:
        raise TimelineError(f"{where} {text!r}: {exc}") from None
    action, eq, arg = rest.strip().partition("=")
    return make_event(t, action.strip(), arg.strip() if eq else None, text=text.strip(), where=where,
                      order=order)


def _event_lines(source: str) -> list[dict[str, int]]:
    """For each `[[event]]` table in order: the line of its header ("") and of each of its keys."""
    out: list[dict[str, int]] = []
    for n, line in enumerate(source.splitlines(), start=1):
        if re.match(r"^\s*\[\[\s*event\s*\]\]\s*(#.*)?$", line):
            out.append({"": n})
        elif re.match(r"^\s*\[", line):
            out.append({"": n, "?": 1})  # another table: not an event (reported by load_timeline)
        elif out and (m := re.match(r"^\s*([A-Za-z0-9_-]+)\s*=", line)):
            out[-1].setdefault(m.group(1), n)
    return [d for d in out if "?" not in d]


def load_timeline(path: str | Path, *, first_order: int = 0) -> list[Event]:
    """The events of a timeline file (TOML, `[[event]]` tables with `t`, `action`, optional `arg`)."""
    p = Path(path)
    try:
        source = p.read_text()
    except (OSError, UnicodeDecodeError) as exc:
        raise TimelineError(f"--timeline {path}: {exc}") from None
    try:
        data = tomllib.loads(source)
    except tomllib.TOMLDecodeError as exc:
        raise TimelineError(f"{path}: not valid TOML: {exc}") from None
    unknown = sorted(set(data) - {"event"})
    if unknown:
        key = unknown[0]
        line = next((n for n, s in enumerate(source.splitlines(), start=1)
                     if re.match(rf"^\s*\[*\s*{re.escape(key)}\b", s)), 0)
        raise TimelineError(f"{path}:{line}: unknown key {key!r} (a timeline holds [[event]] tables)")
    raw_events = data.get("event", [])
    if not isinstance(raw_events, list):
        raise TimelineError(f"{path}: 'event' must be an array of tables ([[event]])")
    tables = _event_lines(source)
    out = []
    for i, raw in enumerate(raw_events):
        lines = tables[i] if i < len(tables) else {"": 0}

        def at(key: str, lines: dict[str, int] = lines) -> str:
            return f"{path}:{lines.get(key, lines[''])}"

        if not isinstance(raw, dict):
            raise TimelineError(f"{at('')}: an event must be a table ([[event]])")
        extra = sorted(set(raw) - {"t", "action", "arg"})
        if extra:
            raise TimelineError(f"{at(extra[0])}: unknown key {extra[0]!r} in [[event]] (t, action, arg)")
        if "t" not in raw or "action" not in raw:
            raise TimelineError(f"{at('')}: [[event]] needs t (simulated seconds) and action")
        t, action, arg = raw["t"], raw["action"], raw.get("arg")
        if isinstance(t, bool) or not isinstance(t, int | float):
            raise TimelineError(f"{at('t')}: t = {t!r} must be a number of seconds")
        if not isinstance(action, str):
            raise TimelineError(f"{at('action')}: action = {action!r} must be a string")
        if arg is not None and not isinstance(arg, str):
            if isinstance(arg, bool) or not isinstance(arg, int | float):
                raise TimelineError(f"{at('arg')}: arg = {arg!r} must be a string or a number")
            arg = repr(float(arg)) if isinstance(arg, float) else str(arg)
        text = f"{t:g}:{action}" + ("" if arg is None else f"={arg}")
        if not math.isfinite(t) or t < 0:
            where = at("t")
        elif action not in ACTIONS or arg is None:
            where = at("action")
        else:
            where = at("arg")
        out.append(make_event(float(t), action, arg, text=text, where=where, order=first_order + i))
    return out


def schedule(events: list[Event]) -> list[Event]:
    """The events in the order they act: by time; at one time the automatic clears first, then the events in
    the order given. A fault with a duration adds its clear at T + duration."""
    full = list(events)
    for e in events:
        d = e.params.get("duration")
        if d is None:
            continue
        if e.action in SENSOR_FAULTS:
            params = {"target": e.params["sensor"], "mode": None}
        elif e.action == "gear-stuck":
            params = {"target": "gear", "mode": "stuck"}
        else:  # gear-slow
            params = {"target": "gear", "mode": "slow"}
        full.append(Event(t=e.t + d, action="clear", params=params, where=e.where, derived=True,
                          text=f"{e.t + d:g}:clear={params['target']} (after {e.text})", order=e.order))
    return sorted(full, key=lambda e: (e.t, 0 if e.derived else 1, e.order))


def collect(event_texts: list[str] | None, timeline: str | None) -> list[Event]:
    """The run's events: the file's, then the `--event`s, scheduled."""
    events: list[Event] = []
    if timeline:
        events.extend(load_timeline(timeline))
    for text in event_texts or []:
        events.append(parse_event(text, order=len(events)))
    return schedule(events)


__all__ = ["ACTIONS", "OPERATOR_ACTIONS", "PLANT_ACTIONS", "SENSORS", "Event", "TimelineError", "collect",
           "load_timeline", "make_event", "parse_event", "schedule"]
