"""The run loop shared by `stand run` and `stand crossing`: a scenario driven through the Stand API.

Everything the scenario does goes through `stand.runtime.Stand` (docs/architecture.md, "The stand
runtime"): operator actions through the bridge-panel node (`stand.panel.engage()`, `.standby()`,
`.set_heading()`, `.set_rudder_limit()`, `.ack()`), engine orders through `stand.set_speed_order()` /
`set_rpm_order()`, faults through `stand.inject()` / `stand.clear()`. The navigator (a route) is the
officer of the watch: it turns the preset-heading knob on arrival at each waypoint.

Operator actions are sent one per control period (a panel sends one command at a time; the core takes one
command per tick). An engage that the autopilot refuses (no valid heading yet) is pressed again after 2 s,
at most three times, as a watch officer would; each press is in the run's event list.
"""

from __future__ import annotations

import collections
import dataclasses
import heapq
import json
import math
import sys
import time
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

from stand import metrics as M
from stand import route as R
from stand.scenario import Event, Scenario, ScenarioError, dumps

RAD = math.pi / 180.0
NAV_EVERY_S = 5.0  # the navigator looks at the position every 5 s of sim time
ENGAGE_RETRY_S = 2.0
ENGAGE_TRIES = 3
DEFAULT_U_NOM = {"container": 7.0, "paper": 12.75}
DEFAULT_RUDDER_LIMIT_DEG = {"container": 10.0, "paper": 35.0}


# --- the stand ------------------------------------------------------------------------------------------


def sea_preset(state: int) -> str:
    """Sea state 0..9 (WMO) -> the plant's presets."""
    return "calm" if state <= 1 else "moderate" if state <= 4 else "rough"


def stand_config_values(sc: Scenario, run_dir: Path, initial: Mapping[str, float]) -> dict[str, Any]:
    """Every setting of the scenario under the names the runtime's StandConfig may use."""
    v: dict[str, Any] = {
        "plant": sc.plant,
        "model": sc.plant,
        "steering": None if sc.steering == "default" else sc.steering,
        "bank": sc.bank,
        "beta": sc.beta,
        "switching": sc.switching,
        "core": sc.core,
        "wiring": sc.wiring,
        "can": sc.can,
        "can_spec": sc.can,
        "nmea": sc.nmea,
        "nmea_spec": sc.nmea,
        "clock": sc.clock,
        "seed": sc.seed,
        "h": sc.h,
        "ts": sc.ts,
        "Ts": sc.ts,
        "period": sc.ts,
        "sea": sea_preset(sc.sea_state),
        "sea_state": sea_preset(sc.sea_state),
        "current_drift": sc.current_m_s,
        "current": sc.current_m_s,
        "current_speed": sc.current_m_s,
        "current_set": sc.current_dir_deg * RAD,
        "current_dir": sc.current_dir_deg * RAD,
        "wind_from": sc.wind_dir_deg * RAD,
        "wind_speed": sc.wind_m_s or None,
        "run_dir": run_dir,
        "folder": run_dir,
        "out": run_dir,
        "run_folder": run_dir,
    }
    if "lat" in initial:
        v["lat"] = initial["lat"]
    if "lon" in initial:
        v["lon"] = initial["lon"]
    if "heading_deg" in initial:
        v["heading"] = initial["heading_deg"] * RAD
    if "speed_m_s" in initial:
        v["speed"] = initial["speed_m_s"]
    return v


def make_stand(sc: Scenario, run_dir: Path, initial: Mapping[str, float]) -> Any:
    """Build `stand.runtime.Stand` from a scenario (only the settings its StandConfig knows are passed)."""
    try:
        from stand import runtime
    except ImportError as exc:  # the runtime part has not landed
        raise ScenarioError(f"the stand runtime is not available ({exc})") from None
    cfg_cls = runtime.StandConfig
    values = stand_config_values(sc, run_dir, initial)
    if dataclasses.is_dataclass(cfg_cls):
        names = {f.name for f in dataclasses.fields(cfg_cls)}
    else:  # pragma: no cover - a plain class: use its __init__ signature
        import inspect

        names = set(inspect.signature(cfg_cls).parameters)
    kwargs = {k: val for k, val in values.items() if k in names and val is not None}
    if "settings_file" in names:
        kwargs["settings_file"] = str(write_settings(sc, run_dir))
    try:
        cfg = cfg_cls(**kwargs)
        return runtime.Stand(cfg)
    except (ValueError, KeyError, OSError, RuntimeError) as exc:
        # a bad transport spec, a bus that cannot be opened (no vcan0 here), an autopilot process that
        # does not start: one line for the user, no traceback
        raise ScenarioError(f"cannot set up the stand: {exc}") from None
    except Exception as exc:
        import can

        if isinstance(exc, can.CanError):
            from bus.cli_common import can_open_error

            text = can_open_error(sc.can or "inproc", exc)
            raise ScenarioError(f"cannot open the CAN bus: {text}") from None
        raise


SETTINGS_FILE = "settings.eeprom"


def autopilot_settings(sc: Scenario) -> Any:
    """The autopilot's persisted settings for this run, as a commissioning engineer leaves them: the rudder
    limit at the steering gear's stops (or the scenario's `[autopilot] rudder_limit_deg`); with
    `switching = "plain"` the paper's switching rule (no hysteresis band, no dwell time, no bumpless
    transfer)."""
    from firmware.settings import DEFAULTS

    changes: dict[str, int] = {"rudder_limit": int(round(sc.autopilot_rudder_limit_deg * RAD / 1e-4))}
    if sc.switching == "plain":
        # the paper's rule: no hysteresis band, no dwell time, and on a switch the new gains act on the kept
        # integrator (no bumpless re-seeding)
        changes.update(hysteresis=0, dwell=0, bumpless=0)
    return DEFAULTS.with_changes(**changes)


def switching_rule(sc: Scenario) -> str:
    """The controller switching the run used, in words (report, compare)."""
    from firmware.settings import DEFAULTS

    if sc.switching == "plain":
        return "plain, as in the paper (no hysteresis, no dwell, no bumpless transfer)"
    return (
        f"hysteresis {DEFAULTS.hysteresis / 100:g} m/s, dwell {DEFAULTS.dwell / 10:g} s, bumpless transfer "
        "(the firmware's default)"
    )


def write_settings(sc: Scenario, run_dir: Path) -> Path:
    """The settings file (EEPROM image) the autopilot boots from, in the run folder."""
    from firmware.settings import FileEeprom, SettingsStore

    run_dir.mkdir(parents=True, exist_ok=True)
    path = run_dir / SETTINGS_FILE
    path.unlink(missing_ok=True)
    SettingsStore(FileEeprom(path)).save(autopilot_settings(sc))
    return path


def u_nom_of(sc: Scenario, stand: Any) -> float:
    """The ship's nominal speed (the speed profile is the ship's, whatever bank steers it)."""
    for attr in ("u_nom", "U_nom"):
        v = getattr(stand, attr, None)
        if isinstance(v, int | float) and v > 0:
            return float(v)
    try:
        from plant_emulator.plant import DEFAULT_SPEED

        return float(DEFAULT_SPEED[sc.plant])
    except Exception:
        return DEFAULT_U_NOM.get(sc.plant, 7.0)


def rudder_limit_of(sc: Scenario, stand: Any) -> float:
    for attr in ("rudder_limit_deg", "rudder_max_deg"):
        v = getattr(stand, attr, None)
        if isinstance(v, int | float) and v > 0:
            return float(v)
    for attr in ("rudder_limit", "rudder_max"):
        v = getattr(stand, attr, None)
        if isinstance(v, int | float) and v > 0:
            return float(v) / RAD
    try:
        return sc.gear_max_deg  # the steering gear's stops (the plots' limits)
    except ValueError:
        return DEFAULT_RUDDER_LIMIT_DEG.get(sc.plant, 10.0)


# --- faults ---------------------------------------------------------------------------------------------


SPIKE_KEYS = {
    "gyro": ("heading", RAD),
    "rudder": ("angle", RAD),
    "log": ("stw", 1.0),
    "gnss": ("lat", 1 / 111_120.0),
}


def fault_call(fault: str, params: Mapping[str, Any]) -> tuple[str, dict[str, Any]]:
    """Scenario fault -> (kind, keyword arguments) of `stand.inject` (stand/runtime.py):
    sensors `inject("gyro", mode="dropout")`, the bus `inject("bus", loss=0.2)`, the gear
    `inject("gear", mode="stuck")`. A spike's magnitude is in deg for gyro and rudder, m/s for the log and
    m (northwards) for the GNSS; one spiked reading per injection."""
    if fault in ("dropout", "freeze", "spike", "nan"):
        sensor = str(params["sensor"])
        p: dict[str, Any] = {"mode": fault}
        if fault == "spike":
            key, scale = SPIKE_KEYS[sensor]
            p["magnitude"] = {key: float(params["magnitude"]) * scale}
        return sensor, p
    if fault == "loss":
        return "bus", {"loss": float(params["percent"]) / 100.0}
    if fault == "delay":
        return "bus", {"delay": float(params["delay_ms"]) / 1000.0}
    if fault in ("duplicate", "reorder"):
        return "bus", {fault: float(params.get("percent", 10.0)) / 100.0}
    if fault == "gear_failure":
        p = {"mode": params.get("mode", "stuck")}
        if "value" in params:
            p["value"] = float(params["value"])
        return "gear", p
    if fault == "node_restart":
        return "node_restart", {"node": params.get("node", "autopilot")}
    raise ScenarioError(f"unknown fault {fault!r}")


# --- the loop -------------------------------------------------------------------------------------------


@dataclasses.dataclass
class RunSetup:
    """What a run needs beyond the scenario: the route (a crossing) and how to report."""

    waypoints: list[R.Waypoint] | None = None
    title: str = ""
    paper_table: bool = False
    progress: bool = True
    stop_on_arrival: bool = True
    stand_factory: Callable[[Scenario, Path, Mapping[str, float]], Any] | None = None
    notes: list[str] = dataclasses.field(default_factory=list)


def route_of(sc: Scenario) -> list[R.Waypoint] | None:
    wps: list[R.Waypoint] = []
    if sc.route == "crossing":
        base = R.one_leg(R.CROSSING, sc.leg) if sc.leg else list(R.CROSSING)
        wps = R.scaled(base, sc.duration_scale)
    if sc.waypoints:
        extra = [
            R.Waypoint(w.get("name", f"WP{i + 1}"), w["lat"], w["lon"]) for i, w in enumerate(sc.waypoints)
        ]
        if not wps:
            start = R.Waypoint(
                "start", sc.initial.get("lat", extra[0].lat), sc.initial.get("lon", extra[0].lon), port=True
            )
            wps = [start] if "lat" in sc.initial else []
        wps += extra
        wps[-1] = dataclasses.replace(wps[-1], port=True)
    return wps or None


def _resort(events: collections.deque[Event]) -> None:
    items = sorted(events, key=lambda ev: ev.t)
    events.clear()
    events.extend(items)


def install_sigterm() -> None:
    """SIGTERM ends a run like Ctrl-C: the loop stops and the run folder is still written."""
    import signal

    def handler(signum: int, frame: Any) -> None:
        raise KeyboardInterrupt

    try:
        signal.signal(signal.SIGTERM, handler)
    except ValueError:  # not the main thread
        pass


class _Progress:
    """rich progress bar on stderr: sim time, wall time and their ratio."""

    def __init__(self, enabled: bool, total_s: float | None, name: str) -> None:
        self.enabled = enabled
        self.p: Any = None
        if not enabled:
            return
        from rich.console import Console
        from rich.progress import BarColumn, Progress, TextColumn

        self.p = Progress(
            TextColumn("[bold]{task.description}"),
            BarColumn(),
            TextColumn("sim {task.fields[sim]}"),
            TextColumn("wall {task.fields[wall]}"),
            TextColumn("x{task.fields[ratio]} real time"),
            TextColumn("{task.fields[info]}"),
            console=Console(file=sys.stderr),
            transient=False,
            refresh_per_second=4,
        )
        self.p.start()
        self.task = self.p.add_task(
            name, total=total_s or None, sim="0:00:00", wall="0.0 s", ratio="-", info=""
        )

    def update(self, sim: float, wall: float, info: str = "", total: float | None = None) -> None:
        if self.p is None:
            return
        h, rem = divmod(int(sim), 3600)
        self.p.update(
            self.task,
            completed=sim,
            sim=f"{h}:{rem // 60:02d}:{rem % 60:02d}",
            wall=f"{wall:.1f} s",
            ratio=f"{sim / wall:.0f}" if wall > 0 else "-",
            info=info,
            **({"total": total} if total else {}),
        )

    def stop(self) -> None:
        if self.p is not None:
            self.p.stop()


def run(sc: Scenario, out_dir: Path, setup: RunSetup | None = None) -> dict[str, Any]:
    """Run a scenario to its end; write the run folder; return the metrics."""
    setup = setup or RunSetup()
    out_dir.mkdir(parents=True, exist_ok=True)
    (out_dir / "plots").mkdir(exist_ok=True)
    wps = setup.waypoints if setup.waypoints is not None else route_of(sc)
    initial = dict(sc.initial)
    if wps:
        initial.setdefault("lat", wps[0].lat)
        initial.setdefault("lon", wps[0].lon)
        a, b = wps[0], wps[1] if len(wps) > 1 else wps[0]
        initial.setdefault("heading_deg", R.inverse(a.lat, a.lon, b.lat, b.lon)[1])
    (out_dir / "scenario.toml").write_text(dumps(sc), encoding="utf-8")

    factory = setup.stand_factory or make_stand
    stand = factory(sc, out_dir, initial)
    u_nom = u_nom_of(sc, stand)
    limit_deg = rudder_limit_of(sc, stand)
    if wps and sc.speed_profile == "paper":
        initial.setdefault("speed_m_s", R.HARBOUR_FRACTION * u_nom)
    nav = (
        R.Navigator(
            list(wps),
            arrival_radius_m=max(sc.arrival_radius_m * min(1.0, sc.duration_scale * 5), 200.0)
            if sc.duration_scale < 1.0
            else sc.arrival_radius_m,
            profile=R.SpeedProfile(
                u_nom, sc.speed_profile, harbour_m=R.HARBOUR_KM * 1000.0 * sc.duration_scale
            ),
            leg_offset=(sc.leg - 1) if sc.leg else 0,
        )
        if wps
        else None
    )
    rec = M.Recorder(every_s=sc.record_every_s)

    events = collections.deque(sc.events)
    clears: list[tuple[float, int, str, dict[str, Any]]] = []
    actions: collections.deque[tuple[str, Any, str]] = collections.deque()  # panel actions, one per tick
    engage_state: dict[str, Any] = {"want": False, "since": 0.0, "tries": 0}
    speed_order: float | None = initial.get("speed_m_s")
    leg_courses: dict[int, float] = {}
    state = {"leg": 0, "nav_next": 0.0}
    duration = sc.duration_s
    if duration is None and nav is not None:
        slowest = 0.3 * u_nom
        duration = sum(nav.leg_lengths_m) / slowest + 3600.0  # a cap, should the ship never arrive
    assert duration is not None
    estimate = None
    if nav is not None and sc.duration_s is None:
        estimate = sum(nav.leg_lengths_m) / (0.85 * u_nom)
    progress = _Progress(setup.progress, estimate or duration, sc.name)

    def t_now() -> float:
        return float(getattr(stand, "sim_time", 0.0))

    def note(what: str) -> None:
        rec.note(t_now(), what)

    def apply(e: Event) -> None:
        nonlocal speed_order
        p = e.params
        a = e.action
        if a == "heading":
            actions.append(
                ("set_heading", float(p["heading_deg"]), f"preset heading {p['heading_deg']:g} deg")
            )
        elif a == "heading_change":
            actions.append(
                ("change_heading", float(p["delta_deg"]), f"change heading {p['delta_deg']:+g} deg")
            )
        elif a == "speed":
            speed_order = float(p["speed_m_s"])
            stand.set_speed_order(speed_order)
            note(f"speed order {speed_order:.2f} m/s")
        elif a == "rpm":
            stand.set_rpm_order(float(p["rpm"]))
            note(f"rpm order {p['rpm']:g}")
        elif a == "waypoint":
            if nav is None:
                raise ScenarioError(
                    f"{sc.source}:{e.line}: a waypoint event needs a route or a start position"
                )
            nav.append(
                R.Waypoint(str(p.get("name", f"WP{len(nav.waypoints)}")), float(p["lat"]), float(p["lon"]))
            )
            note(f"waypoint {p.get('name', '')} {p['lat']:.4f}, {p['lon']:.4f}")
        elif a == "engage":
            actions.append(("engage", None, "engage (AUTO)"))
            if "heading_deg" in p:
                actions.append(
                    ("set_heading", float(p["heading_deg"]), f"preset heading {p['heading_deg']:g} deg")
                )
        elif a == "standby":
            actions.append(("standby", None, "standby"))
        elif a == "rudder_limit":
            actions.append(
                ("set_rudder_limit", float(p["limit_deg"]), f"rudder limit {p['limit_deg']:g} deg")
            )
        elif a == "ack":
            actions.append(("ack", None, "acknowledge alarms"))
        elif a == "fault":
            kind, kw = fault_call(p["fault"], p)
            if kind == "node_restart":
                restart = getattr(stand, "restart", None) or getattr(stand, "restart_autopilot", None)
                if restart is None:
                    note("fault node_restart: not supported by this stand runtime (skipped)")
                    return
                restart(**kw) if getattr(stand, "restart", None) else restart()
                note(f"fault node_restart {kw}")
                return
            stand.inject(kind, **kw)
            note(f"fault {p['fault']}: inject({kind!r}, {kw})")
            if p["fault"] == "spike" and p.get("period_s"):
                end = e.t + float(p.get("duration_s") or 0.0)
                nxt = e.t + float(p["period_s"])
                if nxt < end:
                    events.appendleft(dataclasses.replace(e, t=nxt, params={**p, "duration_s": end - nxt}))
                    _resort(events)
                return
            if p.get("duration_s") is not None and p["fault"] != "spike":
                heapq.heappush(clears, (e.t + float(p["duration_s"]), len(clears), kind, kw))
        elif a == "clear":
            kind, _ = fault_call(p["fault"], {**p, "percent": 0, "delay_ms": 0, "magnitude": 0})
            stand.clear(kind)
            note(f"clear {kind}")

    def do_action(name: str, arg: Any, text: str) -> None:
        panel = stand.panel
        if name == "engage":
            panel.engage()
            engage_state.update(want=True, since=t_now(), tries=engage_state["tries"] + 1)
        elif name == "standby":
            panel.standby()
            engage_state["want"] = False
        elif name == "set_heading":
            panel.set_heading((arg % 360.0) * RAD)
        elif name == "change_heading" and hasattr(panel, "change_heading"):
            panel.change_heading(arg * RAD)
        elif name == "change_heading":
            snap_h = last.get("heading_to_steer")
            base = float(snap_h) / RAD if snap_h is not None and snap_h == snap_h else 0.0
            panel.set_heading(((base + arg) % 360.0) * RAD)
        elif name == "set_rudder_limit":
            panel.set_rudder_limit(arg * RAD)
        elif name == "ack":
            panel.ack()
        note(text)

    last: dict[str, Any] = {}
    try:
        snap0 = stand.snapshot()
        last = dict(snap0) if snap0 else {}
    except Exception:
        last = {}
    if speed_order is not None and not any(e.action in ("speed", "rpm") and e.t == 0 for e in sc.events):
        stand.set_speed_order(speed_order)
    interrupted = False
    wall0 = time.perf_counter()
    cpu0 = time.process_time()
    next_progress = 0
    try:
        while True:
            t = t_now()
            while events and events[0].t <= t + 1e-9:
                apply(events.popleft())
            while clears and clears[0][0] <= t + 1e-9:
                _, _, kind, kw = heapq.heappop(clears)
                stand.clear(kind)
                note(f"clear {kind}")
            if nav is not None and t + 1e-9 >= state["nav_next"]:
                state["nav_next"] = t + NAV_EVERY_S
                la, lo = last.get("lat", initial.get("lat")), last.get("lon", initial.get("lon"))
                if la is not None and lo is not None and la == la and lo == lo:
                    order = nav.update(t, float(la), float(lo))
                    state["leg"] = nav.leg
                    if order is not None:
                        if order.heading_deg is not None:
                            leg_courses.setdefault(nav.leg, order.heading_deg)
                            actions.append(
                                (
                                    "set_heading",
                                    order.heading_deg,
                                    f"navigator: {order.note}, heading {order.heading_deg:.1f} deg",
                                )
                            )
                        if order.speed_m_s is not None and not (nav.done and not setup.stop_on_arrival):
                            speed_order = order.speed_m_s
                            stand.set_speed_order(speed_order)
                            note(
                                f"navigator: speed order {speed_order:.2f} m/s "
                                f"({speed_order / u_nom:.2f} U_nom)"
                            )
                    # the officer of the watch checks the display: re-send a preset heading that did not take
                    hts = last.get("heading_to_steer")
                    h_nav = nav._heading
                    if (
                        h_nav is not None
                        and not actions
                        and M.engaged(last.get("mode"))
                        and hts is not None
                        and abs(M.wrap180(float(hts) / RAD - h_nav)) > 0.2
                    ):
                        actions.append(("set_heading", h_nav, f"navigator: heading {h_nav:.1f} deg (again)"))
            if nav is not None and nav.done and setup.stop_on_arrival:
                break
            if actions:
                do_action(*actions.popleft())
            if (
                engage_state["want"]
                and not M.engaged(last.get("mode"))
                and t - engage_state["since"] >= ENGAGE_RETRY_S
            ):
                if engage_state["tries"] < ENGAGE_TRIES:
                    actions.appendleft(("engage", None, "engage again (not engaged after 2 s)"))
                else:
                    engage_state["want"] = False
                    note("engage refused 3 times: left in standby")
            elif engage_state["want"] and M.engaged(last.get("mode")):
                engage_state["want"] = False
                engage_state["tries"] = 0
            stand.tick()
            snap = stand.snapshot()
            last = snap
            rec.tick(snap, state["leg"], speed_order)
            tt = t_now()
            if rec.ticks >= next_progress:
                next_progress = rec.ticks + 500
                wall = time.perf_counter() - wall0
                info = ""
                if nav is not None and not nav.done:
                    info = f"leg {nav.leg + 1}/{len(nav.leg_lengths_m)} to {nav.legs[-1].end}"
                progress.update(tt, wall, info)
            if tt >= duration - 1e-9:
                if nav is not None and not nav.done:
                    note("end of the run before arrival")
                break
    except KeyboardInterrupt:
        # Ctrl-C (or SIGTERM, see install_sigterm): stop here and still write the run folder of what was run
        interrupted = True
        note("interrupted by the user: the run folder holds the run up to here")
    finally:
        wall_time = time.perf_counter() - wall0
        cpu_time = time.process_time() - cpu0
        progress.update(t_now(), wall_time)
        progress.stop()
        try:
            stats = _stats(stand)
        finally:
            stand.close()
    sim_time = t_now()
    legs = None
    if nav is not None:
        legs = [
            {"index": lg.index, "from": lg.start, "to": lg.end, "t_start": lg.t_start, "t_end": lg.t_end}
            for lg in nav.legs
        ]
    extra: dict[str, Any] = {
        "scenario": sc.name,
        "plant": sc.plant,
        "bank": sc.bank,
        "beta": sc.beta,
        "switching": sc.switching,
        "switching_rule": switching_rule(sc),
        "core": sc.core,
        "autopilot_rudder_limit_deg": round(sc.autopilot_rudder_limit_deg, 3),
        "gear_max_deg": round(sc.gear_max_deg, 3),
        "wiring": sc.wiring,
        "can": sc.can or "virtual (in-process)",
        "nmea": sc.nmea or "local (in-process)",
        "clock": sc.clock,
        "seed": sc.seed,
        "sea_state": sc.sea_state,
        "current_m_s": sc.current_m_s,
        "cpu_time_s": round(cpu_time, 3),
        "interrupted": interrupted,
        "u_nom_m_s": u_nom,
        "rudder_limit_deg": limit_deg,
        "events": rec.events[:2000],
    }
    if stats:
        extra["stand_stats"] = stats
    metrics = M.compute(rec, legs, sim_time, wall_time, extra)
    if nav is not None:
        for i, lg in enumerate(metrics["legs"]):
            lg["initial_bearing_deg"] = leg_courses.get(i)
            ports = R.legs(nav.waypoints)
            if i < len(ports):
                a, b = ports[i][0], ports[i][-1]
                lg["port_bearing_deg"] = round(R.inverse(a.lat, a.lon, b.lat, b.lon)[1], 2)
            lg["planned_km"] = round(nav.leg_lengths_m[i] / 1000.0, 2) if i < len(nav.leg_lengths_m) else None
            cc = [
                c
                for c in metrics["course_changes"]
                if legs and legs[i]["t_start"] <= c["t_s"] < (legs[i]["t_end"] or math.inf)
            ]
            lg["course_changes"] = len(cc)
            lg["max_overshoot_deg"] = max((c["overshoot_deg"] for c in cc), default=None)
            lg["switches"] = sum(
                1
                for s in rec.switch_times
                if legs and legs[i]["t_start"] <= s[0] < (legs[i]["t_end"] or math.inf)
            )
    write_outputs(out_dir, rec, metrics, sc, wps, u_nom, limit_deg, setup)
    return metrics


def _stats(stand: Any) -> dict[str, Any] | None:
    for attr in ("counters", "stats", "statistics", "bus_stats"):
        v = getattr(stand, attr, None)
        if callable(v):
            try:
                v = v()
            except Exception:
                v = None
        if isinstance(v, Mapping):
            try:
                return json.loads(json.dumps(v, default=str))
            except (TypeError, ValueError):
                return None
    return None


def write_outputs(
    out_dir: Path,
    rec: M.Recorder,
    metrics: dict[str, Any],
    sc: Scenario,
    wps: list[R.Waypoint] | None,
    u_nom: float,
    limit_deg: float,
    setup: RunSetup,
) -> None:
    from stand import plots
    from stand.report import write_report

    rec.write_csv(out_dir / "timeseries.csv")
    (out_dir / "metrics.json").write_text(
        json.dumps(metrics, indent=2, allow_nan=False, default=float) + "\n", encoding="utf-8"
    )
    cols = rec.columns()
    pl = plots.plot_all(cols, out_dir / "plots", waypoints=wps or (), rudder_limit_deg=limit_deg, u_nom=u_nom)
    setup_rows = {
        "scenario": f"{sc.name} ({sc.description})" if sc.description else sc.name,
        "plant": sc.plant,
        "steering gear": sc.steering,
        "bank": f"{sc.bank}" + (f", beta {sc.beta:g} s" if sc.beta else ""),
        "switching": switching_rule(sc),
        "core": "fixed point (the integer core)"
        if sc.core == "fixed"
        else "the float twin (firmware/twin_core.py)",
        "rudder limit": f"{sc.autopilot_rudder_limit_deg:g} deg (autopilot setting; steering gear stops "
        f"{sc.gear_max_deg:g} deg)",
        "U_nom": f"{u_nom:g} m/s",
        "wiring": sc.wiring,
        "CAN": sc.can or "in-process virtual bus (every frame encoded and decoded)",
        "NMEA 0183": sc.nmea or "in-process local port",
        "clock": sc.clock,
        "sea": f"state {sc.sea_state} ({sea_preset(sc.sea_state)}), current {sc.current_m_s:.2f} m/s "
        f"towards {sc.current_dir_deg:g} deg, wind {sc.wind_m_s:g} m/s from {sc.wind_dir_deg:g} deg",
        "seed": sc.seed,
    }
    notes = list(setup.notes)
    if wps:
        notes.append(
            "Headings are true bearings, clockwise from North; the paper gives its legs as angles "
            "counter-clockwise from East (theta = 90 deg - bearing); both are shown in the legs table."
        )
    write_report(
        out_dir,
        metrics,
        title=setup.title or f"Stand run: {sc.name}",
        setup=setup_rows,
        plots=pl,
        notes=notes,
        events=rec.events,
        paper=setup.paper_table,
    )
