"""`stand console`: a live terminal view of a running stand (textual).

Shows heading and preset heading, rudder order against rudder angle, speed, the active controller, the mode,
the alarms and bus statistics (frames per second, errors, bus load from the exact frame lengths). Keys
engage and disengage, change the preset heading, change the speed order and acknowledge alarms. Every
command goes through `bus.devices.panel.BridgePanel`: the same 127237 / 65301 frames (or HTC / ACN
sentences) a bridge panel sends, so the console works against any autopilot node on the bus.

Two sources:

* ``--can SPEC`` (and ``--nmea SPEC``): join a running bus (``socketcan:vcan0``, ``zenoh[:ENDPOINT]``, ...)
  as a bridge panel and show what the autopilot and the plant put on it. The engine telegraph is not on this
  bus, so the speed-order keys do nothing there.
* ``--scenario NAME`` (the default, with the shipped ``zigzag``): host a stand in this process with the
  scenario's set-up and play its timeline as `stand run` does (operator actions through the bridge panel,
  engine orders, faults, the navigator of a route; `ScenarioPlayer`), ``--speedup`` times faster than real
  time; your keys act beside it (``--no-events``: the set-up only, you are the officer of the watch).
"""

from __future__ import annotations

import argparse
import math
import time
from pathlib import Path
from typing import Any

import can
from textual.app import App, ComposeResult
from textual.binding import Binding
from textual.containers import Grid
from textual.css.query import NoMatches
from textual.widgets import Footer, Header, Static

from bus.busload import NMEA2000_BITRATE, LoadMeter
from bus.cli_common import UsageError, can_open_error
from bus.devices.panel import BridgePanel
from bus.n2k import ids
from bus.n2k.pgns import PGNS, S16_NA, U16_NA, DecodeError
from bus.nmea0183 import KNOT
from stand.metrics import CONTROLLER_BASE, alarm_list, mode_name

DEG = 180.0 / math.pi
BITRATE = NMEA2000_BITRATE
_RUDDER_RES = PGNS[127245].field("position").resolution
_STW_RES = PGNS[128259].field("speedWaterReferenced").resolution
_HEADING_RES = PGNS[127250].field("heading").resolution


class _Readings(can.Listener):
    """The plant's readings off the panel's node, frame by frame (single-frame PGNs: no reassembly; the
    panel itself sends none of them)."""

    _PGNS = {pgn: PGNS[pgn] for pgn in (127245, 128259, 127250)}

    def __init__(self, source: BusSource) -> None:
        self.source = source

    def on_message_received(self, msg: can.Message) -> None:
        _, pgn, src, _ = ids.split_plain(msg.arbitration_id)
        d = self._PGNS.get(pgn)
        if d is None:
            return
        try:
            raw = d.decode(bytes(msg.data))
        except DecodeError:
            return
        self.source.on_reading(pgn, src, raw)


class BusSource:
    """A bridge panel on a bus: status decoded from the autopilot's 127237 / 65300 / 127245 and the plant's
    127245 (rudder angle), 128259 (speed) and 127250 (heading)."""

    can_speed = False

    def __init__(self, panel: BridgePanel, clock: Any = time.monotonic) -> None:
        self.panel = panel
        self.clock = clock
        self.seen: dict[str, float | None] = {"rudder_angle": None, "stw": None, "heading": None}
        self.meter = LoadMeter()  # every frame the panel's node receives and sends, with its exact length
        self._last = (clock(), 0, 0)
        self.fps = 0.0
        self.bps = 0.0
        node = panel.node
        # every frame the panel's node receives (python-can listeners), not only the autopilot's
        node.listeners.append(self.meter)
        node.listeners.append(_Readings(self))

    def on_reading(self, pgn: int, src: int, raw: dict[str, int]) -> None:
        """One of the plant's single-frame readings (127245 rudder, 128259 speed, 127250 heading)."""
        if pgn == 127245 and src != self.panel.autopilot_address() and raw.get("position", S16_NA) != S16_NA:
            self.seen["rudder_angle"] = raw["position"] * _RUDDER_RES
        elif pgn == 128259 and raw.get("speedWaterReferenced", U16_NA) != U16_NA:
            self.seen["stw"] = raw["speedWaterReferenced"] * _STW_RES
        elif pgn == 127250 and raw.get("heading", U16_NA) != U16_NA:
            self.seen["heading"] = raw["heading"] * _HEADING_RES

    def step(self) -> None:
        self.panel.service(0.0)
        self.panel.follow_up()  # a command the autopilot's status has not shown is sent again
        now = self.clock()
        t0, f0, b0 = self._last
        if now - t0 >= 1.0:
            frames, bits = self.meter.frames, self.meter.bits
            self.fps = (frames - f0) / (now - t0)
            self.bps = (bits - b0) / (now - t0)
            self._last = (now, frames, bits)

    def view(self) -> dict[str, Any]:
        st, ext = self.panel.status, self.panel.ext
        c = self.panel.node.counters
        heading = st.get("vessel_heading")
        return {
            "heading": heading if heading is not None else self.seen["heading"],
            "heading_to_steer": st.get("heading_to_steer"),
            "rudder_order": self.panel.rudder_order,
            "rudder_angle": self.seen["rudder_angle"],
            "rudder_limit": st.get("rudder_limit"),
            "stw": self.seen["stw"],
            "controller": ext.get("controller"),
            "mode": ext.get("mode"),
            "alarms": ext.get("alarms"),
            # one key, the snapshot's (Snapshot.alarms_unacked, the core's name); 65300 calls it alarmsUnacked
            "alarms_unacked": ext.get("alarmsUnacked"),
            "fps": self.fps,
            "errors": c.get("decode_errors", 0) + c.get("tx_errors", 0) + c.get("fp_discarded", 0),
            "load": self.bps / BITRATE,
            "autopilot": self.panel.autopilot_address(),
            "sent": self.panel.sent,
        }

    def set_speed(self, m_s: float) -> bool:
        return False

    def close(self) -> None:
        try:
            self.panel.node.bus.shutdown()
        except Exception:
            pass


class StandSource:
    """A stand hosted in this process (`stand.rig.Stand`), run `speedup` times faster than real time."""

    can_speed = True

    def __init__(
        self,
        stand: Any,
        speedup: float = 10.0,
        clock: Any = time.monotonic,
        player: ScenarioPlayer | None = None,
    ) -> None:
        self.stand = stand
        self.player = player
        self.panel = stand.panel
        self.speedup = speedup
        self.clock = clock
        self._wall0: float | None = None
        self._sim0 = float(getattr(stand, "sim_time", 0.0))
        self.snap: dict[str, Any] = {}
        self.speed_order: float | None = None
        self.fps = 0.0
        self.bps = 0.0
        self.meter = LoadMeter()  # every frame the stand puts on its bus (its tap), with its exact length
        tap = getattr(stand, "tap", None)
        if tap is not None:
            tap.listeners.append(self.meter)
        self._fr: tuple[float, int, int] | None = None

    def step(self, max_ticks: int = 2000) -> None:
        now = self.clock()
        if self._wall0 is None:
            self._wall0 = now
        target = self._sim0 + (now - self._wall0) * self.speedup
        n = 0
        while float(getattr(self.stand, "sim_time", 0.0)) < target and n < max_ticks:
            if self.player is not None:
                self.player.step(self.snap)
            self.stand.tick()
            n += 1
            if self.player is not None:
                self.snap = dict(self.stand.snapshot())
        if n or not self.snap:
            self.snap = dict(self.stand.snapshot())

    def view(self) -> dict[str, Any]:
        v = dict(self.snap)
        c: dict[str, Any] = {}
        fn = getattr(self.stand, "counters", None)
        if callable(fn):
            try:
                c = dict(fn())
            except Exception:
                c = {}
        frames, bits = self.meter.frames, self.meter.bits
        sim = float(getattr(self.stand, "sim_time", 0.0))
        if frames:
            if self._fr is not None and sim > self._fr[0]:
                self.fps = (frames - self._fr[1]) / (sim - self._fr[0])  # per simulated second
                self.bps = (bits - self._fr[2]) / (sim - self._fr[0])
            if self._fr is None or sim - self._fr[0] >= 1.0:
                self._fr = (sim, frames, bits)
            v["fps"] = self.fps
            v["load"] = self.bps / BITRATE
        ap = c.get("autopilot") or {}
        n2k = ap.get("n2k") or {}
        plant = c.get("plant") or {}
        if ap or plant:
            v["errors"] = (
                int((ap.get("hal") or {}).get("dropped_total", 0))
                + int(n2k.get("decode_errors", 0))
                + int(n2k.get("tx_errors", 0))
                + int(plant.get("missed_ticks", 0))
            )
        v["sent"] = getattr(self.panel, "sent", None)
        if self.player is not None:
            self.speed_order = self.player.speed_order  # the officer's telegraph, your keys' orders included
            v["played"] = self.player.last
        v["speed_order"] = self.speed_order
        v["sim_time"] = getattr(self.stand, "sim_time", None)
        return v

    def set_speed(self, m_s: float) -> bool:
        self.speed_order = max(0.0, m_s)
        if self.player is not None:
            self.player.officer.set_speed(self.speed_order)  # one engine telegraph for you and the scenario
        else:
            self.stand.set_speed_order(self.speed_order)
        return True

    def close(self) -> None:
        self.stand.close()


def plain(text: str) -> str:
    """Text shown as it is in a markup string: every ``[`` escaped (Textual takes ``[ and ]`` for a tag;
    rich.markup.escape leaves it, since it only escapes what looks like a Rich tag)."""
    return text.replace("[", "\\[")


def hms(seconds: float) -> str:
    """Sim time as HH:MM:SS (hours past 24 go on counting: 102:45:10)."""
    total = int(max(0.0, seconds))
    return f"{total // 3600:02d}:{total % 3600 // 60:02d}:{total % 60:02d}"


class ScenarioPlayer:
    """A hosted scenario's timeline, played on the hosted stand by the same parts as `stand run`
    (stand/drive.py): `stand.dispatch.EventDispatcher` (operator actions, engine orders, faults and their
    clearing, waypoints) and `stand.watch.WatchOfficer` (the panel's buttons one per control period, the
    engine telegraph, a route's navigator, an engage pressed again). `step(snapshot)` is called before each
    tick; `played` lists what was done, `last` the latest of it (for the view); `speed_order` the engine
    telegraph's order."""

    def __init__(self, sc: Any, stand: Any, initial: dict[str, float] | None = None) -> None:
        from stand import drive
        from stand.dispatch import EventDispatcher
        from stand.watch import WatchOfficer

        self.stand = stand
        self.played: list[tuple[float, str]] = []
        self.last = ""
        start = dict(initial or sc.initial)
        wps = drive.route_of(sc)
        u_nom = drive.u_nom_of(sc)
        nav = drive.navigator(sc, wps, u_nom) if wps else None
        self.officer = WatchOfficer(
            stand, self.note, nav, u_nom=u_nom, speed_order=start.get("speed_m_s"), start=start,
            stop_on_arrival=False,
        )  # fmt: skip
        events = sorted(sc.events, key=lambda e: e.t)
        self.dispatcher = EventDispatcher(stand, self.officer, events, sc.source)

    @property
    def speed_order(self) -> float | None:
        return self.officer.speed_order

    def note(self, text: str) -> None:
        t = float(getattr(self.stand, "sim_time", 0.0))
        self.played.append((t, text))
        self.last = f"{hms(t)} {text}"

    def step(self, snap: dict[str, Any]) -> None:
        t = float(getattr(self.stand, "sim_time", 0.0))
        self.officer.last = snap
        self.dispatcher.due(t)
        self.officer.navigate(t)
        self.officer.press_next()
        self.officer.check_engage(t)


def _deg(v: Any, fmt: str = "{:6.1f}°") -> str:
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return "  --  "
    return fmt.format(float(v) * DEG)


def _bar(value: Any, limit: float, width: int = 31) -> str:
    """A centred rudder bar: port on the left, starboard on the right."""
    cells = [" "] * width
    mid = width // 2
    cells[mid] = "|"
    if value is not None and not (isinstance(value, float) and math.isnan(value)) and limit > 0:
        pos = mid + int(round(max(-1.0, min(1.0, float(value) / limit)) * mid))
        cells[pos] = "#"
    return "P [" + "".join(cells) + "] S"


class ConsoleApp(App[None]):
    """The live view. `source` is a BusSource or a StandSource."""

    CSS = """
    Grid { grid-size: 2; grid-gutter: 1 2; padding: 1; }
    .box { border: round $accent; padding: 0 1; height: auto; }
    #alarms { border: round $error; }
    """
    BINDINGS = [
        Binding("e", "engage", "engage"),
        Binding("s", "standby", "standby"),
        Binding("right", "heading(1)", "+1°"),
        Binding("left", "heading(-1)", "-1°"),
        Binding("]", "heading(10)", "+10°"),
        Binding("[", "heading(-10)", "-10°"),
        Binding("up", "speed(0.5)", "speed +"),
        Binding("down", "speed(-0.5)", "speed -"),
        Binding("a", "ack", "ack alarms"),
        Binding("q", "quit", "quit"),
    ]

    def __init__(self, source: Any, refresh_s: float = 0.25, title: str = "steering stand") -> None:
        super().__init__()
        self.source = source
        self.refresh_s = refresh_s
        self.title = title
        self.last_view: dict[str, Any] = {}
        self.message = ""

    def compose(self) -> ComposeResult:
        yield Header()
        with Grid():
            yield Static(id="heading", classes="box")
            yield Static(id="rudder", classes="box")
            yield Static(id="autopilot", classes="box")
            yield Static(id="bus", classes="box")
            yield Static(id="alarms", classes="box")
            yield Static(id="message", classes="box")
        yield Footer()

    def on_mount(self) -> None:
        self.set_interval(self.refresh_s, self.refresh_view)
        self.refresh_view()

    def refresh_view(self) -> None:
        try:
            self._refresh_view()
        except NoMatches:  # the screen is being torn down
            pass

    def _refresh_view(self) -> None:
        try:
            self.source.step()
        except Exception as exc:  # a live view must not die on one bad tick; say what happened
            self.message = f"source error: {exc}"
        v = self.source.view()
        self.last_view = v
        limit = v.get("rudder_limit") or math.radians(10.0)
        err = None
        if v.get("heading") is not None and v.get("heading_to_steer") is not None:
            err = (float(v["heading"]) - float(v["heading_to_steer"]) + math.pi) % (2 * math.pi) - math.pi
        self.query_one("#heading", Static).update(
            f"[b]heading[/b]         {_deg(v.get('heading'))}\n"
            f"[b]preset heading[/b]  {_deg(v.get('heading_to_steer'))}\n"
            f"off heading     {_deg(err, '{:+6.1f}°')}"
        )
        # STANDBY: the autopilot gives no rudder order (the gear holds the last one it had; not shown)
        order = None if mode_name(v.get("mode")) == "STANDBY" else v.get("rudder_order")
        self.query_one("#rudder", Static).update(
            f"[b]rudder order[/b] {_deg(order, '{:+6.1f}°')}  "
            f"{_bar(order, limit)}\n"
            f"[b]rudder angle[/b] {_deg(v.get('rudder_angle'), '{:+6.1f}°')}  "
            f"{_bar(v.get('rudder_angle'), limit)}\n"
            f"limit ±{_deg(limit, '{:.1f}°')}"
        )
        ctrl = v.get("controller")
        stw = v.get("stw")
        so = v.get("speed_order")
        self.query_one("#autopilot", Static).update(
            f"[b]mode[/b]        {mode_name(v.get('mode')) or '--'}\n"
            f"[b]controller[/b]  {'--' if ctrl is None else int(ctrl) + CONTROLLER_BASE}\n"
            f"[b]speed[/b]       {'--' if stw is None else f'{stw:5.2f} m/s ({stw / KNOT:4.1f} kn)'}"
            + (f"\nspeed order {so:5.2f} m/s" if so is not None else "")
        )
        fps, load = v.get("fps"), v.get("load")
        sim = v.get("sim_time")
        self.query_one("#bus", Static).update(
            f"[b]bus[/b]  {'--' if fps is None else f'{fps:6.0f} frames/s'}"
            f"{' (sim)' if v.get('sim_time') is not None else ''}   errors "
            f"{'--' if v.get('errors') is None else v['errors']}\n"
            f"load {'--' if load is None else f'{100 * load:5.1f} % of 250 kbit/s'}\n"
            f"panel commands sent {v.get('sent', '--')}"
            + (f"\nsim time {hms(float(sim))}" if sim is not None else "")
        )
        bits = v.get("alarms")
        names = alarm_list(int(bits)) if isinstance(bits, int) else []
        unacked = v.get("alarms_unacked")
        # `alarms` = the active conditions, `alarms_unacked` = raised and not yet acknowledged: one that is
        # unacknowledged but no longer active is rectified (IEC 62288 / BAM: rectified-unacknowledged)
        pending = [n + ("" if n in names else " (rectified)") for n in alarm_list(int(unacked))] \
            if isinstance(unacked, int) else []
        self.query_one("#alarms", Static).update(
            "[b]alarms[/b]  "
            + (", ".join(names) if names else "none")
            + (f"\nunacknowledged: {', '.join(pending)}" if pending else "")
        )
        played = v.get("played")
        self.query_one("#message", Static).update(
            plain(
                self.message or "keys: e engage, s standby, ←/→ ±1°, [ and ] ±10°, ↑/↓ speed, a ack, q quit"
            )
            + (f"\nscenario: {plain(played)}" if played else "")
        )

    # --- keys -> bridge panel commands ----------------------------------------------------------------------

    def action_engage(self) -> None:
        self.source.panel.engage()
        self.message = "engage sent"

    def action_standby(self) -> None:
        self.source.panel.standby()
        self.message = "standby sent"

    def action_heading(self, delta_deg: float) -> None:
        v = self.last_view
        base = v.get("heading_to_steer")
        if base is None:
            base = v.get("heading")
        if base is None:
            self.message = "no heading known yet"
            return
        new = (float(base) + math.radians(delta_deg)) % (2 * math.pi)
        self.source.panel.set_heading(new)
        self.last_view["heading_to_steer"] = new  # several presses before the next status add up
        self.message = f"preset heading {math.degrees(new):.1f}° sent"

    def action_speed(self, delta: float) -> None:
        if not self.source.can_speed:
            self.message = "speed orders need a hosted stand (the engine telegraph is not on this bus)"
            return
        v = self.last_view
        base = v.get("speed_order")
        if base is None:
            base = v.get("stw") or 0.0
        self.source.set_speed(float(base) + delta)
        self.message = f"speed order {max(0.0, float(base) + delta):.2f} m/s"

    def action_ack(self) -> None:
        self.source.panel.ack()
        self.message = "acknowledge sent"


def add_parser(subparsers) -> None:  # type: ignore[no-untyped-def]
    p = subparsers.add_parser(
        "console",
        help="live view of a running stand, with bridge-panel keys",
        description=__doc__.split("\n\n")[0],
    )
    p.add_argument(
        "--can",
        metavar="SPEC",
        help="join this bus as a bridge panel: socketcan:vcan0 | virtual:NAME | zenoh[:ENDPOINT]",
    )
    p.add_argument("--nmea", metavar="SPEC", help="send panel commands as NMEA 0183 (HTC/ACN) on this port")
    p.add_argument(
        "--autopilot-unique",
        type=lambda s: int(s, 0),
        default=None,
        help="unique number of the autopilot's NAME (default: the firmware's default)",
    )
    p.add_argument("--scenario", help="host a stand with this scenario's set-up (default: zigzag)")
    p.add_argument(
        "--speedup", type=float, default=10.0, help="hosted stand: sim time / wall time (default 10)"
    )
    p.add_argument(
        "--no-events",
        action="store_true",
        help="hosted stand: the scenario's set-up only, its timeline not played (you steer)",
    )
    p.set_defaults(func=run)


def make_bus_source(can_spec: str, nmea_spec: str | None = None, unique: int | None = None) -> BusSource:
    from bus.n2k.claim import make_name
    from bus.transports.can_spec import open_can
    from firmware.node import DEFAULT_NAME

    try:
        bus = open_can(can_spec)
    except (ValueError, OSError) as exc:
        raise UsageError(can_open_error(can_spec, exc)) from None
    port = None
    if nmea_spec:
        from bus.transports.nmea_ports import open_port

        try:
            port = open_port(nmea_spec)
        except (ValueError, OSError) as exc:
            raise UsageError(f"--nmea {nmea_spec}: {exc}") from None
    name = DEFAULT_NAME if unique is None else make_name("autopilot", unique)
    panel = BridgePanel(bus, time.monotonic, name, port=port, via="n0183" if port is not None else "n2k")
    panel.start()
    return BusSource(panel)


def run(args: argparse.Namespace) -> int:
    if args.speedup <= 0:
        raise UsageError("--speedup must be > 0")
    if args.can:
        source: Any = make_bus_source(args.can, args.nmea, args.autopilot_unique)
        title = f"steering stand console: {args.can}"
    else:
        from stand import drive
        from stand import scenario as S

        sc = S.load(S.resolve(args.scenario or "zigzag"))
        stand = drive.make_stand(
            sc, Path("runs") / f"console-{time.strftime('%Y%m%d-%H%M%S')}", dict(sc.initial)
        )
        player = None if args.no_events else ScenarioPlayer(sc, stand, dict(sc.initial))
        source = StandSource(stand, args.speedup, player=player)
        if "speed_m_s" in sc.initial:
            source.set_speed(sc.initial["speed_m_s"])
        title = f"steering stand console: hosted {sc.name} x{args.speedup:g}"
    try:
        ConsoleApp(source, title=title).run()
    finally:
        source.close()
    return 0
