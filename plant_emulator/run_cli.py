"""`ship-plant run`'s command line: its arguments, the run loop around `PlantNode`, and the timeline.

The timeline (`--event T:ACTION[=ARG]`, `--timeline FILE`; `plant_emulator/timeline.py` has the syntax) acts
at the first tick whose simulated time is T or later, before that tick's frames: plant events on the plant
(speed/rpm orders through the node's pending orders, sensor and steering-gear faults through the plant's
failure API), operator events through a bridge-panel node in this process (`bus.devices.panel.BridgePanel`,
its own NMEA 2000 device with its own NAME and address claim, on its own handle of the same bus, exactly as
in `stand.rig`; imported only when the timeline has operator events). In lockstep the plant waits until
the panel's frames have come back on its own handle before it sends the tick's frames, so that the autopilot
has them before that tick's System Time: the same timeline gives the same run.
"""

from __future__ import annotations

import argparse
import math
import signal
import sys
import time
from collections import Counter
from typing import Any

import can

from bus.cli_common import UsageError, can_open_error, number, print_json
from bus.echo import EchoWatch
from bus.n2k import ids
from bus.observed import ObservedBus
from bus.transports.nmea_ports import open_line_port
from events.vocabulary import ACTIONS as VOCABULARY
from events.vocabulary import spike_si

from .node import AUTOPILOT_NAME, PlantNode
from .plant import Plant, PlantConfig
from .sea import WAVE_MODELS, sea_state_number
from .session import PlantSession, SessionError
from .timeline import ACTIONS as PLAYABLE
from .timeline import Event, TimelineError, collect


# ---- console ---------------------------------------------------------------------------------------------
def add_run_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--can", default="zenoh", metavar="SPEC",
                   help="CAN bus: socketcan:vcan0 | virtual:NAME (in this process only) | zenoh[:ENDPOINT] "
                        "(default zenoh: tcp/127.0.0.1:7447, where `autopilot run` meets it by default)")
    p.add_argument("--nmea", default="udp:127.0.0.1:10110", metavar="SPEC",
                   help="NMEA 0183 port: udp:HOST:PORT | tcp:HOST:PORT | tcp-server:HOST:PORT | "
                        "serial:DEVICE | "
                        "zenoh[:ENDPOINT] | local:NAME | none (default udp:127.0.0.1:10110)")
    p.add_argument("--heading-from", choices=("n0183", "n2k"), default="n0183",
                   help="where the autopilot takes the heading from: NMEA 0183 HDT/ROT or NMEA 2000 "
                        "127250/127251")
    p.add_argument("--speed-from", choices=("n0183", "n2k"), default="n0183",
                   help="NMEA 0183 VHW or NMEA 2000 128259")
    p.add_argument("--clock", choices=("lockstep", "realtime"), default="realtime",
                   help="lockstep: this plant is the time master, one tick per autopilot answer (126992 "
                        "System Time each tick; the autopilot must run --clock lockstep too); realtime: both "
                        "on the wall clock (default)")
    p.add_argument("--model", choices=("container", "paper"), default="container",
                   help="plant model: container (Son & Nomoto, default) or paper (the paper's Nomoto plant)")
    p.add_argument("--steering", choices=("mss", "paper"), help="steering-gear profile (default per model)")
    p.add_argument("--sea", default="0", metavar="STATE",
                   help="sea state 0-9 (WMO: wind and waves of the Beaufort table, as the stand's [sea] "
                        "state), or its name: calm, smooth, slight, moderate, rough, very-rough, high, "
                        "very-high, phenomenal (default 0)")
    p.add_argument("--wind", type=float, metavar="M/S",
                   help="mean wind speed instead of the sea state's (its waves stay), m/s")
    p.add_argument("--wind-from", type=float, default=0.0, metavar="DEG",
                   help="where the wind blows from, degrees true (default 0)")
    p.add_argument("--wave-model", choices=WAVE_MODELS, default=WAVE_MODELS[0],
                   help="wave yaw: resonator (narrow-band at the encounter frequency, default) or "
                        "gauss-markov (the broadband moment before issue 12; the stand's [sea] wave_model)")
    p.add_argument("--speed", type=float, help="initial speed, m/s")
    p.add_argument("--heading", type=float, default=0.0, help="initial heading, degrees true")
    p.add_argument("--seed", type=int, default=0,
                   help="random seed of the sea and the sensor noise (default 0)")
    p.add_argument("--h", type=number(0, 1, lo_open=True, unit="s"), default=0.1,
                   help="plant step, s, (0, 1] (default 0.1)")
    p.add_argument("--ts", type=number(0, 10, lo_open=True, unit="s"), default=0.1,
                   help="tick (control period), s; a multiple of h")
    p.add_argument("--duration", type=number(0, 1e9, lo_open=True, unit="s"), default=60.0,
                   help="simulated seconds to run (default 60)")
    p.add_argument("--answer-timeout", type=number(0, 3600, lo_open=True, unit="s"), default=1.0,
                   help="lockstep: wall seconds to wait for the autopilot's answer before a missed tick")
    p.add_argument("--wait-autopilot", type=number(0, 86400, unit="s"), default=10.0,
                   help="wall seconds to wait at start for the autopilot's address claim (default 10)")
    p.add_argument("--autopilot-name", type=number(0, 2**64 - 1, integer=True, base=0),
                   default=AUTOPILOT_NAME,
                   help="NAME whose 127245 orders the steering gear follows (default the autopilot's)")
    p.add_argument("--marker", choices=("auto", "on", "off"), default="auto",
                   help="lockstep: send $PSSTK tick markers after each tick's sentences "
                        "(auto: on a non-local port)")
    p.add_argument("--event", action="append", metavar="T:ACTION[=ARG]",
                   help="timeline event at simulated time T s (repeatable), the event language of a "
                        "scenario (docs/events.md), e.g. 20:engage, 40:heading=30, 41:heading_change=-15, "
                        "300:speed=9.0, 500:fault=dropout,gyro,3, 600:clear=gyro, 601:ack; actions: "
                        + ", ".join(f"{a} ({VOCABULARY[a].acts_on})" for a in PLAYABLE))
    p.add_argument("--timeline", metavar="FILE",
                   help="timeline file (TOML, a scenario's [[event]] tables), before the --event ones")
    p.add_argument("--no-autopilot", action="store_true",
                   help="real time: run the plant alone (a sensor feed), without the error when no autopilot "
                        "was heard")
    p.add_argument("--json", action="store_true", help="print a JSON summary at exit")


def _finite(name: str, v: float | None, positive: bool = False) -> None:
    if v is None:
        return
    if not math.isfinite(v) or (positive and v <= 0):
        raise UsageError(f"--{name} {v!r} must be a finite{' positive' if positive else ''} number")


def run_cli(args: argparse.Namespace) -> int:
    for n in ("h", "ts", "duration", "answer_timeout"):
        _finite(n.replace("_", "-"), getattr(args, n), positive=True)
    _finite("heading", args.heading)
    n = args.ts / args.h
    if abs(n - round(n)) > 1e-9 or round(n) < 1:
        raise UsageError(f"--ts {args.ts} must be a multiple of --h {args.h}")
    _finite("speed", args.speed, positive=True)
    if getattr(args, "no_autopilot", False) and args.clock == "lockstep":
        raise UsageError("--no-autopilot: a lockstep plant steps only with an autopilot's answers; use "
                         "--clock realtime to run the plant alone")
    _finite("wind", args.wind)
    _finite("wind-from", args.wind_from)
    events = collect(getattr(args, "event", None), getattr(args, "timeline", None))
    step = args.ts if args.clock == "lockstep" else args.h
    check_times(events, args.duration, step)
    try:
        plant = Plant(PlantConfig(model=args.model, h=args.h, steering=args.steering, speed=args.speed,
                                  heading=math.radians(args.heading) % (2 * math.pi),
                                  sea=sea_state_number(args.sea), wind_speed=args.wind,
                                  wind_from=math.radians(args.wind_from) % (2 * math.pi),
                                  seed=args.seed, wave_model=args.wave_model))
    except (ValueError, KeyError) as exc:
        raise UsageError(str(exc)) from None
    check_orders(events, plant)
    return _run(args, plant, events)


# ---- the timeline ----------------------------------------------------------------------------------------
def check_times(events: list[Event], duration: float, step: float) -> None:
    """Every given event must fall on a tick of the run (an automatic clear may fall after the end)."""
    n_ticks = int(round(duration / step))
    last = (n_ticks - 1) * step
    for e in events:
        if not e.derived and e.t > last + 1e-9:
            raise TimelineError(f"{e.describe()}: at {e.t:g} s, after the run's last tick ({last:g} s; "
                                f"--duration {duration:g})")


def check_orders(events: list[Event], plant: Plant) -> None:
    """Speed and rpm orders the engine cannot take are user errors before the run, not a crash in it."""
    for e in events:
        try:
            if e.action in ("speed", "stw"):
                plant.engine.rpm_for_speed_order(e.params["speed_m_s"])
            elif e.action == "rpm":
                plant.engine.check_rpm_order(float(e.params["rpm"]))
        except ValueError as exc:
            raise TimelineError(f"{e.describe()}: {exc}") from None


class EventPlayer:
    """Applies the scheduled events at the first tick whose simulated time is theirs or later."""

    def __init__(self, events: list[Event], node: Any, panel: Any = None) -> None:
        self.events = events
        self.node = node
        self.panel = panel
        self.i = 0
        self.applied: list[dict[str, Any]] = []
        self.commands = 0  # operator commands sent by the panel

    def apply_due(self, sim_t: float) -> int:
        """Apply what is due at `sim_t`; returns the number of operator commands sent."""
        events = self.events
        sent = 0
        while self.i < len(events) and events[self.i].t <= sim_t + 1e-9:
            e = events[self.i]
            self.i += 1
            self.apply(e)
            self.applied.append({"t": round(sim_t, 6), "event": e.text})
            if e.operator:  # an engage with a heading is two commands
                sent += 2 if e.action == "engage" and "heading_deg" in e.params else 1
        self.commands += sent
        return sent

    def apply(self, e: Event) -> None:
        a, p = e.action, e.params
        node = self.node
        plant = node.plant
        if a == "speed":
            node.pending_speed, node.pending_rpm, node.pending_stw = p["speed_m_s"], None, None
        elif a == "stw":
            node.pending_stw, node.pending_speed, node.pending_rpm = p["speed_m_s"], None, None
        elif a == "rpm":
            node.pending_rpm, node.pending_speed, node.pending_stw = float(p["rpm"]), None, None
        elif a == "fault":
            fault = p["fault"]
            if fault == "gear_failure":
                mode = p.get("mode", "stuck")
                value = p.get("value")
                if mode == "offset" and value is not None:
                    value = math.radians(float(value))  # the language's degrees; the gear's rad
                plant.inject("gear", mode, value=None if value is None else float(value))
            elif fault == "spike":
                plant.inject(p["sensor"], "spike", magnitude=spike_si(p["sensor"], p["magnitude"]),
                             count=int(p.get("count", 1)))
            else:
                plant.inject(p["sensor"], fault)
        elif a == "clear":
            if "sensor" in p:
                plant.clear(p["sensor"])
            else:  # the gear's failures: all, or one mode
                plant.clear("gear", p.get("mode"))
        else:
            panel = self.panel
            if panel is None:  # pragma: no cover - _run opens a panel whenever there are operator events
                raise RuntimeError(f"operator event {e.text!r} without a bridge panel")
            if a == "engage":
                panel.engage()
                if "heading_deg" in p:
                    panel.set_heading(math.radians(float(p["heading_deg"])))
            elif a == "standby":
                panel.standby()
            elif a == "ack":
                panel.ack()
            elif a == "heading":
                way = p.get("dir", "short")
                panel.set_heading(math.radians(float(p["heading_deg"])), None if way == "short" else way)
            elif a == "radius":
                panel.set_radius(float(p["radius_m"]))
            elif a == "turn_rate":
                panel.set_rate_of_turn(math.radians(float(p["rate_deg_min"]) / 60.0))
            elif a == "heading_change":
                panel.change_heading(math.radians(float(p["delta_deg"])))
            elif a == "rudder_limit":
                panel.set_rudder_limit(math.radians(float(p["limit_deg"])))
            elif a == "trial":
                panel.trial(math.radians(float(p.get("amplitude_deg", 0.0))))
            else:  # pragma: no cover - the parser knows every action
                raise RuntimeError(f"unknown action {a!r}")


class PanelWatch:
    """The autopilot's status frames as the panel receives them, for the `--json` summary.

    Each 65300 (status extension) from the autopilot's address is counted (alarm bits, controller, mode) and
    dated with the simulated time of the autopilot step that sent it: in lockstep the autopilot sends its
    127245 answer and then its status in one step, so a 65300 belongs to the tick of the last 127245 before
    it (the same run gives the same dates, however late a frame arrives). In real time: the plant's time.
    """

    def __init__(self, panel: Any, alarm_names: dict[int, str], *, ts: float, lockstep: bool,
                 sim_time: Any) -> None:
        from bus.n2k.proprietary import ALARMS_PGN, STATUS_PGN, WideAlarms, decode_status

        self.panel = panel
        self.alarm_names = alarm_names
        self.ts = ts
        self.lockstep = lockstep
        self.sim_time = sim_time
        self._status_pgn = STATUS_PGN
        self._decode = decode_status
        self._alarms_pgn = ALARMS_PGN
        self._wide = WideAlarms()  # 65302 before a 65300: NAV's alarm bits 8-13
        self.answers = 0  # the autopilot's 127245 frames seen: its lockstep steps
        self.frames = 0
        self.alarm_frames: Counter[str] = Counter()
        self.controllers: Counter[int] = Counter()
        self.modes: Counter[int] = Counter()
        self.history: list[dict[str, Any]] = []
        self._key: tuple[int, ...] | None = None

    def names(self, bits: int) -> list[str]:
        return [name for bit, name in sorted(self.alarm_names.items()) if bits & bit] + \
            [f"bit{b}" for b in range(16) if bits & (1 << b) and (1 << b) not in self.alarm_names]

    def on_frame(self, msg: can.Message) -> None:
        aid = msg.arbitration_id
        pgn = ids.pgn_of(aid)
        if not msg.is_extended_id or ids.is_pdu1(pgn):
            return  # the status frames are PDU2
        if pgn != 127245 and pgn != self._status_pgn and pgn != self._alarms_pgn:
            return
        ap = self.panel.autopilot_address()
        if ap is None or aid & 0xFF != ap:
            return
        if pgn == 127245:
            self.answers += 1
            return
        if pgn == self._alarms_pgn:
            self._wide.alarms(bytes(msg.data))
            return
        dec = self._decode(bytes(msg.data))
        if dec is None:
            return
        d = self._wide.status(dec)
        self.frames += 1
        t = max(0, self.answers - 1) * self.ts if self.lockstep else self.sim_time()
        for name in self.names(d["alarms"]):
            self.alarm_frames[name] += 1
        self.controllers[d["controller"]] += 1
        self.modes[d["mode"]] += 1
        key = (d["mode"], d["controller"], d["alarms"], d["alarmsUnacked"])
        if key != self._key and len(self.history) < 1000:
            self._key = key
            self.history.append({"t": round(t, 6), "mode": d["mode"], "controller": d["controller"],
                                 "alarms": self.names(d["alarms"]),
                                 "unacked": self.names(d["alarmsUnacked"])})

    def summary(self) -> dict[str, Any]:
        panel = self.panel
        ext = panel.ext
        st = panel.status
        last = None
        if ext:
            last = {"mode": ext["mode"], "controller": ext["controller"], "switches": ext["switches"],
                    "alarms": self.names(ext["alarms"]), "unacked": self.names(ext["alarmsUnacked"]),
                    "heading_to_steer": st.get("heading_to_steer"), "rudder_limit": st.get("rudder_limit"),
                    "vessel_heading": st.get("vessel_heading")}
        return {"address": panel.node.address, "name": f"0x{panel.name.value:016X}",
                "commands_sent": panel.sent, "follow_up": panel.counters(),
                "follow_up_notes": list(panel.notes), "autopilot_address": panel.autopilot_address(),
                "status_frames": panel.status_frames, "ext_frames": self.frames,
                "ext_frames_with_alarm": dict(sorted(self.alarm_frames.items())),
                "ext_frames_per_controller": {str(k): v for k, v in sorted(self.controllers.items())},
                "ext_frames_per_mode": {str(k): v for k, v in sorted(self.modes.items())},
                "last": last, "history": self.history}


def _alarm_names() -> dict[int, str]:
    """Alarm bit -> name, from the 65300 row's bit lookup (the bus's vocabulary: no import of firmware/)."""
    from bus.n2k.pgns import BITLOOKUPS

    return {1 << bit: name for bit, name in BITLOOKUPS["STEERING_STAND_ALARM"].items()}


def _open_panel(args: argparse.Namespace, clock: Any, pending: EchoWatch,
                tick_s: float | None) -> tuple[Any, ObservedBus, can.BusABC]:
    """The bridge panel on its own handle of the bus: it notes every frame it sends in `pending` (until the
    plant's handle has seen it come back); the caller adds an `on_recv` observer (the `PanelWatch`)."""
    from bus.devices.panel import BridgePanel
    from bus.transports.can_spec import open_can

    try:
        real = open_can(args.can)
    except (ValueError, OSError, can.CanError) as exc:
        raise UsageError(can_open_error(args.can, exc) + " (bridge panel)") from None
    handle = ObservedBus(real, on_send=[pending.sent], name="panel")
    return BridgePanel(handle, clock, args.autopilot_name, tick_s=tick_s), handle, real


# ---- the run -------------------------------------------------------------------------------------------
def _open(args: argparse.Namespace) -> tuple[can.BusABC, Any]:
    from bus.transports.can_spec import open_can

    try:
        bus = open_can(args.can)
    except (ValueError, OSError, can.CanError) as exc:
        raise UsageError(can_open_error(args.can, exc)) from None
    port = None
    if args.nmea != "none":
        try:
            port = open_line_port(args.nmea)
        except (ValueError, OSError) as exc:
            bus.shutdown()
            raise UsageError(f"--nmea {args.nmea}: {exc}") from None
    return bus, port


def _run(args: argparse.Namespace, plant: Plant, events: list[Event] | None = None) -> int:
    events = events or []
    bus, port = _open(args)
    lockstep = args.clock == "lockstep"
    uses_0183 = args.heading_from == "n0183" or args.speed_from == "n0183"
    marker = args.marker == "on" or (args.marker == "auto" and lockstep and uses_0183
                                     and not args.nmea.startswith("local:"))
    stopping = [False]
    wants_panel = any(e.operator for e in events)
    pending = EchoWatch()  # the panel's frames not yet seen by the plant's handle
    panel = panel_bus = watch = None
    # the plant's handle ticks off the panel's frames as they come back
    node_bus: can.BusABC = ObservedBus(bus, on_recv=[pending.seen]) if wants_panel else bus

    def _stop(signum: int, frame: Any) -> None:
        stopping[0] = True

    def _service_panel() -> None:
        if panel is not None:
            panel.service(0.0)

    signal.signal(signal.SIGTERM, _stop)
    signal.signal(signal.SIGINT, _stop)
    try:
        t_wall0 = time.monotonic()
        if lockstep:
            node = PlantNode(plant, node_bus, port, ts=args.ts, heading_from=args.heading_from,
                             speed_from=args.speed_from, autopilot_name=args.autopilot_name, marker=marker,
                             answer_timeout=args.answer_timeout)
        else:
            node = PlantNode(plant, node_bus, port, ts=plant.h, heading_from=args.heading_from,
                             speed_from=args.speed_from, autopilot_name=args.autopilot_name,
                             clock=lambda: time.time(), lockstep=False)
        if wants_panel:
            panel, panel_handle, panel_bus = _open_panel(args, node.clock, pending,
                                                         args.ts if lockstep else None)
            panel.keep_history = False
            watch = PanelWatch(panel, _alarm_names(), ts=node.ts, lockstep=lockstep,
                               sim_time=lambda: node.sim_t)
            panel_handle.on_recv.append(watch.on_frame)
        # the boot, the address claims and the panel's settle: the plant-side session (session.py)
        # status_sync: after each tick the panel's view has every answer the gear has (`catch_up`), so that
        # its follow-up judges the autopilot's status, not its own handle's lag (a flake under load)
        session = PlantSession(node, panel, pending=pending, wall=args.answer_timeout,
                               status_sync=lockstep and panel is not None)
        player = EventPlayer(events, node, panel)
        if lockstep:
            try:
                booted = session.boot(external=True, deadline=args.wait_autopilot, stop=lambda: stopping[0])
            except SessionError as exc:
                within = f"{args.can} within {args.wait_autopilot:g} s (--wait-autopilot)"
                if exc.reason == "panel_blind":
                    raise UsageError(f"the bridge panel did not see the autopilot's address claim on "
                                     f"{within}") from None
                raise UsageError(f"no autopilot (NAME 0x{args.autopilot_name:016X}) claimed an address on "
                                 f"{within}") from None
            if booted and panel is not None:
                session.settle()  # the panel's claim is on the bus before the first System Time
            n_ticks = int(round(args.duration / args.ts))
            t_run0 = time.monotonic()
            for _ in range(n_ticks):
                if stopping[0]:
                    break
                due = player.apply_due(node.sim_t)
                # the panel sends again a command the autopilot's status has not shown (bus/devices/panel.py)
                if panel is not None and panel.follow_up():
                    due = True
                if due:
                    session.settle()
                node.lockstep_tick()
                session.catch_up()
                _service_panel()
            wall = time.monotonic() - t_run0
        else:
            session.start()
            n_ticks = int(round(args.duration / plant.h))
            t_run0 = time.monotonic()
            next_t = t_run0
            last_req = -1.0
            for _ in range(n_ticks):
                if stopping[0]:
                    break
                while True:
                    now = time.monotonic()
                    if now >= next_t:
                        break
                    node.dispatch(min(next_t - now, 0.05))
                if node.gear.claimed and node.autopilot_address() is None and now - last_req > 1.0:
                    node.request_claims()
                    last_req = now
                player.apply_due(node.sim_t)
                if panel is not None:
                    panel.follow_up()
                pending.clear()  # no lockstep: nothing to wait for
                node.publish()
                node.dispatch(0.0)
                _service_panel()
                node.answered = True  # no handshake in real time
                node.advance()
                next_t += plant.h
            wall = time.monotonic() - t_run0
        _service_panel()
        summary = node.summary()
        summary["wall_s"] = wall
        summary["ticks_per_s"] = summary["ticks"] / wall if wall > 0 else None
        summary["clock"] = args.clock
        summary["wait_s"] = t_run0 - t_wall0
        summary["events"] = {"given": sum(1 for e in events if not e.derived), "scheduled": len(events),
                             "applied": len(player.applied), "operator_commands": player.commands,
                             "settle_waits": session.command_waits,
                             "settle_timeouts": session.settle_timeouts,
                             "status_waits": session.status_waits,
                             "wait_timeouts": session.timeouts,
                             "log": player.applied}
        if watch is not None:
            summary["panel"] = watch.summary()
    finally:
        if "node" in locals():
            node.close()
        if panel is not None:
            panel.node.bus.shutdown()
        if panel_bus is not None:
            panel_bus.shutdown()
        if node_bus is not bus:
            node_bus.shutdown()
        if port is not None:
            port.close()
        bus.shutdown()
    lonely = None if stopping[0] else _no_autopilot(args, summary)
    if args.json:
        print_json(summary)
    elif lonely is None:
        print(f"ship-plant: {summary['ticks']} ticks, {summary['missed_ticks']} missed, "
              f"{summary['events']['applied']} events applied", file=sys.stderr)
    if lonely is not None:
        print(f"ship-plant: error: {lonely}", file=sys.stderr)
        return 2
    return 0


def _no_autopilot(args: argparse.Namespace, summary: dict[str, Any]) -> str | None:
    """Why the run was not a run with an autopilot, or None. Lockstep: the autopilot answered no tick (no
    127245 from it); real time: it did not claim an address nor send an order (in STANDBY it sends none)."""
    if getattr(args, "no_autopilot", False) or not summary["ticks"]:
        return None
    answers = summary["orders"] + summary["no_orders"]
    if answers or (args.clock != "lockstep" and summary.get("autopilot_address") is not None):
        return None
    hint = (f"start `autopilot run` with the same --can {args.can} (and --nmea, --clock {args.clock})"
            + ("" if args.clock == "lockstep" else ", or --no-autopilot to run the plant alone"))
    if summary.get("autopilot_address") is not None:
        return (f"the autopilot (address {summary['autopilot_address']}) answered none of the "
                f"{summary['ticks']} ticks on {args.can}: {hint}")
    return (f"no autopilot heard on {args.can} in {summary['ticks']} ticks (no 127245 from NAME "
            f"0x{args.autopilot_name:016X}): {hint}")


__all__ = ["EventPlayer", "PanelWatch", "add_run_arguments", "check_orders", "check_times", "run_cli"]
