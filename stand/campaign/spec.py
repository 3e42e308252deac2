"""Campaign files: base scenarios × a matrix of overrides (or random draws), validated on load.

The format is documented in docs/campaign.md. As for scenarios (`stand/scenario.py`), every error names the
file, the line and the key: ``smoke.toml:9: matrix.sea_state: entry 2: must be an integer sea state 0..9
(got 12)``. A campaign expands into `RunSpec`s, one per stand run; a run's id is a digest of what makes the
run (its scenario's text, its overrides, the duration), so re-running a campaign finds the runs already done
(`stand/campaign/engine.py`), whatever order the file lists them in.
"""

from __future__ import annotations

import copy
import hashlib
import itertools
import json
import random
import re
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from bus.cli_common import UsageError
from bus.nmea0183 import KNOT
from events.parse import Checker, Event, check_event, parse_time
from stand import scenario as S


class CampaignError(UsageError):
    """A campaign file that cannot be run; the message names the file, the line and the key."""


@dataclass(frozen=True)
class Override:
    """One key a campaign may set on every run of a base scenario."""

    kind: str  # "int", "float", "choice", "bank", "gear", "fault", "weather"
    lo: float | None = None
    hi: float | None = None
    choices: tuple[str, ...] = ()
    hi_open: bool = False
    help: str = ""


# the keys of [matrix] and [random] (and of the tables in a matrix entry); docs/campaign.md has this table
OVERRIDES: dict[str, Override] = {
    "seed": Override("int", 0, 2**31 - 1, help="the run's random seed (sea, sensors)"),
    "sea_state": Override("int", 0, 9, help="WMO sea state 0..9 (plant_emulator/sea.py)"),
    "current_kn": Override("float", 0.0, 10.0, help="current, kn"),
    "current_dir_deg": Override("float", 0.0, 360.0, hi_open=True, help="current towards, deg"),
    "wind_m_s": Override("float", 0.0, 60.0, help="wind speed, m/s (default: the sea state's)"),
    "wind_dir_deg": Override("float", 0.0, 360.0, hi_open=True, help="wind from, deg"),
    "law": Override("choice", choices=tuple(S.LAWS), help="control law"),
    "weather": Override("weather", help='the weather setting (yaw deadband): "off" | 1..7 | "auto"'),
    "bank": Override("bank", help="controller bank: paper | linearized | fixed-unom | FILE.toml"),
    "beta": Override("float", 0.1, 10000.0, help="IMC design parameter beta, s"),
    "switching": Override("choice", choices=S.SWITCHING, help="controller switching"),
    "steering": Override("gear", help="steering gear profile (plant_emulator/steering_gear.py)"),
    "core": Override("choice", choices=S.CORES, help="autopilot core: fixed | c | python | twin"),
    "rudder_limit_deg": Override("float", 1.0, 90.0, help="the autopilot's rudder limit, deg"),
    "rot_deg_s": Override("float", 0.01, 5.0, help="the preset rate of turn, deg/s"),
    "fault": Override("fault", help='a fault set of [faults] by name, or "none"'),
}
_TOP = ("name", "description", "scenarios", "duration", "duration_s", "matrix", "random", "faults")
NO_FAULT = "none"


@dataclass
class RunSpec:
    """One run of a campaign: a base scenario with its overrides applied."""

    id: str
    index: int  # the run's place in the campaign's order (results.csv is sorted by it)
    base: str  # the base scenario's name
    params: dict[str, Any]  # the campaign's dimensions for this run (a matrix table's label, or the value)
    scenario: S.Scenario  # ready to run

    def columns(self) -> dict[str, Any]:
        """The run's parameters as results.csv has them: the campaign's dimensions and the effective
        settings a reviewer groups by."""
        sc = self.scenario
        out: dict[str, Any] = {"id": self.id, "scenario": self.base}
        out.update(self.params)
        out.update(
            seed=sc.seed, sea_state=sc.sea_state, law=sc.law, bank=Path(sc.bank).stem if sc.bank else "",
            switching=sc.switching or "hysteresis", current_m_s=round(sc.current_m_s, 4),
            duration_s=sc.duration_s,
        )
        return out


@dataclass
class Campaign:
    name: str
    description: str
    source: str
    text: str
    runs: list[RunSpec] = field(default_factory=list)
    dimensions: list[str] = field(default_factory=list)  # the matrix's and the draws' keys, in file order
    duration_s: float | None = None


def _check_value(c: Checker, key: str, value: Any, path: tuple[Any, ...], faults: dict[str, Any],
                 source: str) -> Any:
    """One override value, checked (and normalised: a bank name resolved)."""
    o = OVERRIDES[key]
    if o.kind == "int":
        if isinstance(value, bool) or not isinstance(value, int) or not o.lo <= value <= o.hi:  # type: ignore[operator]
            what = "an integer sea state 0..9" if key == "sea_state" else f"an integer {o.lo:g}..{o.hi:g}"
            raise c.fail(path, f"must be {what} (got {value!r})")
        return value
    if o.kind == "float":
        if isinstance(value, bool) or not isinstance(value, int | float) or value != value:
            raise c.fail(path, f"must be a number (got {value!r})")
        assert o.lo is not None and o.hi is not None
        if value < o.lo or value > o.hi or (o.hi_open and value >= o.hi):
            bound = f"[{o.lo:g}, {o.hi:g})" if o.hi_open else f"{o.lo:g}..{o.hi:g}"
            raise c.fail(path, f"must be in {bound} (got {value!r})")
        return float(value)
    if o.kind == "weather":
        try:
            return S.check_weather(value)
        except ValueError as exc:
            raise c.fail(path, str(exc)) from None
    if not isinstance(value, str):
        raise c.fail(path, f"must be a string (got {value!r})")
    if o.kind == "choice" and value not in o.choices:
        raise c.fail(path, f"must be one of {', '.join(o.choices)} (got {value!r})")
    if o.kind == "bank":
        try:
            return S.resolve_bank(value, source)
        except UsageError as exc:
            raise c.fail(path, str(exc)) from None
    if o.kind == "gear":
        try:
            S.gear_max_deg("container", value)
        except ValueError as exc:
            raise c.fail(path, str(exc)) from None
    if o.kind == "fault" and value != NO_FAULT and value not in faults:
        known = ", ".join([NO_FAULT, *faults])
        raise c.fail(path, f"no fault set {value!r} in [faults] (known: {known})")
    return value


def _entry(c: Checker, key: str, value: Any, path: tuple[Any, ...], faults: dict[str, Any],
           source: str) -> tuple[Any, dict[str, Any]]:
    """A matrix entry: (its label in results.csv, the overrides it sets)."""
    if isinstance(value, dict):  # a table of several overrides, with an optional `name` (its label)
        sets: dict[str, Any] = {}
        for k, v in value.items():
            if k == "name":
                continue
            if k not in OVERRIDES:
                raise c.fail(path, f"unknown key {k!r} (allowed: name, {', '.join(OVERRIDES)})")
            sets[k] = _check_value(c, k, v, path, faults, source)
        if not sets:
            raise c.fail(path, "an entry table sets nothing")
        label = value.get("name")
        if label is not None and not isinstance(label, str):
            raise c.fail(path, f"name: must be a string (got {label!r})")
        if label is None:
            label = ",".join(f"{k}={Path(v).stem if k == 'bank' else v}" for k, v in sets.items())
        return label, sets
    if key not in OVERRIDES:
        raise c.fail(path, f"unknown key (allowed: {', '.join(OVERRIDES)}; or any name whose entries are "
                           "tables of those keys)")
    v = _check_value(c, key, value, path, faults, source)
    return (Path(v).stem if key == "bank" else v), {key: v}


def _draw(c: Checker, key: str, spec: Any, path: tuple[Any, ...], faults: dict[str, Any],
          source: str) -> Any:
    """A [random] key, checked: a list (a choice among its entries) or {min, max} (uniform)."""
    if key not in OVERRIDES:
        raise c.fail(path, f"unknown key (allowed: runs, seed_draws, {', '.join(OVERRIDES)})")
    if isinstance(spec, list):
        if not spec:
            raise c.fail(path, "an empty list")
        return ("choice", [_entry(c, key, v, path, faults, source) for v in spec])
    if isinstance(spec, dict):
        if set(spec) != {"min", "max"}:
            raise c.fail(path, "must be a list of values or {min = ..., max = ...}")
        o = OVERRIDES[key]
        if o.kind not in ("int", "float"):
            raise c.fail(path, f"{key} takes a list of values, not a range")
        lo = _check_value(c, key, spec["min"], path, faults, source)
        hi = _check_value(c, key, spec["max"], path, faults, source)
        if hi < lo:
            raise c.fail(path, f"max < min ({hi!r} < {lo!r})")
        return ("int" if o.kind == "int" else "float", (lo, hi))
    raise c.fail(path, f"must be a list of values or {{min = ..., max = ...}} (got {spec!r})")


def loads(text: str, source: str = "<string>", duration_s: float | None = None) -> Campaign:
    """Parse, validate and expand a campaign from TOML text; raise CampaignError naming line and key.
    `duration_s` (the command line's --duration) overrides the file's `duration`."""
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        m = re.search(r"line (\d+)", str(exc))
        where = f"{source}:{m.group(1)}" if m else source
        raise CampaignError(f"{where}: not valid TOML: {exc}") from None
    c = Checker(source, text, CampaignError)
    c.unknown(data, (), _TOP)
    name = c.string(data, (), "name", Path(source).stem if source != "<string>" else "campaign") or "campaign"
    description = c.string(data, (), "description", "") or ""
    if "duration" in data and "duration_s" in data:
        raise c.fail(("duration",), "give one of duration, duration_s")
    file_duration: float | None = None
    if "duration" in data:
        try:
            file_duration = parse_time(data["duration"])
        except (ValueError, TypeError) as exc:
            raise c.fail(("duration",), f"not a time ({exc})") from None
    else:
        file_duration = c.number(data, (), "duration_s", None)
    if file_duration is not None and not file_duration > 0:
        raise c.fail(("duration",) if "duration" in data else ("duration_s",), "must be > 0")
    duration = duration_s if duration_s is not None else file_duration

    bases = data.get("scenarios")
    if bases is None:
        raise c.fail(("scenarios",), "missing (required): the base scenarios, shipped names or files")
    if not isinstance(bases, list) or not bases or not all(isinstance(b, str) for b in bases):
        raise c.fail(("scenarios",), f"must be a non-empty list of scenario names or files (got {bases!r})")
    scenarios: list[S.Scenario] = []
    for i, b in enumerate(bases):
        p = Path(b)
        if not p.is_absolute() and source != "<string>" and (Path(source).parent / p).exists():
            p = Path(source).parent / p
        try:
            scenarios.append(S.load(p if p.exists() else S.resolve(b)))
        except UsageError as exc:
            raise c.fail(("scenarios",), f"entry {i}: {exc}") from None

    faults_raw = c.table(data, (), "faults")
    faults: dict[str, list[Event]] = {}
    for fname, events in faults_raw.items():
        if fname == NO_FAULT:
            raise c.fail(("faults", fname), f"{NO_FAULT!r} is the name of no fault")
        if not isinstance(events, list) or not events:
            raise c.fail(("faults", fname), "must be an array of event tables ([[faults.NAME]])")
        faults[fname] = [check_event(c, raw, ("faults", fname, i)) for i, raw in enumerate(events)]

    matrix = c.table(data, (), "matrix")
    dims: list[tuple[str, list[tuple[Any, dict[str, Any]]]]] = []
    for key, values in matrix.items():
        if not isinstance(values, list) or not values:
            raise c.fail(("matrix", key), "must be a non-empty list of values")
        entries = [_entry(c, key, v, ("matrix", key), faults, source) for v in values]
        labels = [json.dumps(lb, sort_keys=True) for lb, _ in entries]
        if len(set(labels)) != len(labels):
            raise c.fail(("matrix", key), "the same entry twice (a run would be made twice)")
        dims.append((key, entries))

    rnd = c.table(data, (), "random")
    draws: list[tuple[str, Any]] = []
    n_draws = 0
    rnd_seed = 0
    if rnd:
        n = rnd.get("runs")
        if isinstance(n, bool) or not isinstance(n, int) or not 1 <= n <= 100000:
            raise c.fail(("random", "runs"), f"must be an integer 1..100000: draws per base run (got {n!r})")
        n_draws = n
        s = rnd.get("seed_draws", 0)
        if isinstance(s, bool) or not isinstance(s, int) or s < 0:
            raise c.fail(("random", "seed_draws"), f"must be a non-negative integer (got {s!r})")
        rnd_seed = s
        for key, spec in rnd.items():
            if key in ("runs", "seed_draws"):
                continue
            if key in matrix:
                raise c.fail(("random", key), "already a [matrix] key")
            draws.append((key, _draw(c, key, spec, ("random", key), faults, source)))
        if not draws:
            raise c.fail(("random",), "draws nothing: add a key (e.g. seed = {min = 1, max = 1000})")

    camp = Campaign(name, description, source, text, duration_s=duration,
                    dimensions=[k for k, _ in dims] + [k for k, _ in draws])
    rng = random.Random(rnd_seed)
    combos = list(itertools.product(*[entries for _, entries in dims])) if dims else [()]
    seen: dict[str, int] = {}
    for base in scenarios:
        for combo in combos:
            for _ in range(max(n_draws, 1)):
                params: dict[str, Any] = {}
                sets: dict[str, Any] = {}
                for (key, _), (label, values) in zip(dims, combo, strict=True):
                    params[key] = label
                    sets.update(values)
                for key, (how, arg) in draws if n_draws else ():
                    if how == "choice":
                        label, values = arg[rng.randrange(len(arg))]
                    elif how == "int":
                        label = rng.randint(arg[0], arg[1])
                        values = {key: label}
                    else:
                        label = round(rng.uniform(arg[0], arg[1]), 6)
                        values = {key: label}
                    params[key] = label
                    sets.update(values)
                sc = apply(base, sets, faults, duration)
                rid = run_id(base, sets, faults, duration)
                if rid in seen:
                    continue  # the same run drawn twice: made once
                seen[rid] = len(camp.runs)
                camp.runs.append(RunSpec(rid, len(camp.runs), base.name, params, sc))
    return camp


def apply(base: S.Scenario, sets: dict[str, Any], faults: dict[str, list[Event]],
          duration_s: float | None) -> S.Scenario:
    """A copy of the base scenario with the overrides set (the faults' events added; with a duration,
    the events after it left out)."""
    sc = copy.deepcopy(base)
    for key, v in sets.items():
        if key == "current_kn":
            sc.current_m_s = v * KNOT
        elif key == "fault":
            if v != NO_FAULT:
                sc.events = sorted([*sc.events, *copy.deepcopy(faults[v])], key=lambda e: e.t)
        elif key == "rudder_limit_deg":
            problem = S.check_rudder_limit(v, sc.gear_max_deg)
            if problem:
                raise CampaignError(f"{base.source}: rudder_limit_deg {problem}")
            sc.rudder_limit_deg = v
        else:
            setattr(sc, key, v)
    if duration_s is not None:
        sc.duration_s = duration_s
        sc.events = [e for e in sc.events if e.t <= duration_s]
    return sc


def run_id(base: S.Scenario, sets: dict[str, Any], faults: dict[str, list[Event]],
           duration_s: float | None) -> str:
    """The run's id: its base scenario's name and a digest of what makes the run."""
    what = {
        "scenario": base.text,
        "sets": {k: (Path(v).name if k == "bank" else v) for k, v in sorted(sets.items())},
        "faults": [[e.t, e.action, e.params] for e in faults.get(sets.get("fault", NO_FAULT), [])],
        "duration_s": duration_s,
    }
    digest = hashlib.sha1(json.dumps(what, sort_keys=True, default=str).encode()).hexdigest()[:10]
    return f"{base.name}-{digest}"


def shipped_dir() -> Path:
    return Path(__file__).resolve().parents[1] / "campaigns"


def shipped() -> list[Path]:
    return sorted(shipped_dir().glob("*.toml"))


def resolve(name: str) -> Path:
    """A path, or the name of a shipped campaign ("smoke", "seaways.toml")."""
    p = Path(name)
    if p.is_file():
        return p
    found = S.find_shipped(name, shipped_dir())
    if found is not None:
        return found
    raise CampaignError(
        f"{name}: no such campaign file (shipped: {', '.join(s.stem for s in shipped()) or 'none'})"
    )


def load(path: str | Path, duration_s: float | None = None) -> Campaign:
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise CampaignError(f"{p}: no such campaign file") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise CampaignError(f"{p}: cannot read ({exc})") from None
    return loads(text, str(p), duration_s)
