"""Drives a scenario through the stand rig (`stand.rig`): the run loop of `stand run` and `stand crossing`.

Everything the scenario does goes through `stand.rig.Stand` (docs/architecture.md, "The stand
runtime"; `stand.watch.StandAPI` is what the loop uses of it). Per control period: the event dispatcher
(`stand.dispatch.EventDispatcher`) plays the timeline's due events, the officer of the watch
(`stand.watch.WatchOfficer`: the navigator, the panel's buttons one per period, the engage retry) does his
round, the stand ticks and the recorder (`stand.metrics.Recorder`) takes the snapshot. After the run the
metrics (`stand.metrics.compute`, `leg_details`), the plots and the report go to the run folder.
"""

from __future__ import annotations

import dataclasses
import json
import math
import sys
import time
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

from bus.devices.panel import CONFIRM_S
from stand import metrics as M
from stand import route as R
from stand.dispatch import EventDispatcher
from stand.scenario import Scenario, ScenarioError, dumps
from stand.watch import StandAPI, WatchOfficer

RAD = math.pi / 180.0
DEFAULT_RUDDER_LIMIT_DEG = {"container": 10.0, "paper": 35.0}


# --- the stand ------------------------------------------------------------------------------------------


def sea_preset(state: int) -> str:
    """The WMO name of sea state 0..9 (the plant's one table, `plant_emulator.sea.SEA_STATES`)."""
    from plant_emulator.sea import SEA_STATES

    return SEA_STATES[state].name


def _sea_text(sc: Scenario) -> str:
    """The report's sea line: the state as the plant's table has it, and the wind it blew."""
    from plant_emulator.sea import get_sea_state

    st = get_sea_state(sc.sea_state, sc.wind_m_s)
    wind = "given" if sc.wind_m_s is not None else "the sea state's"
    return (
        f"state {sc.sea_state} ({st.name}, Beaufort {st.beaufort}, waves about {st.wave_height:g} m), "
        f"current {sc.current_m_s:.2f} m/s towards {sc.current_dir_deg:g} deg, "
        f"wind {st.wind_speed:g} m/s ({wind}) from {sc.wind_dir_deg:g} deg"
        + (f", wave yaw {sc.wave_model}" if sc.wave_model != "resonator" else "")
    )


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
        "panel_via": sc.panel,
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
        "sea": sc.sea_state,  # the plant's table reads it (wind and waves of WMO sea state 0..9)
        "current_drift": sc.current_m_s,
        "current": sc.current_m_s,
        "current_speed": sc.current_m_s,
        "current_set": sc.current_dir_deg * RAD,
        "current_dir": sc.current_dir_deg * RAD,
        "wind_from": sc.wind_dir_deg * RAD,
        "wind_speed": sc.wind_m_s,  # None: the sea state's wind
        "wave_model": sc.wave_model,  # the plant's wave yaw: resonator (default) | gauss-markov (the old sea)
        "run_dir": run_dir,
        "folder": run_dir,
        "out": run_dir,
        "run_folder": run_dir,
        "logs": sc.logs,
        "log_every": sc.log_every,
        "autopilot": sc.autopilot,
        "wind_instrument": sc.wind_instrument,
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


def make_stand(sc: Scenario, run_dir: Path, initial: Mapping[str, float], **extra: Any) -> Any:
    """Build `stand.rig.Stand` from a scenario (only the settings its StandConfig knows are passed);
    `extra`: StandConfig settings a tool adds (`core_hook`: `functools.partial(make_stand, core_hook=...)`
    as `RunSetup.stand_factory`)."""
    try:
        from stand import rig
    except ImportError as exc:  # the runtime part has not landed
        raise ScenarioError(f"the stand runtime is not available ({exc})") from None
    cfg_cls = rig.StandConfig
    values = stand_config_values(sc, run_dir, initial)
    if dataclasses.is_dataclass(cfg_cls):
        names = {f.name for f in dataclasses.fields(cfg_cls)}
    else:  # pragma: no cover - a plain class: use its __init__ signature
        import inspect

        names = set(inspect.signature(cfg_cls).parameters)
    kwargs = {k: val for k, val in values.items() if k in names and val is not None}
    if "settings_file" in names:
        kwargs["settings_file"] = str(write_settings(sc, run_dir))
    kwargs.update(extra)
    try:
        cfg = cfg_cls(**kwargs)
        return rig.Stand(cfg)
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
    from firmware.settings import DEFAULTS, LAW_NAMES, bank_name
    from stand.scenario import gear_rate_deg_s, weather_setting

    changes: dict[str, int | str] = {
        "rudder_limit": int(round(sc.autopilot_rudder_limit_deg * RAD / 1e-4)),
        "bank": bank_name(sc.bank),  # the bank the run uses (the firmware's default is paper)
        "law": LAW_NAMES.index(sc.law),
        "weather": weather_setting(sc.weather),  # `[autopilot] weather`: off 0, 1..7, auto 8 (the sea law)
        # the order's rate limit at the gear's rate (0.1 deg/s)
        "gear_rate": max(1, int(round(gear_rate_deg_s(sc.plant, sc.steering) * 10))),
    }
    if sc.rot_deg_s is not None:  # `[autopilot] rot_deg_s`: the preset rate of turn, 3.125e-8 rad/s
        changes["rot"] = int(round(sc.rot_deg_s * RAD / 3.125e-8))
    if sc.switching == "plain":
        # the paper's rule: no hysteresis band, no dwell time, and on a switch the new gains act on the kept
        # integrator (no bumpless re-seeding)
        changes.update(hysteresis=0, dwell=0, bumpless=0)
    return DEFAULTS.with_changes(**changes)


def weather_words(weather: str) -> str:
    """The autopilot's weather setting (yaw deadband), in words (report)."""
    if weather == "off":
        return "off (no yaw deadband)"
    if weather == "auto":
        return "auto (the sea law: yaw-activity detector, wave filter, helm observer)"
    return f"manual {weather} (yaw deadband {int(weather) * 0.25:g} deg)"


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


def u_nom_of(sc: Scenario) -> float:
    """The ship's nominal speed (the speed profile is the ship's, whatever bank steers it)."""
    from plant_emulator.plant import DEFAULT_SPEED

    return float(DEFAULT_SPEED[sc.plant])


def rudder_limit_of(sc: Scenario) -> float:
    """The steering gear's stops (the plots' limits), deg."""
    try:
        return sc.gear_max_deg
    except ValueError:
        return DEFAULT_RUDDER_LIMIT_DEG.get(sc.plant, 10.0)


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
    plots: bool = True  # plots/*.png (a campaign's runs leave them out by default: `stand campaign`)
    extra_plots: list[Path] = dataclasses.field(default_factory=list)  # a mode's own plots (track mode)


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


FAILED_FILE = "FAILED"
# what a run writes in its folder: a new run removes these first, so no file of an earlier run is left beside
# the new one (other files in the folder stay)
RUN_FILES = (
    "candump.log", "nmea0183.log", "candump.log.gz", "nmea0183.log.gz", "timeseries.csv", "timeline.csv",
    "metrics.json", "report.md", "scenario.toml", SETTINGS_FILE, FAILED_FILE, "track.csv",
)  # fmt: skip


def clear_run_folder(out_dir: Path) -> None:
    """Remove an earlier run's files (RUN_FILES and plots/*.png) from a run folder."""
    for name in RUN_FILES:
        (out_dir / name).unlink(missing_ok=True)
    for png in (out_dir / "plots").glob("*.png"):
        png.unlink(missing_ok=True)


def mark_failed(out_dir: Path, sc: Scenario, exc: BaseException) -> None:
    """A run that failed leaves a folder that says so: the FAILED file (the error in one line) and a
    report.md that starts with it; no metrics.json, so nothing reads it as a finished run."""
    what = f"{type(exc).__name__}: {exc}" if str(exc) else type(exc).__name__
    try:
        (out_dir / "metrics.json").unlink(missing_ok=True)
        (out_dir / FAILED_FILE).write_text(f"run failed: {what}\n", encoding="utf-8")
        (out_dir / "report.md").write_text(
            f"# FAILED: {sc.name}\n\nThis run failed and its folder is incomplete: {what}\n\n"
            "The files beside this report are what the run wrote before it failed.\n",
            encoding="utf-8",
        )
    except OSError:
        pass  # the folder itself is the problem (the run's own error says so)


def run(sc: Scenario, out_dir: Path, setup: RunSetup | None = None) -> dict[str, Any]:
    """Run a scenario to its end; write the run folder; return the metrics.

    A run that fails (the stand cannot be set up, an error in the loop or while writing) marks its folder
    failed (`mark_failed`) and raises; Ctrl-C in the loop is not a failure (the folder of what was run is
    written, `interrupted` in metrics.json)."""
    out_dir.mkdir(parents=True, exist_ok=True)
    clear_run_folder(out_dir)
    try:
        return _run(sc, out_dir, setup or RunSetup())
    except BaseException as exc:
        mark_failed(out_dir, sc, exc)
        raise


def _run(sc: Scenario, out_dir: Path, setup: RunSetup) -> dict[str, Any]:
    (out_dir / "plots").mkdir(exist_ok=True)
    wps = setup.waypoints if setup.waypoints is not None else route_of(sc)
    initial = dict(sc.initial)
    if wps:
        initial.setdefault("lat", wps[0].lat)
        initial.setdefault("lon", wps[0].lon)
        a, b = wps[0], wps[1] if len(wps) > 1 else wps[0]
        initial.setdefault("heading_deg", R.inverse(a.lat, a.lon, b.lat, b.lon)[1])
    if sc.autopilot == "c" and (sc.can or "inproc").split(":")[0] not in ("inproc", "virtual"):
        sc.wiring = "n2k"  # the only wiring of the C node as its own process (stand.rig): as run
    (out_dir / "scenario.toml").write_text(dumps(sc), encoding="utf-8")

    factory = setup.stand_factory or make_stand
    tstate: dict[str, Any] | None = None
    if sc.mode == "track":
        if not wps or len(wps) < 2:
            raise ScenarioError("track mode needs a route of at least two waypoints ([route])")
        from stand import track as T

        tstate = {"nav": T.has_nav()}
        if tstate["nav"]:  # a set radius the rudder cannot make at the run's speed: widened, and said so
            from firmware.node import build_config

            asked = sc.turn_radius_m
            note = T.widen_radius(sc, build_config(sc.bank, sc.beta, sc.ts, autopilot_settings(sc)))
            if note:
                tstate["asked"] = asked
                # the navigator sequences at its arrival circle: at least the wider arc's nearest approach to
                # its waypoint + 100 m (the plotter's circles are kept so, stand.track.arrival_bounds_m)
                lo = max((T.arrival_bounds_m(c, sc.turn_radius_m or 0.0)[0]
                          for c in T.course_changes_deg(T.plotter_route(wps)) if abs(c) >= T.TURN_MIN_DEG),
                         default=0.0)
                if lo > sc.arrival_radius_m:
                    note += (f" The navigator's arrival circle {sc.arrival_radius_m:g} m is "
                             f"{math.ceil(lo):g} m (the arc's nearest approach to its waypoint + 100 m).")
                    sc.arrival_radius_m = float(math.ceil(lo))
                setup.notes.append(note)
        make: Any = factory  # make_stand (or a factory taking StandConfig settings as keywords)
        # the plotter's arrival circles are the navigator's (where the run's legs turn), at a turn within
        # what lets the core's wheel-over come first (stand.track.arrival_bounds_m)
        route = T.plotter_route(wps, navigator(sc, wps, u_nom_of(sc)), sc.turn_radius_m)
        stand: StandAPI = make(sc, out_dir, initial, plotter_route=route, plotter_via=sc.plotter)
    else:
        stand = factory(sc, out_dir, initial)
    u_nom = u_nom_of(sc)
    limit_deg = rudder_limit_of(sc)
    if wps and sc.speed_profile == "paper":
        initial.setdefault("speed_m_s", R.HARBOUR_FRACTION * u_nom)
    nav = navigator(sc, wps, u_nom) if wps else None
    rec = M.Recorder(every_s=sc.record_every_s)
    officer = WatchOfficer(stand, lambda what: rec.note(stand.sim_time, what), nav, u_nom=u_nom,
                           speed_order=initial.get("speed_m_s"), start=initial,
                           stop_on_arrival=setup.stop_on_arrival, record_order=rec.order)
    dispatcher = EventDispatcher(stand, officer, sc.events, sc.source)
    meter = None
    if tstate is not None:
        from stand import track as T

        officer.headings = not tstate["nav"]
        meter = T.TrackMeter(stand.plotter)  # type: ignore[attr-defined]
    duration = sc.duration_s
    if duration is None and nav is not None:
        slowest = 0.3 * u_nom
        duration = sum(nav.leg_lengths_m) / slowest + 3600.0  # a cap, should the ship never arrive
    assert duration is not None
    estimate = None
    if nav is not None and sc.duration_s is None:
        estimate = sum(nav.leg_lengths_m) / (0.85 * u_nom)
    progress = _Progress(setup.progress, estimate or duration, sc.name)

    officer.last = dict(stand.snapshot() or {})
    at_start = any(e.action in ("speed", "stw", "rpm") and e.t == 0 for e in sc.events)
    if officer.speed_order is not None and not at_start:
        stand.set_speed_order(officer.speed_order)
    panel_notes = stand.panel.notes  # the panel's follow-up (re-sent, given up): to the timeline
    interrupted = False
    wall0 = time.perf_counter()
    cpu0 = time.process_time()
    next_progress = 0
    try:
        while True:
            t = stand.sim_time
            dispatcher.due(t)
            officer.navigate(t)
            if officer.arrived():
                break
            if tstate is not None:
                T.watch(officer, sc, tstate)
            officer.press_next()
            officer.check_engage(t)
            stand.tick()
            if panel_notes:  # the panel's follow-up at the start of the tick (bus/devices/panel.py)
                for text in panel_notes:
                    rec.note(t, text)
                panel_notes.clear()
            snap = stand.snapshot()
            officer.last = snap
            n_rows = len(rec.rows)
            rec.tick(snap, officer.leg, officer.speed_order)
            if meter is not None and len(rec.rows) > n_rows:
                meter.sample(snap["t"], snap["lat"], snap["lon"], math.degrees(snap["heading"]), officer.leg)
            tt = stand.sim_time
            if rec.ticks >= next_progress:
                next_progress = rec.ticks + 500
                progress.update(tt, time.perf_counter() - wall0, officer.progress())
            if tt >= duration - 1e-9:
                if nav is not None and not nav.done:
                    officer.note("end of the run before arrival")
                break
    except KeyboardInterrupt:
        # Ctrl-C (or SIGTERM, see install_sigterm): stop here and still write the run folder of what was run
        interrupted = True
        officer.note("interrupted by the user: the run folder holds the run up to here")
    finally:
        wall_time = time.perf_counter() - wall0
        cpu_time = time.process_time() - cpu0
        progress.update(stand.sim_time, wall_time)
        progress.stop()
        try:
            stats = _stats(stand)
        finally:
            stand.close()
    sim_time = stand.sim_time
    legs = officer.legs()
    extra: dict[str, Any] = {
        "scenario": sc.name,
        "plant": sc.plant,
        "bank": sc.bank,
        "beta": sc.beta,
        "switching": sc.switching,
        "switching_rule": switching_rule(sc),
        # the core's behaviour: the integer core (its C and Python builds are bit-exact) or the twin; which
        # build stepped is `core_build` (scripts/run-folder-digest leaves it out, as the wall time)
        "core": "twin" if sc.core == "twin" else "fixed",
        "core_build": stand.core_build,
        "law": sc.law,
        "weather": sc.weather,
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
    if stand.core_notice:
        extra["core_notice"] = stand.core_notice
    if sc.autopilot == "pil":
        extra["autopilot"] = "pil (the firmware in C on QEMU's Cortex-M4, firmware/pil.py)"
    if stats:
        extra["stand_stats"] = stats
    panel_counters = _panel_counters(stand)
    if panel_counters:
        extra["panel"] = panel_counters
    metrics = M.compute(rec, legs, sim_time, wall_time, extra)
    if nav is not None and legs is not None:
        M.leg_details(metrics, legs, nav.waypoints, nav.leg_lengths_m, officer.leg_courses, rec.switch_times)
    if meter is not None and tstate is not None:
        _track_outputs(out_dir, meter, metrics, sc, nav, tstate, setup, stand)
    write_outputs(out_dir, rec, metrics, sc, wps, u_nom, limit_deg, setup)
    return metrics


def _track_outputs(out_dir: Path, meter: Any, metrics: dict[str, Any], sc: Scenario, nav: R.Navigator | None,
                   tstate: Mapping[str, Any], setup: RunSetup, stand: Any) -> None:
    """Track mode (stand/track.py): track.csv, the per-leg track figures in metrics.json, the plotter's
    counters, the plots of the cross-track error and the track beside the route, the report's note."""
    from stand import track as T

    meter.write_csv(out_dir / T.TRACK_FILE)
    per_leg, turns = T.leg_metrics(meter, len(metrics["legs"]), sc.turn_radius_m,
                                   nav.leg_lengths_m if nav is not None else [])
    for lg, extra in zip(metrics["legs"], per_leg, strict=False):
        lg.update(extra)
    metrics["mode"] = "track"
    metrics["track"] = T.summary(per_leg, turns)
    metrics["plotter"] = {"via": sc.plotter, **stand.plotter.counters()}
    metrics["track"]["nav_mode"] = bool(tstate.get("engaged"))  # the autopilot's status showed NAV
    wire = {"n2k": "129283, 129284, 129285", "n0183": "APB, XTE, RMB, RTE, WPL",
            "both": "129283, 129284, 129285 and APB, XTE, RMB, RTE, WPL"}[sc.plotter]
    setup.notes.append(
        "Track mode: the chart plotter (bus/devices/plotter.py) holds the route and sends the cross-track "
        f"error and bearings ({wire}); "
        + ("the autopilot steered the plotter's track in NAV mode."
           if tstate.get("engaged") else
           "the autopilot did not enter NAV mode (none in this firmware, or track control not taken): the "
           "ship was steered by the navigator's headings (heading mode) while the plotter measured; the "
           "cross-track figures are those of heading mode.")
    )
    if setup.plots:
        setup.extra_plots.extend(T.plot(meter, out_dir / "plots"))


def navigator(sc: Scenario, wps: list[R.Waypoint], u_nom: float) -> R.Navigator:
    """The officer's navigator for the route: a shortened crossing has a smaller arrival circle
    (`route.short_arrival_m`), a shorter harbour segment, and puts the wheel over before a turn at the turning
    radius of the preset rate of turn (docs/stand.md "The quick crossing")."""
    return R.Navigator(
        list(wps),
        arrival_radius_m=R.short_arrival_m(wps, sc.duration_scale, sc.arrival_radius_m),
        profile=R.SpeedProfile(u_nom, sc.speed_profile, harbour_m=R.HARBOUR_KM * 1000.0 * sc.duration_scale),
        leg_offset=(sc.leg - 1) if sc.leg else 0,
        turn_radius_m=R.turn_radius_m(0.8 * u_nom, sc.rot_deg_s) if sc.duration_scale < 1.0 else None,
    )


def _panel_counters(stand: StandAPI) -> dict[str, int] | None:
    """The bridge panel's follow-up counters when it sent a command again or gave one up (else None: a run
    whose commands were all confirmed at once keeps the run folder it had before the follow-up)."""
    c = dict(stand.panel.counters())
    return c if c.get("resent") or c.get("unconfirmed") else None


def _stats(stand: StandAPI) -> dict[str, Any] | None:
    """The stand's counters as JSON values (None when they cannot be written)."""
    try:
        return json.loads(json.dumps(stand.counters(), default=str))
    except (TypeError, ValueError):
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
    from stand.report import write_report

    rec.write_csv(out_dir / "timeseries.csv")
    (out_dir / "metrics.json").write_text(
        json.dumps(metrics, indent=2, allow_nan=False, default=float) + "\n", encoding="utf-8"
    )
    pl = []
    if setup.plots:
        from stand import plots

        pl = plots.plot_all(
            rec.columns(),
            out_dir / "plots",
            waypoints=wps or (),
            rudder_limit_deg=limit_deg,
            u_nom=u_nom,
            chart=sc.duration_scale >= 1.0,  # a shortened route is a sketch: the real coast does not fit it
        )
        pl += setup.extra_plots
    setup_rows = {
        "scenario": f"{sc.name} ({sc.description})" if sc.description else sc.name,
        "plant": sc.plant,
        "steering gear": sc.steering,
        "bank": f"{sc.bank}" + (f", beta {sc.beta:g} s" if sc.beta else ""),
        "switching": switching_rule(sc),
        "control law": "the planned turn (reference model, Nomoto feedforward, rate damping)"
        if sc.law == "planned"
        else "the paper's PID (setpoint ramp and prefilter)",
        "weather": weather_words(sc.weather),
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
        "sea": _sea_text(sc),
        "seed": sc.seed,
    }
    notes = list(setup.notes)
    if metrics.get("core_notice"):
        notes.append(f"Core: {metrics['core_notice']}.")
    pc = metrics.get("panel")
    if pc:
        notes.append(
            f"Bridge panel: {pc['resent']} command(s) sent again because the autopilot's status did not show "
            f"them within {CONFIRM_S:g} s ({pc['confirmed_after_resend']} then confirmed), "
            f"{pc['unconfirmed']} given up (the timeline says which)."
        )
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
