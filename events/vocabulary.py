"""The event vocabulary: every action a timeline can hold, its parameters and their units (one table).

A stand scenario's `[[event]]` tables (`stand/scenario.py`), `ship-plant run --event T:ACTION[=ARG]` and its
`--timeline FILE` (`plant_emulator/timeline.py`) all speak this language; `events.parse` reads it. Units are
the people's units of the docs: angles in degrees, speeds in m/s (or knots where a `*_kn` key says so),
times in seconds; the code that acts on an event converts to SI once, where it acts.

On the command line the parameters of an action are given positionally in the order of `Param.cli`
(`40:heading=30`, `500:fault=dropout,gyro,3`) or by name (`500:fault=dropout,sensor=gyro,duration_s=3`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

SENSORS = ("gyro", "log", "gnss", "rudder")
SENSOR_FAULTS = ("dropout", "freeze", "spike", "nan")
BUS_FAULTS = ("loss", "delay", "duplicate", "reorder")
OTHER_FAULTS = ("node_restart", "gear_failure")
FAULTS = SENSOR_FAULTS + BUS_FAULTS + OTHER_FAULTS
GEAR_MODES = ("stuck", "slow", "offset")  # plant_emulator.steering_gear.FAILURES (a test compares them)
NODES = ("autopilot", "plant")
DIRECTIONS = ("short", "port", "starboard")  # the `heading` action's `dir`

# a spike's magnitude: the one measured quantity of each sensor it offsets, and its unit
SPIKE_UNITS = {"gyro": ("heading", "deg"), "rudder": ("angle", "deg"), "log": ("stw", "m/s"),
               "gnss": ("lat", "m north")}

_SPIKE_SCALE = {"deg": math.pi / 180.0, "m/s": 1.0, "m north": 1 / 111_120.0}


def spike_si(sensor: str, magnitude: float) -> dict[str, float]:
    """A spike's magnitude in the language's units as the sensor's SI offset, e.g. gyro 30 -> heading rad."""
    key, unit = SPIKE_UNITS[sensor]
    return {key: float(magnitude) * _SPIKE_SCALE[unit]}


# who acts on an action: the bridge panel (over the bus), the engine telegraph and the plant's failure API
# (on the plant directly), the navigator (a stand's route), the stand (its bus and its nodes)
PANEL, ENGINE, PLANT, NAVIGATOR, STAND = "panel", "engine", "plant", "navigator", "stand"


@dataclass(frozen=True)
class Param:
    """One parameter: its key, unit, kind (`number`, `int`, `string`), range and choices."""

    name: str
    unit: str = ""
    kind: str = "number"
    lo: float | None = None
    hi: float | None = None
    hi_open: bool = False  # the range is [lo, hi)
    lo_open: bool = False  # the range is (lo, hi]
    choices: tuple[str, ...] = ()
    required: bool = False
    what: str = ""


@dataclass(frozen=True)
class Action:
    """One action: its name, its parameters (in command-line order), who acts on it, what it does."""

    name: str
    params: tuple[Param, ...]
    acts_on: str
    what: str

    def param(self, name: str) -> Param:
        return next(p for p in self.params if p.name == name)


PRESS_INTERVAL_S = 5.0  # heading_change: the time between repeated presses unless interval_s says

_HEADING = Param("heading_deg", "deg", lo=0.0, hi=360.0, hi_open=True, what="true heading, clockwise from N")
_DURATION = Param("duration_s", "s", lo=0.0, lo_open=True, what="cleared automatically after this long")
_SPEED = (Param("speed_m_s", "m/s", lo=0.0, hi=20.0), Param("speed_kn", "kn", lo=0.0, hi=40.0))

ACTIONS: dict[str, Action] = {a.name: a for a in (
    Action("engage", (Param("heading_deg", "deg", lo=0.0, hi=360.0, hi_open=True,
                            what="preset heading sent right after"),), PANEL, "mode AUTO (heading control)"),
    Action("standby", (), PANEL, "mode STANDBY (no rudder orders)"),
    Action("ack", (), PANEL, "acknowledge the alarms (65301)"),
    Action("heading", (Param("heading_deg", "deg", lo=0.0, hi=360.0, hi_open=True, required=True),
                       Param("dir", kind="string", choices=DIRECTIONS,
                             what="the way to turn (default short: the short way)")), PANEL,
           "preset heading (127237 headingToSteer, or HTC); `dir` port / starboard: turn that way to it "
           "(127237's commanded rudder direction, HTC's L / R)"),
    Action("heading_change", (Param("delta_deg", "deg", lo=-180.0, hi=180.0, required=True,
                                    what="+ = starboard"),
                              Param("presses", kind="int", lo=1, hi=20, what="repeated presses (default 1)"),
                              Param("interval_s", "s", lo=0.1, hi=600.0,
                                    what="between presses (default 5 s)")), PANEL,
           "change the preset heading by delta_deg (65301 change-heading), `presses` times, `interval_s` "
           "apart"),
    Action("rudder_limit", (Param("limit_deg", "deg", lo=0.5, hi=45.0, required=True),), PANEL,
           "rudder limit (127237 rudderLimit)"),
    Action("trial", (Param("amplitude_deg", "deg", lo=0.0, hi=5.0,
                           what="PRBS rudder amplitude (default 0: the autopilot's 1 deg)"),
                     Param("levels", kind="int", lo=1, hi=2,
                           what="1 (default) or 2: the two-level PRBS (the amplitude and 3 times it)")),
           PANEL,
           "start the sea trial (65301 command 3; in AUTO): the autopilot's TRIAL mode, then STANDBY by "
           "itself"),
    Action("radius", (Param("radius_m", "m", lo=50.0, hi=30000.0, required=True),), PANEL,
           "turns by radius: the preset radius of turn, turn rate = speed / radius (127237 turn mode 2 and "
           "radiusOfTurnOrder, or HTC turn mode R)"),
    Action("xte_limit", (Param("xte_limit_m", "m", lo=10.0, hi=10000.0, required=True),), PANEL,
           "NAV's cross-track error limit: the alarm beyond it (65301 command 4, or $PSSTN)"),
    Action("lookahead", (Param("lookahead_m", "m", lo=0.0, hi=10000.0, required=True,
                               what="0: automatic (speed and ship length), else at least 10"),), PANEL,
           "NAV's line-of-sight lookahead (65301 command 5, or $PSSTN)"),
    Action("turn_rate", (Param("rate_deg_min", "deg/min", lo=0.0, lo_open=True, hi=300.0, required=True),),
           PANEL,
           "turns at a preset rate of turn (127237 turn mode 1 and rateOfTurnOrder, or HTC turn mode T)"),
    Action("speed", _SPEED, ENGINE,
           "speed order, the engine telegraph: the rpm of the calm-water speed table (one of speed_m_s, "
           "speed_kn)"),
    Action("stw", _SPEED, ENGINE,
           "speed-through-water order: the engine's speed governor holds it in a seaway (one of "
           "speed_m_s, speed_kn)"),
    Action("rpm", (Param("rpm", "rpm", lo=-200.0, hi=200.0, required=True),), ENGINE, "shaft speed order"),
    Action("waypoint", (Param("lat", "deg", lo=-85.0, hi=85.0, required=True),
                        Param("lon", "deg", lo=-180.0, hi=180.0, required=True),
                        Param("name", kind="string"), *_SPEED), NAVIGATOR,
           "append a waypoint to the navigator's route"),
    Action("fault", (Param("fault", kind="string", choices=FAULTS, required=True),
                     Param("sensor", kind="string", choices=SENSORS), _DURATION,
                     Param("percent", "%", lo=0.0, hi=100.0), Param("delay_ms", "ms", lo=0.0, hi=60000.0),
                     Param("magnitude", "deg (gyro, rudder), m/s (log), m north (gnss)"),
                     Param("count", "readings", kind="int", lo=1), Param("period_s", "s", lo=0.0),
                     Param("mode", kind="string", choices=GEAR_MODES),
                     Param("value", "slow: rate factor; offset: deg"),
                     Param("node", kind="string", choices=NODES)),
           PLANT, "inject a fault: a sensor's, the gear's (plant), the bus's or a node restart (a stand's)"),
    Action("clear", (Param("fault", kind="string", choices=FAULTS), Param("sensor", kind="string",
                                                                           choices=SENSORS),
                     Param("mode", kind="string", choices=GEAR_MODES)), PLANT,
           "clear a fault: a sensor's failure (sensor), the gear's (fault = gear_failure, optional mode), "
           "the bus's"),
)}

# the parameters each fault takes (besides `fault`), in command-line order; required ones first
FAULT_PARAMS: dict[str, tuple[str, ...]] = {
    "dropout": ("sensor", "duration_s"),
    "freeze": ("sensor", "duration_s"),
    "nan": ("sensor", "duration_s"),
    "spike": ("sensor", "magnitude", "count", "period_s", "duration_s"),
    "loss": ("percent", "duration_s"),
    "delay": ("delay_ms", "duration_s"),
    "duplicate": ("percent", "duration_s"),
    "reorder": ("percent", "duration_s"),
    "gear_failure": ("mode", "value", "duration_s"),
    "node_restart": ("node",),
}
FAULT_REQUIRED: dict[str, tuple[str, ...]] = {
    "dropout": ("sensor",), "freeze": ("sensor",), "nan": ("sensor",), "spike": ("sensor", "magnitude"),
    "loss": ("percent",), "delay": ("delay_ms",), "duplicate": (), "reorder": (), "gear_failure": (),
    "node_restart": (),
}
# what `ship-plant run` can play (its plant, engine and panel; a stand also has its bus, nodes and route)
PLANT_FAULTS = ("dropout", "freeze", "spike", "nan", "gear_failure")

# old spellings, still read (the documented vocabulary is the table above): `ship-plant run`'s hyphens, and
# its fault names as actions (`dropout=gyro,3` is `fault=dropout,gyro,3`)
ALIASES: dict[str, str] = {"heading-change": "heading_change", "rudder-limit": "rudder_limit"}
FAULT_ALIASES: dict[str, tuple[str, ...]] = {
    "dropout": ("dropout",), "freeze": ("freeze",), "nan": ("nan",), "spike": ("spike",),
    "gear-stuck": ("gear_failure", "stuck"), "gear-slow": ("gear_failure", "slow"),
}
# the old `gear-stuck=[SECONDS]` and `gear-slow=FACTOR[,SECONDS]` take the gear's parameters after the mode
FAULT_ALIAS_PARAMS: dict[str, tuple[str, ...]] = {"gear-stuck": ("duration_s",),
                                                  "gear-slow": ("value", "duration_s")}


def operator(action: str) -> bool:
    """True for the actions the bridge panel sends over the bus."""
    a = ACTIONS.get(action)
    return a is not None and a.acts_on == PANEL


def _cell(p: Param, required: bool) -> str:
    rng = ""
    if p.lo is not None or p.hi is not None:
        lo = "" if p.lo is None else ("(" if p.lo_open else "[") + f"{p.lo:g}"
        hi = "" if p.hi is None else f"{p.hi:g}" + (")" if p.hi_open else "]")
        if lo and hi:
            rng = f" {lo}, {hi}"
        else:
            rng = f" {'> ' if p.lo_open else '>= '}{p.lo:g}" if lo else f" <= {hi}"
    choices = f" {' / '.join(p.choices)}" if p.choices and p.name != "fault" else ""
    unit = f" {p.unit}" if p.unit else ""
    detail = f"{unit}{rng}{choices}".strip()
    return f"`{p.name}`" + ("" if required else "?") + (f" ({detail})" if detail else "")


def table_markdown() -> str:
    """The vocabulary as a Markdown table (docs/events.md holds it; a test keeps them equal)."""
    rows = ["| action | parameters, command-line order (? optional) | acts on | what |", "|---|---|---|---|"]
    for a in ACTIONS.values():
        ps = [_cell(p, p.required) for p in a.params]
        if a.name in ("fault", "clear"):
            ps = [_cell(p, p.required) for p in a.params if p.name == "fault"]
            ps.append("the fault's own (below)" if a.name == "fault" else "`sensor`? or `mode`? (gear)")
        rows.append(f"| `{a.name}` | {', '.join(x for x in ps if x) or '-'} | {a.acts_on} | {a.what} |")
    rows += ["", "| fault | its parameters, command-line order (? optional) |", "|---|---|"]
    spec = ACTIONS["fault"]
    for f, names in FAULT_PARAMS.items():
        cells = ", ".join(_cell(spec.param(n), n in FAULT_REQUIRED[f]) for n in names)
        rows.append(f"| `{f}` | {cells or '-'} |")
    return "\n".join(rows) + "\n"
