"""The one reader of the event language (`events.vocabulary`): TOML `[[event]]` tables and `T:ACTION[=ARG]`.

Every error names where the event came from: ``FILE:LINE: event[2].sensor: must be one of gyro, ...`` for a
table (tomllib reports no line numbers for keys, so :func:`key_lines` finds them in the text), ``--event
'500:fault=dropout,compass': sensor: must be one of ...`` for the command line. Both syntaxes go through
:func:`check_event`, so an event means the same wherever it is written.
"""

from __future__ import annotations

import dataclasses
import math
import re
from dataclasses import dataclass, field
from typing import Any

from bus.cli_common import UsageError
from bus.nmea0183 import KNOT
from events.vocabulary import (
    ACTIONS,
    ALIASES,
    FAULT_ALIAS_PARAMS,
    FAULT_ALIASES,
    FAULT_PARAMS,
    FAULT_REQUIRED,
    FAULTS,
    GEAR_MODES,
    PRESS_INTERVAL_S,
    SENSOR_FAULTS,
    SENSORS,
    Param,
    operator,
)


class EventError(UsageError):
    """An event that cannot be run; the message names the file and line, or the `--event` text."""


@dataclass
class Event:
    """One timeline entry: at sim time ``t`` (s), do ``action`` (a key of `ACTIONS`) with ``params`` (the
    table's keys and units; ``speed_kn`` is read as ``speed_m_s``)."""

    t: float
    action: str
    params: dict[str, Any] = field(default_factory=dict)
    line: int = 0  # the line of its `t` (or `arg`) in a file; 0 on the command line
    text: str = ""  # as written on the command line, or rendered: "500:fault=dropout,gyro,3"
    where: str = ""  # "--event" or "FILE:LINE"
    derived: bool = False  # the automatic clear of a fault given with a duration
    order: int = 0

    @property
    def operator(self) -> bool:
        return operator(self.action)

    def describe(self) -> str:
        sep = " " if self.where.startswith("--") else ": "
        return f"{self.where}{sep}{self.text!r}"


# --- line numbers of keys ------------------------------------------------------------------------------

_HEADER = re.compile(r"^\s*(\[\[?)\s*([^\]]+?)\s*\]\]?\s*(#.*)?$")
_KEY = re.compile(
    r"^\s*((?:[A-Za-z0-9_-]+|\"[^\"]*\"|'[^']*')(?:\s*\.\s*(?:[A-Za-z0-9_-]+|\"[^\"]*\"|'[^']*'))*)\s*="
)


def _split_dotted(text: str) -> list[str]:
    parts = re.findall(r"\"[^\"]*\"|'[^']*'|[A-Za-z0-9_-]+", text)
    return [p[1:-1] if p[:1] in "\"'" else p for p in parts]


def key_lines(text: str) -> dict[tuple[Any, ...], int]:
    """Map each key path to the 1-based line that defines it.

    Paths are tuples: ``("plant", "model")``; arrays of tables count their entries:
    ``("event", 2, "action")`` is the key ``action`` of the third ``[[event]]``. A table header maps too:
    ``("plant",)``, ``("event", 2)``. Keys inside multi-line arrays or inline tables map to the line of
    the key that holds them.
    """
    lines: dict[tuple[Any, ...], int] = {}
    counters: dict[tuple[Any, ...], int] = {}
    prefix: tuple[Any, ...] = ()
    depth = 0  # open brackets of a multi-line value
    in_string = False
    for number, raw in enumerate(text.splitlines(), start=1):
        line = raw
        if in_string:
            if '"""' in line or "'''" in line:
                in_string = False
            continue
        if depth == 0:
            m = _HEADER.match(line)
            if m and "=" not in m.group(2):
                path = tuple(_split_dotted(m.group(2)))
                if m.group(1) == "[[":
                    idx = counters.get(path, -1) + 1
                    counters[path] = idx
                    prefix = path + (idx,)
                else:
                    prefix = path
                lines.setdefault(prefix, number)
                continue
            k = _KEY.match(line)
            if k:
                path = prefix + tuple(_split_dotted(k.group(1)))
                lines.setdefault(path, number)
                value = line[k.end() :]
                if value.count('"""') == 1 or value.count("'''") == 1:
                    in_string = True
                    continue
                depth += _bracket_balance(value)
        else:
            depth += _bracket_balance(line)
        depth = max(depth, 0)
    return lines


def _bracket_balance(value: str) -> int:
    value = re.sub(r"\"(?:\\.|[^\"\\])*\"|'[^']*'", "", value)
    value = value.split("#", 1)[0]
    return value.count("[") + value.count("{") - value.count("]") - value.count("}")


def parse_time(value: Any) -> float:
    """Seconds from a number (s) or a string: "HH:MM:SS" (three fields), "MM:SS" (two fields: minutes and
    seconds, as on a stopwatch: "25:00" is 25 minutes, never 25 hours), "1h30m", "90s", "2.5h", "10min".
    In the colon forms every field but the first is below 60 and none is negative or empty."""
    if isinstance(value, bool):
        raise ValueError("not a time")
    if isinstance(value, int | float):
        return float(value)
    if not isinstance(value, str):
        raise ValueError("not a time")
    text = value.strip()
    if ":" in text:
        fields = text.split(":")
        if len(fields) > 3:
            raise ValueError("too many fields (HH:MM:SS or MM:SS)")
        if not all(re.fullmatch(r"\d+(?:\.\d+)?", f.strip()) for f in fields):
            raise ValueError(f"cannot read {value!r} as HH:MM:SS or MM:SS")
        parts = [float(p) for p in fields]
        if any(p >= 60.0 for p in parts[1:]):
            raise ValueError(
                f"{value!r}: minutes and seconds must be below 60 (HH:MM:SS, or MM:SS: minutes:seconds)"
            )
        total = 0.0
        for p in parts:
            total = total * 60.0 + p
        return total
    m = re.fullmatch(
        r"(?:(\d+(?:\.\d+)?)h)?\s*(?:(\d+(?:\.\d+)?)min)?\s*(?:(\d+(?:\.\d+)?)m)?\s*"
        r"(?:(\d+(?:\.\d+)?)s)?",
        text,
    )
    if not m or not any(m.groups()):
        raise ValueError(f"cannot read {value!r} as a time")
    h, mi, m2, s = (float(g) if g else 0.0 for g in m.groups())
    return h * 3600.0 + (mi + m2) * 60.0 + s


# --- the checker: one error format per syntax ----------------------------------------------------------


class Checker:
    """Validates values of a TOML document; `fail` builds ``SOURCE:LINE: key.path: message``."""

    def __init__(self, source: str, text: str, error: type[UsageError] = EventError):
        self.source = source
        self.lines = key_lines(text)
        self.error = error

    def line_of(self, path: tuple[Any, ...]) -> int:
        while path:
            if path in self.lines:
                return self.lines[path]
            path = path[:-1]
        return 1

    def name(self, path: tuple[Any, ...]) -> str:
        return ".".join(f"[{p}]" if isinstance(p, int) else str(p) for p in path).replace(".[", "[")

    def fail(self, path: tuple[Any, ...], message: str) -> UsageError:
        return self.error(f"{self.source}:{self.line_of(path)}: {self.name(path)}: {message}")

    def table(self, data: dict[str, Any], path: tuple[Any, ...], key: str) -> dict[str, Any]:
        value = data.get(key, {})
        if not isinstance(value, dict):
            raise self.fail(path + (key,), "must be a table")
        return value

    def unknown(self, data: dict[str, Any], path: tuple[Any, ...], allowed: tuple[str, ...]) -> None:
        for key in data:
            if key not in allowed:
                raise self.fail(path + (key,), f"unknown key (allowed: {', '.join(allowed)})")

    def number(
        self,
        data: dict[str, Any],
        path: tuple[Any, ...],
        key: str,
        default: float | None,
        lo: float | None = None,
        hi: float | None = None,
        required: bool = False,
        hi_open: bool = False,
        lo_open: bool = False,
    ) -> float | None:
        if key not in data:
            if required:
                raise self.fail(path + (key,), "missing (required)")
            return default
        value = data[key]
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise self.fail(path + (key,), f"must be a number (got {value!r})")
        value = float(value)
        if not math.isfinite(value):
            raise self.fail(path + (key,), "must be finite")
        if lo is not None and lo_open and value <= lo:
            raise self.fail(path + (key,), f"must be > {lo:g} (got {value:g})")
        if lo is not None and value < lo:
            raise self.fail(path + (key,), f"must be >= {lo:g} (got {value:g})")
        if hi is not None and hi_open and value >= hi:
            raise self.fail(path + (key,), f"must be < {hi:g} (got {value:g})")
        if hi is not None and value > hi:
            raise self.fail(path + (key,), f"must be <= {hi:g} (got {value:g})")
        return value

    def string(
        self,
        data: dict[str, Any],
        path: tuple[Any, ...],
        key: str,
        default: str | None,
        choices: tuple[str, ...] | None = None,
    ) -> str | None:
        if key not in data:
            return default
        value = data[key]
        if not isinstance(value, str):
            raise self.fail(path + (key,), f"must be a string (got {value!r})")
        if choices is not None and value not in choices:
            raise self.fail(path + (key,), f"must be one of {', '.join(choices)} (got {value!r})")
        return value

    def param(self, data: dict[str, Any], path: tuple[Any, ...], p: Param, required: bool = False) -> None:
        """Check one parameter of the table against its row (kind, range, choices)."""
        req = required or p.required
        if p.kind == "string":
            if req and p.name not in data:
                raise self.fail(path + (p.name,), "missing (required)")
            self.string(data, path, p.name, None, p.choices or None)
            return
        if p.kind == "int" and p.name in data:
            v = data[p.name]
            if isinstance(v, bool) or not isinstance(v, int):
                raise self.fail(path + (p.name,), f"must be a whole number (got {v!r})")
        self.number(data, path, p.name, None, p.lo, p.hi, req, p.hi_open, p.lo_open)


class CliChecker(Checker):
    """The same checks for one `--event` text: ``--event 'TEXT': key: message``."""

    def __init__(self, text: str, where: str = "--event", error: type[UsageError] = EventError):
        self.text = text
        self.where = where
        self.lines = {}
        self.error = error

    def fail(self, path: tuple[Any, ...], message: str) -> UsageError:
        key = ".".join(str(p) for p in path if not isinstance(p, int) and p != "event")
        sep = " " if self.where.startswith("--") else ": "
        return self.error(f"{self.where}{sep}{self.text!r}: " + (f"{key}: " if key else "") + message)


# --- one event -------------------------------------------------------------------------------------------

_SPEED_KEYS = ("speed_m_s", "speed_kn")


def check_event(c: Checker, raw: Any, path: tuple[Any, ...]) -> Event:
    """An event from its table (``t``, ``action`` and the action's keys); errors through ``c.fail``."""
    if not isinstance(raw, dict):
        raise c.fail(path, "must be a table ([[event]])")
    if "t" not in raw:
        raise c.fail(path + ("t",), 'missing (required): the sim time of the event, s or "HH:MM:SS"')
    try:
        t = parse_time(raw["t"])
    except (ValueError, TypeError) as exc:
        raise c.fail(path + ("t",), f"not a time ({exc})") from None
    if not math.isfinite(t):
        raise c.fail(path + ("t",), "must be finite")
    if t < 0:
        raise c.fail(path + ("t",), "must be >= 0")
    names = tuple(ACTIONS)
    action = c.string(raw, path, "action", None, names)
    if action is None:
        raise c.fail(path + ("action",), f"missing (required): one of {', '.join(names)}")
    spec = ACTIONS[action]
    c.unknown(raw, path, ("t", "action") + tuple(p.name for p in spec.params))
    params = {k: v for k, v in raw.items() if k not in ("t", "action")}
    if action in ("fault", "clear"):
        _check_fault(c, raw, path, action)
    else:
        for p in spec.params:
            c.param(raw, path, p)
    if action in ("speed", "stw") and ("speed_m_s" in raw) == ("speed_kn" in raw):
        raise c.fail(path + ("speed_m_s",), "give exactly one of speed_m_s, speed_kn")
    if action in ("speed", "stw", "waypoint"):
        if "speed_m_s" in raw and "speed_kn" in raw:
            raise c.fail(path + ("speed_m_s",), "give one of speed_m_s, speed_kn")
        kn = params.pop("speed_kn", None)
        if kn is not None:
            params["speed_m_s"] = float(kn) * KNOT
        elif "speed_m_s" in params:
            params["speed_m_s"] = float(params["speed_m_s"])
    return Event(t=t, action=action, params=params, line=c.line_of(path + ("t",)))


def _check_fault(c: Checker, raw: dict[str, Any], path: tuple[Any, ...], action: str) -> None:
    spec = ACTIONS[action]
    fault = c.string(raw, path, "fault", None, FAULTS)
    if action == "clear":
        if fault is None and "sensor" not in raw:
            raise c.fail(path + ("fault",), f"missing (required): fault ({', '.join(FAULTS)}) or sensor")
        if fault in SENSOR_FAULTS and "sensor" not in raw:
            raise c.fail(path + ("sensor",), f"missing (required for {fault}): one of {', '.join(SENSORS)}")
        if "sensor" in raw and fault is not None and fault not in SENSOR_FAULTS:
            raise c.fail(path + ("sensor",), f"not used by fault {fault!r}")
        if "mode" in raw and fault != "gear_failure":
            raise c.fail(path + ("mode",), f"not used by fault {fault!r}")
        for p in spec.params:
            c.param(raw, path, p)
        return
    if fault is None:
        raise c.fail(path + ("fault",), f"missing (required): one of {', '.join(FAULTS)}")
    if fault in SENSOR_FAULTS:
        sensor = c.string(raw, path, "sensor", None, SENSORS)
        if sensor is None:
            raise c.fail(path + ("sensor",), f"missing (required for {fault}): one of {', '.join(SENSORS)}")
    for key in raw:
        if key not in ("t", "action", "fault") and key not in FAULT_PARAMS[fault]:
            raise c.fail(path + (key,), f"not used by fault {fault!r}")
    for name in FAULT_PARAMS[fault]:
        p = spec.param(name)
        c.param(raw, path, p, required=name in FAULT_REQUIRED[fault])
    if fault == "gear_failure" and raw.get("mode", "stuck") == "slow" and "value" in raw:
        v = float(raw["value"])
        if not 0.0 < v <= 1.0:
            raise c.fail(path + ("value",), f"the rate factor of a slow gear must be in (0, 1] (got {v:g})")


# --- the command line: T:ACTION[=ARG] --------------------------------------------------------------------


def _cli_value(p: Param, text: str) -> Any:
    if p.kind == "string":
        return text
    if p.kind == "int":
        if not re.fullmatch(r"[+-]?[0-9]+", text):
            raise ValueError(f"{p.name} {text!r} must be a whole number")
        return int(text)
    try:
        return float(text)
    except ValueError:
        raise ValueError(f"{p.name} {text!r} is not a number") from None


def _clear_target(raw: dict[str, Any], token: str) -> None:
    """`clear`'s positional words: a sensor, `gear` (its failures), a fault, a gear mode."""
    if token in SENSORS and "sensor" not in raw:
        raw["sensor"] = token
    elif token in ("gear", "gear_failure") and "fault" not in raw:
        raw["fault"] = "gear_failure"
    elif token in FAULTS and "fault" not in raw:
        raw["fault"] = token
    elif raw.get("fault") == "gear_failure" and "mode" not in raw:
        raw["mode"] = token
    else:
        raise ValueError(f"unknown target {token!r} (choose from {', '.join(SENSORS)}, gear, or a fault: "
                         f"{', '.join(FAULTS)})")


def event_fields(name: str, arg: str | None) -> dict[str, Any]:
    """`ACTION[=ARG]` -> the event's table without `t` (named keys, the table's units); ValueError."""
    raw: dict[str, Any] = {}
    if name in ACTIONS or name in ALIASES:
        action = ALIASES.get(name, name)
        order = [p.name for p in ACTIONS[action].params if p.name != "speed_kn"]
        if action in ("fault", "clear"):
            order = []  # the fault comes first, its own parameters after it
    elif name in FAULT_ALIASES:
        action = "fault"
        fault, *mode = FAULT_ALIASES[name]
        raw["fault"] = fault
        if mode:
            raw["mode"] = mode[0]
        order = list(FAULT_ALIAS_PARAMS.get(name, FAULT_PARAMS[fault]))
    else:
        known = [*ACTIONS, *FAULT_ALIASES]
        raise ValueError(f"unknown action {name!r} (choose from {', '.join(known)})")
    raw["action"] = action
    spec = ACTIONS[action]
    if arg is None:
        return raw
    if not arg.strip():
        raise ValueError(f"{name} needs an argument ({name}=...)")
    positional = 0
    for token in (s.strip() for s in arg.split(",")):
        key, eq, value = token.partition("=")
        if eq:  # by name
            key = key.strip()
            if key not in {p.name for p in spec.params}:
                allowed = ", ".join(p.name for p in spec.params)
                raise ValueError(f"{name} has no parameter {key!r} ({allowed or 'none'})")
            raw[key] = _cli_value(spec.param(key), value.strip())
            continue
        if action == "clear":
            _clear_target(raw, token)
            continue
        if action == "fault" and "fault" not in raw:
            if token not in FAULTS:
                raise ValueError(f"unknown fault {token!r} (choose from {', '.join(FAULTS)})")
            raw["fault"] = token
            order = list(FAULT_PARAMS[token])
            continue
        if positional >= len(order):
            if not order:
                raise ValueError(f"{name} takes no argument")
            n = len(order)
            raise ValueError(f"{name} takes at most {n} value{'s' if n > 1 else ''} ({', '.join(order)})")
        key = order[positional]
        positional += 1
        if token:  # an empty place keeps the default: fault=gear_failure,slow,,20
            raw[key] = _cli_value(spec.param(key), token)
    return raw


def parse_cli(text: str, *, where: str = "--event", order: int = 0,
              error: type[UsageError] = EventError) -> Event:
    """`T:ACTION[=ARG]`, e.g. `500:fault=dropout,gyro,3` (or `500:fault=dropout,sensor=gyro,duration_s=3`)."""
    c = CliChecker(text.strip(), where, error)
    head, sep, rest = text.strip().partition(":")
    if not sep or not rest:
        raise c.fail((), "expected T:ACTION[=ARG], e.g. 20:engage or 300:speed=9.0")
    try:
        t = float(head.strip())
    except ValueError:
        raise c.fail((), f"time {head.strip()!r} is not a number") from None
    name, eq, arg = rest.strip().partition("=")
    try:
        raw = event_fields(name.strip(), arg.strip() if eq else None)
    except ValueError as exc:
        raise c.fail((), str(exc)) from None
    action = raw["action"]
    required = [p.name for p in ACTIONS[action].params if p.required and p.name not in raw]
    if not eq and required:
        raise c.fail((), f"{name.strip()} needs an argument ({name.strip()}=...)")
    ev = check_event(c, {"t": t, **raw}, ("event",))
    ev.text, ev.where, ev.order = text.strip(), where, order
    return ev


def to_cli(e: Event) -> str:
    """The event as `T:ACTION[=ARG]` with named parameters, the fault first (what a log shows; it parses
    back to the same event)."""
    p = dict(e.params)
    fault = p.pop("fault", None)
    named = [f"{k}={v:g}" if isinstance(v, float) else f"{k}={v}" for k, v in p.items()]
    args = ",".join(([str(fault)] if fault is not None else []) + named)
    return f"{e.t:g}:{e.action}" + (f"={args}" if args else "")


def expand_presses(events: list[Event]) -> list[Event]:
    """A `heading_change` with `presses = N` (repeated presses of the change-heading key, `interval_s`
    apart, default PRESS_INTERVAL_S): N events of `delta_deg` each, the first at `t`."""
    out: list[Event] = []
    for e in events:
        if e.action != "heading_change" or ("presses" not in e.params and "interval_s" not in e.params):
            out.append(e)
            continue
        n = int(e.params.get("presses", 1))
        dt = float(e.params.get("interval_s", PRESS_INTERVAL_S))
        for k in range(n):
            out.append(dataclasses.replace(e, t=e.t + k * dt, params={"delta_deg": e.params["delta_deg"]},
                                           text=f"{e.t + k * dt:g}:heading_change={e.params['delta_deg']:g}"
                                           + (f" (press {k + 1} of {n}: {e.text})" if e.text else "")))
    return out


# --- a file of [[event]] tables (`ship-plant run --timeline`) ---------------------------------------------


def load_events(text: str, source: str, *, first_order: int = 0,
                error: type[UsageError] = EventError) -> list[Event]:
    """The events of a TOML document that holds only `[[event]]` tables: each the scenario's keys, or
    `action` with `arg`, the command line's argument (``action = "fault"``, ``arg = "dropout,gyro,3"``)."""
    import tomllib

    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        m = re.search(r"line (\d+)", str(exc))
        raise error(f"{source}:{m.group(1) if m else 1}: not valid TOML: {exc}") from None
    c = Checker(source, text, error)
    c.unknown(data, (), ("event",))
    raw_events = data.get("event", [])
    if not isinstance(raw_events, list):
        raise c.fail(("event",), "must be an array of tables ([[event]])")
    out = []
    for i, raw in enumerate(raw_events):
        path: tuple[Any, ...] = ("event", i)
        if not isinstance(raw, dict):
            raise c.fail(path, "must be a table ([[event]])")
        table = dict(raw)
        line_key = "t"
        if "arg" in table:
            arg = table.pop("arg")
            if isinstance(arg, bool) or not isinstance(arg, str | int | float):
                raise c.fail(path + ("arg",), f"must be a string or a number (got {arg!r})")
            arg = repr(float(arg)) if isinstance(arg, float) else str(arg)
            action = c.string(table, path, "action", None)
            if action is None:
                raise c.fail(path + ("action",), "missing (required)")
            try:
                fields = event_fields(action, arg)
            except ValueError as exc:
                raise c.fail(path + ("arg",), str(exc)) from None
            for k in fields:
                if k != "action":
                    c.lines.setdefault(path + (k,), c.line_of(path + ("arg",)))
            table.update(fields)
            line_key = "arg"
            text_of = f"{raw.get('t')!r}:{action}={arg}" if not isinstance(raw.get("t"), int | float) \
                else f"{raw['t']:g}:{action}={arg}"
        elif isinstance(table.get("action"), str) and table["action"] not in ACTIONS:
            try:  # an old spelling or a fault written as the action
                fields = event_fields(table["action"], None)
            except ValueError:
                fields = {}
            table.update(fields)
            text_of = ""
        else:
            text_of = ""
        ev = check_event(c, table, path)
        ev.line = c.line_of(path + (line_key,))
        ev.where, ev.order = f"{source}:{ev.line}", first_order + i
        ev.text = text_of or to_cli(ev)
        out.append(ev)
    return out


__all__ = ["Checker", "CliChecker", "Event", "EventError", "check_event", "event_fields", "expand_presses",
           "key_lines",
           "load_events", "parse_cli", "parse_time", "to_cli", "GEAR_MODES"]
