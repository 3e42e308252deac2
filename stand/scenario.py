"""Scenario files: a TOML description of one stand run, validated on load.

The format is documented in docs/stand.md. Every error names the file, the line and the key, e.g.
``crossing.toml:12: plant.model: must be one of container, paper (got 'tanker')``. tomllib reports no line
numbers for keys, so :func:`events.parse.key_lines` finds them in the text itself (tables, arrays of tables,
dotted keys). The `[[event]]` tables are the event language of `events/` (docs/events.md), read by
`events.parse.check_event`, as `ship-plant run --event / --timeline` reads them.
"""

from __future__ import annotations

import math
import re
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from bus.cli_common import UsageError
from bus.nmea0183 import KNOT
from events.parse import Checker, Event, check_event, expand_presses, key_lines, parse_time
from events.vocabulary import ACTIONS as VOCABULARY
from events.vocabulary import BUS_FAULTS, FAULTS, OTHER_FAULTS, SENSOR_FAULTS, SENSORS
from firmware.c_core import CORES as C_CORES
from firmware.settings import LAW_NAMES

PLANTS = ("container", "paper")
CLOCKS = ("lockstep", "realtime")
#: `[sea] wave_model`: the plant's wave yaw (`plant_emulator.sea.WAVE_MODELS`, the first the default)
WAVE_MODELS = ("resonator", "gauss-markov")
WIRINGS = ("n0183", "n2k")
ACTIONS = tuple(VOCABULARY)  # the timeline's actions: events/vocabulary.py (docs/events.md)
# plain: the paper's rule (no hysteresis, no dwell, no bumpless transfer); hysteresis: the firmware's default
SWITCHING = ("plain", "hysteresis")
LAWS = LAW_NAMES  # the autopilot's control law (firmware Settings.law 0 / 1); planned: the default
# fixed: the integer core, C when it builds (default) | c | python | twin: the float twin (firmware/c_core.py)
CORES = C_CORES
# the autopilot's yaw deadband (firmware Settings.weather): off (0), 1..7 manual levels of 0.25 deg, auto (8:
# the sea law; the default since seaway, as the firmware's); the scenario key takes "off", an integer 1..7 or
# "auto"
WEATHER = ("off", "1", "2", "3", "4", "5", "6", "7", "auto")


MODES = ("heading", "track")  #: `[route] mode`: the officer's headings, or the plotter's track (NAV)
PLOTTER_WIRINGS = ("n2k", "n0183", "both")  #: `[bus] plotter`


class ScenarioError(UsageError):
    """A scenario file that cannot be run; the message names the file, the line and the key."""


# --- the scenario ---------------------------------------------------------------------------------------


@dataclass
class Scenario:
    name: str = "scenario"
    description: str = ""
    duration_s: float | None = None  # None: until the route's last waypoint (a route is then required)
    seed: int = 1
    plant: str = "container"
    steering: str = "default"
    bank: str = "linearized"
    beta: float | None = None
    switching: str | None = None
    rudder_limit_deg: float | None = None  # None: the steering gear's maximum angle (gear_max_deg)
    rot_deg_s: float | None = None  # the preset rate of turn (settings.eeprom); None: the firmware's default
    core: str = "fixed"
    law: str = "planned"  # paper: the paper's PID; planned: the planned turn (the firmware's default)
    weather: str = "auto"  # the yaw deadband: one of WEATHER (off, "1".."7", auto: the sea law, the default)
    wiring: str = "n0183"
    panel: str = "n2k"  # the bridge panel's commands: n2k (127237, 65301) or n0183 (HTC, ACN)
    can: str | None = None
    nmea: str | None = None
    clock: str = "lockstep"
    h: float = 0.1
    ts: float = 0.1
    sea_state: int = 0
    current_m_s: float = 0.0
    current_dir_deg: float = 0.0
    wind_m_s: float | None = None  # None: the wind of the sea state (plant_emulator.sea.SEA_STATES)
    wind_dir_deg: float = 0.0
    wave_model: str = "resonator"  # the plant's wave yaw: resonator | gauss-markov (the sea before issue 12)
    initial: dict[str, float] = field(default_factory=dict)  # lat, lon, heading_deg, speed_m_s
    route: str | None = None  # a named route ("crossing") or None
    waypoints: list[dict[str, Any]] = field(default_factory=list)  # lat, lon, name, speed_m_s
    arrival_radius_m: float = 2000.0
    speed_profile: str = "paper"  # for a named route: "paper" (all four controllers) or "constant"
    duration_scale: float = 1.0
    leg: int | None = None  # one leg of the crossing only (1..3)
    # track control (issue 19): "heading" (the officer's navigator orders headings) or "track" (the chart
    # plotter holds the route and the autopilot follows its track in NAV mode)
    mode: str = "heading"
    turn_radius_m: float | None = None  # track mode: the set radius of the turns (the panel's preset radius)
    plotter: str = "n2k"  # track mode: the plotter's wiring, n2k | n0183 | both
    record_every_s: float = 1.0
    logs: str = "gz"  # the run folder's bus logs (no scenario key; `--logs gz|plain`): bus.logfiles
    log_every: int = 1  # the bus logs keep every N-th tick (no scenario key; `--log-every N`)
    events: list[Event] = field(default_factory=list)
    source: str = "<string>"
    text: str = ""
    # node: the Python firmware node | pil: the firmware in C on QEMU's Cortex-M4 (no scenario key;
    # `--autopilot pil`: stand.rig.StandConfig.autopilot)
    autopilot: str = "node"
    # `[plant] wind_instrument = true`: a masthead wind instrument on the bus (130306 apparent wind;
    # plant_emulator.sensors.WindInstrument); `stand trials` writes it
    wind_instrument: bool = False

    @property
    def gear_max_deg(self) -> float:
        """The maximum angle of the scenario's steering gear (its stops), deg."""
        return gear_max_deg(self.plant, self.steering)

    @property
    def autopilot_rudder_limit_deg(self) -> float:
        """The autopilot's rudder limit for this run: the scenario's, else the gear's stops."""
        return self.rudder_limit_deg if self.rudder_limit_deg is not None else self.gear_max_deg

    @property
    def has_route(self) -> bool:
        return (
            self.route is not None or bool(self.waypoints) or any(e.action == "waypoint" for e in self.events)
        )


class _Checker(Checker):
    """The scenario's checks (events.parse.Checker) raising ScenarioError."""

    def __init__(self, source: str, text: str):
        super().__init__(source, text, ScenarioError)


_TOP = (
    "name",
    "description",
    "duration",
    "duration_s",
    "seed",
    "plant",
    "autopilot",
    "bus",
    "clock",
    "sea",
    "initial",
    "route",
    "record",
    "event",
)


def loads(text: str, source: str = "<string>") -> Scenario:
    """Parse and validate a scenario from TOML text; raise ScenarioError naming line and key."""
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        m = re.search(r"line (\d+)", str(exc))
        if m:
            where = f"{source}:{m.group(1)}"
        elif "end of document" in str(exc):
            where = f"{source}:{max(len(text.splitlines()), 1)}"
        else:
            where = source
        raise ScenarioError(f"{where}: not valid TOML: {exc}") from None
    c = _Checker(source, text)
    c.unknown(data, (), _TOP)
    sc = Scenario(source=source, text=text)
    sc.name = c.string(data, (), "name", Path(source).stem if source != "<string>" else "scenario") or ""
    sc.description = c.string(data, (), "description", "") or ""
    if "duration" in data and "duration_s" in data:
        raise c.fail(("duration",), "give one of duration, duration_s")
    if "duration" in data:
        try:
            sc.duration_s = parse_time(data["duration"])
        except (ValueError, TypeError) as exc:
            raise c.fail(("duration",), f"not a time ({exc})") from None
    else:
        sc.duration_s = c.number(data, (), "duration_s", None, 0.0)
    if sc.duration_s is not None and sc.duration_s <= 0:
        raise c.fail(("duration_s",), "must be > 0")
    seed = data.get("seed", 1)
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise c.fail(("seed",), f"must be a non-negative integer (got {seed!r})")
    sc.seed = seed

    plant = c.table(data, (), "plant")
    c.unknown(plant, ("plant",), ("model", "steering", "wind_instrument"))
    sc.plant = c.string(plant, ("plant",), "model", "container", PLANTS) or "container"
    sc.steering = c.string(plant, ("plant",), "steering", "default") or "default"
    wi = plant.get("wind_instrument", False)
    if not isinstance(wi, bool):
        raise c.fail(("plant", "wind_instrument"), f"must be true or false (got {wi!r})")
    sc.wind_instrument = wi

    ap = c.table(data, (), "autopilot")
    c.unknown(ap, ("autopilot",),
              ("bank", "beta", "switching", "rudder_limit_deg", "rot_deg_s", "core", "law", "weather"))
    sc.bank = c.string(ap, ("autopilot",), "bank", "paper" if sc.plant == "paper" else "linearized") or ""
    sc.beta = c.number(ap, ("autopilot",), "beta", None, 0.1, 10000.0)
    sc.switching = c.string(ap, ("autopilot",), "switching", None, SWITCHING)
    sc.core = c.string(ap, ("autopilot",), "core", "fixed", CORES) or "fixed"
    sc.law = c.string(ap, ("autopilot",), "law", "planned", LAWS) or "planned"
    if "weather" in ap:
        try:
            sc.weather = check_weather(ap["weather"])
        except ValueError as exc:
            raise c.fail(("autopilot", "weather"), str(exc)) from None
    try:
        gear_max = sc.gear_max_deg
    except ValueError as exc:
        raise c.fail(("plant", "steering"), str(exc)) from None
    limit = c.number(ap, ("autopilot",), "rudder_limit_deg", None)
    if limit is not None:
        problem = check_rudder_limit(limit, gear_max)
        if problem:
            raise c.fail(("autopilot", "rudder_limit_deg"), problem)
    sc.rudder_limit_deg = limit
    sc.rot_deg_s = c.number(ap, ("autopilot",), "rot_deg_s", None, 0.01, 5.0)
    try:
        sc.bank = resolve_bank(sc.bank, source)
    except ScenarioError as exc:
        raise c.fail(("autopilot", "bank"), str(exc)) from None

    bus = c.table(data, (), "bus")
    c.unknown(bus, ("bus",), ("wiring", "panel", "can", "nmea", "plotter"))
    sc.plotter = c.string(bus, ("bus",), "plotter", "n2k", PLOTTER_WIRINGS) or "n2k"
    sc.wiring = c.string(bus, ("bus",), "wiring", "n0183", WIRINGS) or "n0183"
    sc.panel = c.string(bus, ("bus",), "panel", "n2k", WIRINGS) or "n2k"
    sc.can = c.string(bus, ("bus",), "can", None)
    sc.nmea = c.string(bus, ("bus",), "nmea", None)
    for key in ("can", "nmea"):
        spec = getattr(sc, key)
        if spec is not None and not re.fullmatch(r"[a-z0-9-]+(:.*)?", spec):
            raise c.fail(("bus", key), f"not a transport spec (got {spec!r})")

    clock = c.table(data, (), "clock")
    c.unknown(clock, ("clock",), ("mode", "h", "ts"))
    sc.clock = c.string(clock, ("clock",), "mode", "lockstep", CLOCKS) or "lockstep"
    sc.h = c.number(clock, ("clock",), "h", 0.1, 0.001, 1.0) or 0.1
    sc.ts = c.number(clock, ("clock",), "ts", 0.1, 0.01, 1.0) or 0.1

    sea = c.table(data, (), "sea")
    c.unknown(
        sea, ("sea",),
        ("state", "current_m_s", "current_kn", "current_dir_deg", "wind_m_s", "wind_dir_deg", "wave_model"),
    )
    state = sea.get("state", 0)
    if isinstance(state, bool) or not isinstance(state, int) or not 0 <= state <= 9:
        raise c.fail(("sea", "state"), f"must be an integer sea state 0..9 (got {state!r})")
    sc.sea_state = state
    if "current_m_s" in sea and "current_kn" in sea:
        raise c.fail(("sea", "current_kn"), "give one of current_m_s, current_kn")
    kn = c.number(sea, ("sea",), "current_kn", None, 0.0, 10.0)
    sc.current_m_s = (
        kn * KNOT if kn is not None else c.number(sea, ("sea",), "current_m_s", 0.0, 0.0, 5.0) or 0.0
    )
    sc.current_dir_deg = c.number(sea, ("sea",), "current_dir_deg", 0.0, 0.0, 360.0, hi_open=True) or 0.0
    sc.wind_m_s = c.number(sea, ("sea",), "wind_m_s", None, 0.0, 60.0)
    sc.wind_dir_deg = c.number(sea, ("sea",), "wind_dir_deg", 0.0, 0.0, 360.0, hi_open=True) or 0.0
    sc.wave_model = c.string(sea, ("sea",), "wave_model", "resonator", WAVE_MODELS) or "resonator"

    ini = c.table(data, (), "initial")
    c.unknown(ini, ("initial",), ("lat", "lon", "heading_deg", "speed_m_s", "speed_kn"))
    for key, lo, hi in (
        ("lat", -85.0, 85.0),
        ("lon", -180.0, 180.0),
        ("heading_deg", 0.0, 360.0),
        ("speed_m_s", 0.0, 20.0),
        ("speed_kn", 0.0, 40.0),
    ):
        v = c.number(ini, ("initial",), key, None, lo, hi, hi_open=key == "heading_deg")  # [0, 360)
        if v is not None:
            sc.initial[key] = v
    if "speed_kn" in sc.initial:
        if "speed_m_s" in sc.initial:
            raise c.fail(("initial", "speed_kn"), "give one of speed_m_s, speed_kn")
        sc.initial["speed_m_s"] = sc.initial.pop("speed_kn") * KNOT

    route = c.table(data, (), "route")
    c.unknown(
        route, ("route",), ("name", "waypoints", "arrival_radius_m", "speed_profile", "duration_scale", "leg",
                            "mode", "turn_radius_m")
    )
    sc.mode = c.string(route, ("route",), "mode", "heading", MODES) or "heading"
    sc.turn_radius_m = c.number(route, ("route",), "turn_radius_m", None, 50.0, 30000.0)
    sc.route = c.string(route, ("route",), "name", None, ("crossing",))
    sc.arrival_radius_m = c.number(route, ("route",), "arrival_radius_m", 2000.0, 10.0, 50000.0) or 2000.0
    sc.speed_profile = c.string(route, ("route",), "speed_profile", "paper", ("paper", "constant")) or "paper"
    sc.duration_scale = c.number(route, ("route",), "duration_scale", 1.0, 0.001, 1.0) or 1.0
    leg = route.get("leg")
    if leg is not None and (isinstance(leg, bool) or not isinstance(leg, int) or not 1 <= leg <= 3):
        raise c.fail(("route", "leg"), f"must be 1, 2 or 3 (one leg of the crossing; got {leg!r})")
    sc.leg = leg
    wps = route.get("waypoints", [])
    if not isinstance(wps, list):
        raise c.fail(("route", "waypoints"), "must be an array of [lat, lon] or {lat, lon, name, speed_kn}")
    for i, wp in enumerate(wps):
        wp_path = ("route", "waypoints")
        if isinstance(wp, list) and len(wp) == 2 and all(isinstance(x, int | float) for x in wp):
            wp = {"lat": wp[0], "lon": wp[1]}
        if not isinstance(wp, dict):
            raise c.fail(wp_path, f"entry {i}: must be [lat, lon] or {{lat, lon, ...}}")
        for key in wp:
            if key not in ("lat", "lon", "name", "speed_kn", "speed_m_s"):
                raise c.fail(wp_path, f"entry {i}: unknown key {key!r}")
        entry: dict[str, Any] = {}
        for key, lo, hi in (("lat", -85.0, 85.0), ("lon", -180.0, 180.0)):
            v = wp.get(key)
            if isinstance(v, bool) or not isinstance(v, int | float) or not lo <= v <= hi:
                raise c.fail(wp_path, f"entry {i}: {key} must be a number in {lo:g}..{hi:g} (got {v!r})")
            entry[key] = float(v)
        if "name" in wp:
            entry["name"] = str(wp["name"])
        if "speed_kn" in wp:
            entry["speed_m_s"] = float(wp["speed_kn"]) * KNOT
        elif "speed_m_s" in wp:
            entry["speed_m_s"] = float(wp["speed_m_s"])
        sc.waypoints.append(entry)

    rec = c.table(data, (), "record")
    c.unknown(rec, ("record",), ("every_s",))
    sc.record_every_s = c.number(rec, ("record",), "every_s", 1.0, 0.01, 3600.0) or 1.0

    events = data.get("event", [])
    if not isinstance(events, list):
        raise c.fail(("event",), "must be an array of tables ([[event]])")
    sc.events = expand_presses([check_event(c, raw, ("event", i)) for i, raw in enumerate(events)])
    sc.events.sort(key=lambda e: e.t)  # stable: same-time events keep their file order
    if sc.duration_s is None and not sc.has_route:
        raise c.fail(("duration_s",), "missing (required unless a route gives the end of the run)")
    if sc.duration_s is not None:
        for e in sc.events:
            if e.t > sc.duration_s:
                raise ScenarioError(
                    f"{source}:{e.line}: event t={e.t:g} s is after the end of the run "
                    f"(duration {sc.duration_s:g} s)"
                )
    return sc


def _gear_profile(plant: str, steering: str = "default") -> Any:
    """The steering gear's profile: the named one, or the plant's default gear."""
    from plant_emulator.plant import DEFAULT_STEERING
    from plant_emulator.steering_gear import get_profile

    return get_profile(DEFAULT_STEERING.get(plant, "mss") if steering in ("default", "", None) else steering)


def gear_rate_deg_s(plant: str, steering: str = "default") -> float:
    """The steering gear's rate, deg/s: the named profile, or the plant's default gear."""
    return math.degrees(_gear_profile(plant, steering).max_rate)


def gear_max_deg(plant: str, steering: str = "default") -> float:
    """The steering gear's maximum angle, deg: the named profile, or the plant's default gear."""
    return math.degrees(_gear_profile(plant, steering).max_angle)


RUDDER_LIMIT_MIN_DEG = 1.0  # the firmware clamps a smaller limit to 1 deg (firmware/core/io.py)


def check_weather(value: Any) -> str:
    """The weather setting's name (one of WEATHER) from a scenario, campaign or command-line value: "off",
    an integer 1..7 (or its digit) or "auto"; ValueError with the reason otherwise."""
    if isinstance(value, int) and not isinstance(value, bool) and 1 <= value <= 7:
        return str(value)
    if isinstance(value, str) and value in WEATHER:
        return value
    raise ValueError(f'must be "off", an integer 1..7 or "auto" (got {value!r})')


def weather_setting(name: str) -> int:
    """The firmware's Settings.weather for a weather name: off 0, 1..7, auto 8."""
    return WEATHER.index(name)


def weather_value(name: str) -> int | str:
    """A weather name as the scenario file writes it: "off", "auto" or the integer 1..7."""
    return int(name) if name.isdigit() else name


def check_rudder_limit(limit_deg: float, gear_max: float) -> str | None:
    """Why an autopilot rudder limit cannot be used with this gear (None: it can)."""
    if not limit_deg > 0:
        return f"must be > 0 deg (got {limit_deg:g})"
    if limit_deg < RUDDER_LIMIT_MIN_DEG:
        return f"must be >= {RUDDER_LIMIT_MIN_DEG:g} deg, the autopilot's smallest limit (got {limit_deg:g})"
    if limit_deg > gear_max + 1e-9:
        return f"must be <= {gear_max:g} deg, the steering gear's maximum angle (got {limit_deg:g})"
    return None


def load(path: str | Path) -> Scenario:
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise ScenarioError(f"{p}: no such scenario file") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise ScenarioError(f"{p}: cannot read ({exc})") from None
    return loads(text, str(p))


def banks_dir() -> Path:
    return Path(__file__).with_name("banks")


def resolve_bank(name: str, source: str = "<string>") -> str:
    """``paper``, ``linearized``, a shipped bank (``fixed-unom``, stand/banks/) or a bank TOML file (relative
    to the scenario file, else to the working directory)."""
    if name in ("paper", "linearized"):
        return name
    shipped_bank = banks_dir() / (name if name.endswith(".toml") else f"{name}.toml")
    if shipped_bank.exists():
        return str(shipped_bank)
    if name.endswith(".toml"):
        p = Path(name)
        if not p.is_absolute() and source != "<string>":
            cand = Path(source).parent / p
            if cand.exists():
                return str(cand)
        if p.exists():
            return str(p)
        raise ScenarioError(f"no such bank file {name!r}")
    raise ScenarioError(
        f"unknown bank {name!r} (paper, linearized, "
        f"{', '.join(b.stem for b in sorted(banks_dir().glob('*.toml')))} or a FILE.toml)"
    )


def shipped_dir() -> Path:
    return Path(__file__).with_name("scenarios")


def shipped() -> list[Path]:
    return sorted(shipped_dir().glob("*.toml"))


def find_shipped(name: str, folder: Path) -> Path | None:
    """The shipped TOML file ``name`` or ``name.toml`` in ``folder`` (scenarios, campaigns), or None."""
    for cand in (folder / name, folder / f"{name}.toml"):
        if cand.is_file():
            return cand
    return None


def resolve(name: str) -> Path:
    """A path, or the name of a shipped scenario ("crossing", "fault-gyro-dropout.toml")."""
    p = Path(name)
    if p.exists():
        return p
    found = find_shipped(name, shipped_dir())
    if found is not None:
        return found
    raise ScenarioError(
        f"{name}: no such scenario file (shipped: {', '.join(s.stem for s in shipped()) or 'none'})"
    )


# --- writing a scenario back (the run folder's scenario.toml: "as run, seed included") -------------------


def dumps(s: Scenario) -> str:
    """The scenario as TOML in the documented format; ``loads(dumps(s))`` gives the same run.

    Written with tomli-w (a TOML writer), so that any string (a multi-line description, quotes,
    backslashes, control characters) and any float (nan) stay valid TOML."""
    import tomli_w

    doc: dict[str, Any] = {"name": s.name}
    if s.description:
        doc["description"] = s.description
    if s.duration_s is not None:
        doc["duration_s"] = float(s.duration_s)
    doc["seed"] = s.seed

    def table(name: str, items: dict[str, Any]) -> None:
        items = {k: v for k, v in items.items() if v is not None}
        if items:
            doc[name] = items

    table("plant", {"model": s.plant, "steering": s.steering, "wind_instrument": s.wind_instrument or None})
    table(
        "autopilot",
        {
            "bank": s.bank,
            "beta": s.beta,
            "switching": s.switching,
            "rudder_limit_deg": s.rudder_limit_deg,
            "rot_deg_s": s.rot_deg_s,
            # the twin only: c and python are builds of the one integer core (bit-exact: the same run
            # folder), the default picks one; metrics.json's core_build says which stepped
            "core": s.core if s.core == "twin" else None,
            "law": s.law if s.law != "planned" else None,
            "weather": weather_value(s.weather) if s.weather != "auto" else None,
        },
    )
    table("bus", {"wiring": s.wiring, "panel": s.panel if s.panel != "n2k" else None, "can": s.can,
                  "nmea": s.nmea, "plotter": s.plotter if s.plotter != "n2k" else None})
    table("clock", {"mode": s.clock, "h": s.h, "ts": s.ts})
    table(
        "sea",
        {
            "state": s.sea_state,
            "current_m_s": s.current_m_s,
            "current_dir_deg": s.current_dir_deg,
            "wind_m_s": s.wind_m_s,
            "wind_dir_deg": s.wind_dir_deg,
            "wave_model": s.wave_model if s.wave_model != "resonator" else None,
        },
    )
    table("initial", dict(s.initial))
    if s.route or s.waypoints:
        table(
            "route",
            {
                "name": s.route,
                "waypoints": s.waypoints or None,
                "arrival_radius_m": s.arrival_radius_m,
                "speed_profile": s.speed_profile,
                "duration_scale": s.duration_scale if s.duration_scale != 1.0 else None,
                "leg": s.leg,
                "mode": s.mode if s.mode != "heading" else None,
                "turn_radius_m": s.turn_radius_m,
            },
        )
    table("record", {"every_s": s.record_every_s})
    source = s.source.replace("\n", " ").replace("\r", " ")
    out = [f"# scenario as run (from {source})", tomli_w.dumps(doc).rstrip("\n")]
    for e in s.events:  # one [[event]] table each, as in the documented format
        ev = {"t": float(e.t), "action": e.action, **e.params}
        plain = {k: v for k, v in ev.items() if not isinstance(v, dict)}
        sub = {k: v for k, v in ev.items() if isinstance(v, dict)}
        out += ["", "[[event]]", tomli_w.dumps(plain).rstrip("\n")]
        if sub:  # [event.KEY]: a sub-table of this (the last) event
            out.append(tomli_w.dumps({"event": sub}).rstrip("\n"))
    return "\n".join(out) + "\n"


__all__ = ["ACTIONS", "BUS_FAULTS", "CLOCKS", "CORES", "FAULTS", "OTHER_FAULTS", "PLANTS", "SENSORS",
           "SENSOR_FAULTS", "SWITCHING", "WIRINGS", "Event", "Scenario", "ScenarioError", "dumps",
           "key_lines", "load", "loads", "parse_time", "resolve", "resolve_bank", "shipped"]
