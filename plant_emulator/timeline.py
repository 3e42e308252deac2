"""`ship-plant run`'s timeline: events at simulated times (`--event T:ACTION[=ARG]`, `--timeline FILE`).

The events are the event language of `events/` (docs/events.md: one vocabulary and one reader for this
timeline and a stand scenario's `[[event]]` tables). T is in simulated seconds from the start of the run
(tick 0). An event acts at the first tick whose time is T or later, before that tick's frames (in lockstep a
run with the same events is the same run).

`ship-plant run` plays what its plant, engine and bridge panel can do: `speed`, `stw`, `rpm`, `fault`
(`dropout`, `freeze`, `spike`, `nan` of a sensor; `gear_failure`), `clear`, and the panel's `engage`,
`standby`, `ack`, `heading`, `heading_change`, `rudder_limit`. A stand's bus faults, node restarts and
waypoints need the stand (`stand run`): they are refused here with one line.

The timeline file is TOML, one table per event, with the scenario's keys or `arg`, the command line's
argument (a string, or a number for one value)::

    [[event]]
    t = 20
    action = "engage"

    [[event]]
    t = 500
    action = "fault"
    arg = "dropout,gyro,3"      # or: fault = "dropout", sensor = "gyro", duration_s = 3

Errors raise `TimelineError` (a `UsageError`: exit 2) naming the `--event` text or the file and line.
"""

from __future__ import annotations

from pathlib import Path

from bus.cli_common import UsageError
from events.parse import Event, expand_presses, load_events, parse_cli
from events.vocabulary import ACTIONS as VOCABULARY
from events.vocabulary import NAVIGATOR, PANEL, PLANT_FAULTS, SENSORS, STAND

OPERATOR_ACTIONS = tuple(a for a, spec in VOCABULARY.items() if spec.acts_on == PANEL)
PLANT_ACTIONS = tuple(a for a, spec in VOCABULARY.items() if spec.acts_on not in (PANEL, NAVIGATOR, STAND))
ACTIONS = PLANT_ACTIONS + OPERATOR_ACTIONS


class TimelineError(UsageError):
    """A timeline event that cannot be run; the message names where it came from."""


def _playable(e: Event) -> Event:
    """The event, if `ship-plant run` can play it."""
    fault = e.params.get("fault")
    if e.action not in ACTIONS:
        raise TimelineError(f"{e.describe()}: {e.action} needs a stand's route (stand run), not "
                            "ship-plant run")
    if e.action == "fault" and fault not in PLANT_FAULTS:
        raise TimelineError(f"{e.describe()}: fault {fault!r} needs the stand (stand run); ship-plant run "
                            f"plays the faults {', '.join(PLANT_FAULTS)}")
    if e.action == "clear" and fault is not None and fault not in PLANT_FAULTS:
        raise TimelineError(f"{e.describe()}: clear of {fault!r} needs the stand (stand run)")
    return e


def parse_event(text: str, *, where: str = "--event", order: int = 0) -> Event:
    """`T:ACTION[=ARG]`, e.g. `500:fault=dropout,gyro,3`."""
    return _playable(parse_cli(text, where=where, order=order, error=TimelineError))


def load_timeline(path: str | Path, *, first_order: int = 0) -> list[Event]:
    """The events of a timeline file (TOML, `[[event]]` tables)."""
    try:
        source = Path(path).read_text()
    except (OSError, UnicodeDecodeError) as exc:
        raise TimelineError(f"--timeline {path}: {exc}") from None
    events = load_events(source, str(path), first_order=first_order, error=TimelineError)
    return [_playable(e) for e in events]


def _clear_after(e: Event) -> Event:
    p = e.params
    if p["fault"] == "gear_failure":
        params = {"fault": "gear_failure", "mode": p.get("mode", "stuck")}
        target = "gear"
    else:
        params = {"sensor": p["sensor"]}
        target = p["sensor"]
    t = e.t + float(p["duration_s"])
    return Event(t=t, action="clear", params=params, where=e.where, derived=True,
                 text=f"{t:g}:clear={target} (after {e.text})", order=e.order)


def schedule(events: list[Event]) -> list[Event]:
    """The events in the order they act: by time; at one time the automatic clears first, then the events in
    the order given. A fault with a duration adds its clear at T + duration (a spike with a period repeats
    every period until T + duration instead, as in a stand scenario)."""
    events = expand_presses(events)  # heading_change with presses = N: N presses
    full = list(events)
    for e in events:
        p = e.params
        if e.action != "fault" or p.get("duration_s") is None:
            continue
        if p["fault"] == "spike":
            if p.get("period_s"):
                t, end = e.t + float(p["period_s"]), e.t + float(p["duration_s"])
                while t < end - 1e-9:
                    full.append(Event(t=t, action="fault", params=p, where=e.where, derived=True,
                                      text=f"{t:g}:fault=spike (every {p['period_s']:g} s after {e.text})",
                                      order=e.order))
                    t += float(p["period_s"])
            continue
        full.append(_clear_after(e))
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
           "load_timeline", "parse_event", "schedule"]
