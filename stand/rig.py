"""The stand rig: the plant node, the autopilot, the bridge panel and their buses behind one API, whatever the
transports (docs/architecture.md, "The stand rig"); `stand.drive` drives a scenario through it.

    stand = Stand(StandConfig(plant="paper", run_dir="runs/x"))
    stand.panel.engage(); stand.panel.set_heading(math.radians(30))
    for _ in range(6000):
        stand.tick()
    print(stand.snapshot()); stand.close()

Embedded default (`can="virtual"`, `nmea="local"`): the plant node (time master), the autopilot node and
the bridge panel run in this process, in one loop, over a python-can `virtual` bus (three handles: plant,
autopilot, panel) and in-process NMEA 0183 line ports (`local:`; synchronous: a sentence written is readable
at once). Every frame and sentence is encoded and decoded; nothing bypasses the bus. With real transports
(`can="socketcan:vcan0"`, `"zenoh"`, ...) the autopilot runs as its own `autopilot run` process and this
process hosts the plant node and the panel.

Lockstep tick (in process): plant publishes the sensor frames due and 126992 -> the autopilot reads its
ports (sentences first: they were written before the 126992) and steps on the 126992 -> the panel reads the
status -> the plant takes the answer (127245) and steps. Real time in process: the same loop paced on the
monotonic clock with the autopilot on its own task deadline (no 126992 handshake).

Taps: every frame put on the wire by one of the stand's handles is written to `candump.log.gz` (candump `-L`,
no trailing R/T, simulated epoch timestamps); every NMEA 0183 sentence written to `nmea0183.log.gz`
(`(timestamp) port sentence`); gzip in a writer thread (`bus.logfiles.RunLogWriter`); `logs="plain"` writes
`candump.log` and `nmea0183.log`. Faults: `inject("bus", loss=.., delay=.., duplicate=.., reorder=..,
target="autopilot"|"plant"|"panel")` through `stand.faultbus.FaultyBus`; sensor and gear failures through
the plant (`inject("gyro", mode="dropout")`, `inject("gear", mode="stuck")`).
"""

from __future__ import annotations

import functools
import itertools
import math
import os
import shlex
import subprocess
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, NotRequired, TypedDict

import can

from bus.devices.panel import BridgePanel
from bus.logfiles import LOGS_GZ
from bus.n2k import ids
from bus.observed import ObservedBus
from bus.transports.nmea_ports import open_line_port
from firmware.c_core import CORES, Resolved, resolve
from firmware.core import io as core_io
from firmware.core.autopilot import step as core_step
from firmware.hal.accept import AcceptPolicy
from firmware.node import DEFAULT_NAME as AUTOPILOT_NAME
from firmware.node import AutopilotNode, StepFn, build_config, build_design, make_core
from plant_emulator.node import EPOCH0, PlantNode
from plant_emulator.plant import Plant, PlantConfig
from plant_emulator.session import PlantSession, SessionError
from stand.faultbus import FaultyBus
from stand.inproc_bus import InProcessBus
from stand.taps import Tap, _TappedPort

_ids = itertools.count(1)
SENSOR_FAULTS = ("gyro", "log", "gnss", "rudder")


class Snapshot(TypedDict):
    """`Stand.snapshot()`: SI values; the autopilot's from what was decoded off the bus (None before its
    first 127237 / 65300), the ship's from the plant."""

    t: float
    heading: float
    setpoint: float | None
    heading_to_steer: float | None
    rudder_order: float | None
    rudder_angle: float
    stw: float
    rpm: float
    controller: int | None
    mode: int | None
    alarms: int | None
    alarms_unacked: int | None
    lat: float
    lon: float
    #: the heading's low-frequency part (the heading without the plant's wave-frequency yaw,
    #: `Plant.wave_yaw`): only when the sea has a wave-frequency yaw (the `resonator` wave model's waves)
    heading_lf: NotRequired[float]


#: (step, config, boot alarms) -> the step function the in-process autopilot node uses
#: (`StandConfig.core_hook`)
CoreHook = Callable[[StepFn, core_io.Config, int], StepFn]


@dataclass
class StandConfig:
    plant: str = "container"  # container | paper
    steering: str | None = None  # mss | paper (default per plant)
    bank: str | None = None  # paper | linearized | FILE.toml (default: paper for the paper plant, else
    # linearized)
    beta: float | None = None
    wiring: str = "n0183"  # n0183: heading and speed as NMEA 0183; n2k: all NMEA 2000
    # inproc[:NAME] (lean one-thread bus, default) | virtual[:NAME] (python-can's) | socketcan:vcan0
    # | zenoh[:ENDPOINT]
    can: str = "inproc"
    nmea: str = "local"  # local | local:NAME | udp:HOST:PORT | ... (the autopilot's sensor port)
    clock: str = "lockstep"  # lockstep | realtime
    seed: int = 0
    sea: int | str = 0  # WMO sea state 0..9 or its name (`plant_emulator.sea.SEA_STATES`)
    wind_speed: float | None = None  # m/s: an explicit mean wind (None: the sea state's)
    current_set: float = 0.0  # rad, where the current flows to
    current_drift: float = 0.0  # m/s
    wind_from: float = 0.0  # rad, true, where the wind blows from
    wave_model: str = "resonator"  # the plant's wave yaw (plant_emulator.sea.WAVE_MODELS)
    h: float = 0.1  # plant step, s
    ts: float = 0.1  # task period, s
    speed: float | None = None  # initial speed, m/s
    heading: float = 0.0  # initial heading, rad true
    lat: float = 35.71
    lon: float = -0.64
    run_dir: str | Path | None = None
    settings_file: str | None = None
    panel_via: str = "n2k"  # n2k | n0183
    answer_timeout: float = 1.0  # lockstep, external autopilot: wall s before a missed tick
    autopilot_extra: list[str] = field(default_factory=list)  # extra `autopilot run` options
    ideal_sensors: bool = False
    boot_timeout: float = 30.0  # wall s for an external autopilot to claim its address
    # fixed: the integer core, C when it builds (else Python, with `Stand.core_notice`) | c: the C build
    # (firmware/c through ctypes; CoreUnavailable when it cannot build) | python: the Python core (the
    # reference) | twin: the float twin (firmware/twin_core.py); `Stand.core_build` says which stepped
    core: str = "fixed"
    # the step-function hook: called each time the in-process autopilot node is built (boot, restart) with
    # the step function the node would use (the core's or the twin's), the node's Config and boot alarms;
    # what it returns steps in its place (a recorder of what reached the core: stand/c_vectors.py)
    core_hook: CoreHook | None = None
    logs: str = LOGS_GZ  # the run folder's candump.log / nmea0183.log: gz (.gz, the default) | plain
    log_every: int = 1  # the logs keep every N-th tick only (the whole tick: every frame and sentence of it)
    # track control (issue 19): the chart plotter's route (`bus.devices.plotter.RoutePoint`s); None: no
    # plotter in the rig (a heading-mode run's folder stays as it was)
    plotter_route: list[Any] | None = None
    plotter_via: str = "n2k"  # n2k (129283/129284/129285) | n0183 (APB, XTE, RMB, RTE, WPL) | both
    plotter_arrival_m: float | None = None  # the plotter's arrival radius (None: its default, 0.1 NM)
    # node: the Python firmware node (in process, or `autopilot run` on a real transport) | pil: the
    # firmware in C on QEMU's Cortex-M4 (`autopilot pil`, firmware/pil.py), its SLCAN line on the stand's
    # bus: a process on a real transport (Zenoh on a free port unless `can` names one), all-NMEA 2000
    # wiring, the paper bank of the image's generated tables | c: the C node (firmware/c/app, the whole
    # firmware in C) on the host board: in process through ctypes on the in-process bus, or `autopilot run
    # --firmware c` on a real transport; all-NMEA 2000 wiring, any bank
    autopilot: str = "node"
    # a chart plotter outside the stand (issue 19: Signal K server): `nav_port` is one more NMEA 0183 port of
    # the in-process autopilot, for the plotter's track sentences (e.g. `tcp:127.0.0.1:10110`, the server's
    # NMEA 0183 output); `gnss_port` gets a copy of the plant's GNSS sentences (RMC, VTG, GGA, GSA, GSV: the
    # plotter's position input, e.g. `tcp-server:127.0.0.1:10111` for the server's TCP provider; NMEA 0183
    # wiring). Both logged in nmea0183.log like the rig's own ports.
    nav_port: str | None = None
    gnss_port: str | None = None
    # a masthead wind instrument on the bus (130306 apparent wind, `PlantConfig.wind_instrument`)
    wind_instrument: bool = False


def _tapped(inner: can.BusABC, clock: Any, seed: int, tap: Tap, rx: bool = False) -> FaultyBus:
    """A role's handle: the fault-injecting `FaultyBus` over an `ObservedBus` that hands every frame it puts
    on the wire to the tap (after the fault section, as candump on the bus would see them); with `rx`,
    every frame it takes off the wire too (before any receive-side fault): with an autopilot process, the
    plant's handle is the stand's only view of the autopilot's and the panel's frames. On the in-process
    bus the tap takes a frame's parts (`Tap.frame_parts`), so a node's frame goes down the handle without a
    `can.Message` while the fault section is idle (`send_frame`, issue 17)."""
    if isinstance(inner, InProcessBus):  # its frames may go by their parts (no can.Message), tapped so too
        observed = ObservedBus(inner, on_send_frame=[tap.frame_parts], on_recv=[tap.frame] if rx else [],
                               owns_inner=True)
    else:
        observed = ObservedBus(inner, on_send=[tap.frame], on_recv=[tap.frame] if rx else [], owns_inner=True)
    return FaultyBus(observed, clock, seed)


def _observed(bus: can.BusABC) -> ObservedBus:
    """The `ObservedBus` under a role's `FaultyBus`."""
    inner = bus.inner  # type: ignore[attr-defined]
    assert isinstance(inner, ObservedBus)
    return inner


class _GnssCopy:
    """The plant's sensor port with its GNSS sentences copied to a second port (`StandConfig.gnss_port`)."""

    GNSS = ("RMC", "VTG", "GGA", "GSA", "GSV")

    def __init__(self, port: Any, copy: Any) -> None:
        self.port = port
        self.copy = copy
        self.name = port.name
        self.read_lines = port.read_lines
        self.wait_lines = getattr(port, "wait_lines", None)

    def write_line(self, line: str) -> None:
        self.port.write_line(line)
        if line[3:6] in self.GNSS:
            self.copy.write_line(line)

    def close(self) -> None:
        self.port.close()


class StandError(RuntimeError):
    pass


class Stand:
    """A steering stand: plant node, autopilot node (in process or external) and bridge panel."""

    def __init__(self, config: StandConfig | None = None, **overrides: Any) -> None:
        cfg = config or StandConfig()
        for k, v in overrides.items():
            if not hasattr(cfg, k):
                raise ValueError(f"unknown stand setting {k!r}")
            setattr(cfg, k, v)
        if cfg.wiring not in ("n0183", "n2k"):
            raise ValueError(f"wiring must be n0183 or n2k, not {cfg.wiring!r}")
        if cfg.can.split(":")[0] not in ("inproc", "virtual", "socketcan", "zenoh"):
            raise ValueError(f"unknown CAN transport {cfg.can!r}")
        if cfg.clock not in ("lockstep", "realtime"):
            raise ValueError(f"clock must be lockstep or realtime, not {cfg.clock!r}")
        if cfg.core not in CORES:
            raise ValueError(f"core must be one of {', '.join(CORES)}, not {cfg.core!r}")
        if cfg.autopilot not in AUTOPILOTS:
            raise ValueError(f"autopilot must be one of {', '.join(AUTOPILOTS)}, not {cfg.autopilot!r}")
        if cfg.autopilot == "pil":
            _pil_config(cfg)
        if cfg.autopilot == "c":
            _c_node_config(cfg)
        resolved = resolve(cfg.core)  # CoreUnavailable: an explicit `c` that cannot build
        self.core_build: str = resolved.build  # c | python | twin (c-node: the C node's own core)
        if cfg.autopilot == "c":
            self.core_build, resolved = "c-node", Resolved("c-node")
        self.core_notice: str | None = resolved.notice  # the default fell back to the Python core: why
        self.config = cfg
        self.lockstep = cfg.clock == "lockstep"
        uid = next(_ids)
        self.run_dir = Path(cfg.run_dir) if cfg.run_dir is not None else None
        self.plant = Plant(PlantConfig(model=cfg.plant, h=cfg.h, steering=cfg.steering, speed=cfg.speed,
                                       heading=cfg.heading, lat=cfg.lat, lon=cfg.lon, sea=cfg.sea,
                                       current_set=cfg.current_set, current_drift=cfg.current_drift,
                                       wind_from=cfg.wind_from, wind_speed=cfg.wind_speed,
                                       wave_model=cfg.wave_model,
                                       seed=cfg.seed, ideal_sensors=cfg.ideal_sensors,
                                       wind_instrument=cfg.wind_instrument))
        self._sim_t = -0.5  # boot runs from -0.5 s to 0
        self._now = EPOCH0 + self._sim_t
        # the nodes' clock: the simulated epoch time of the tick, read without a Python frame (hot path)
        self.clock = functools.partial(getattr, self, "_now")
        self.tap = Tap(self.run_dir, self.clock, logs=cfg.logs, every=cfg.log_every)
        src = "n2k" if cfg.wiring == "n2k" else "n0183"
        self.embedded = cfg.can.split(":")[0] in ("inproc", "virtual") and cfg.nmea.startswith("local")
        if cfg.core_hook is not None and cfg.autopilot == "c":
            raise StandError("core_hook needs the Python node (the C node steps its own core)")
        if cfg.core_hook is not None and not self.embedded:
            raise ValueError("core_hook needs the in-process autopilot (inproc or virtual CAN, local NMEA)")
        if (cfg.nav_port or cfg.gnss_port) and not self.embedded:
            raise StandError("nav_port / gnss_port need the in-process autopilot (inproc or virtual CAN, "
                             "local NMEA)")
        if cfg.gnss_port and cfg.wiring != "n0183":
            raise StandError("gnss_port needs the NMEA 0183 wiring (the plant's GNSS sentences)")
        self._procs: list[subprocess.Popen[bytes]] = []
        #: how the autopilot process ended (`close`): return code, the lines of its stdout, whether its
        #: summary was among them; None before close or without a process
        self.autopilot_exit: dict[str, Any] | None = None
        self.buses: dict[str, FaultyBus] = {}
        #: an autopilot process in lockstep: the panel kept in step with the ticks (`PlantSession.settle`,
        #: `catch_up`); None otherwise
        self.external_sync: PlantSession | None = None
        if self.embedded:
            chan = cfg.can.partition(":")[2] or f"stand-{os.getpid()}-{uid}"
            self._raw_channel = chan
            hub = cfg.nmea.partition(":")[2] or f"stand-{os.getpid()}-{uid}"
            self._raw: dict[str, InProcessBus] = {}
            for role in ("plant", "autopilot", "panel"):
                if cfg.can.startswith("virtual"):
                    raw = can.Bus(interface="virtual", channel=chan, receive_own_messages=False)
                else:
                    raw = InProcessBus(chan, clock=self.clock)
                    if role in _ACCEPT:
                        raw.set_acceptance(_ACCEPT[role])
                    self._raw[role] = raw
                self.buses[role] = _tapped(raw, self.clock, cfg.seed * 7 + len(self.buses), self.tap)
            p_sens = _TappedPort(open_line_port(f"local:{hub}-sensors"), self.tap)
            self._hub = hub
            p_panel = _TappedPort(open_line_port(f"local:{hub}-panel"), self.tap)
            if cfg.autopilot == "c":  # the C node: heading and speed on its NMEA 0183 input (n0183 wiring);
                # it sends no sentences and takes no commands there (no panel port of its own)
                a_panel = None
                if src == "n0183":
                    a_sens = _TappedPort(open_line_port(f"local:{hub}-sensors"), self.tap)
                    self._ports = [p_sens, a_sens, p_panel]
                else:  # all-NMEA 2000: nobody reads the plant's (GNSS) sentences
                    a_sens = None
                    self._ports = [p_sens, p_panel]
            else:
                a_sens = _TappedPort(open_line_port(f"local:{hub}-sensors"), self.tap)
                a_panel = _TappedPort(open_line_port(f"local:{hub}-panel"), self.tap)
                self._ports = [p_sens, a_sens, p_panel, a_panel]
            if cfg.gnss_port:
                gnss = _TappedPort(open_line_port(cfg.gnss_port), self.tap)
                self._ports.append(gnss)
                p_sens = _GnssCopy(p_sens, gnss)  # type: ignore[assignment]
            settings = None
            boot_alarms = 0
            if cfg.settings_file:
                from firmware.hal.settings_file import SettingsFile

                settings = SettingsFile(cfg.settings_file)
                boot_alarms = core_io.ALARM_SETTINGS_CORRUPT if settings.corrupt else 0
                stored = settings.settings
            else:
                from firmware.settings import DEFAULTS as stored
            bank = cfg.bank or ("paper" if cfg.plant == "paper" else "linearized")
            self._bank = bank
            self.core_config: core_io.Config | None
            core_args: dict[str, Any]
            if cfg.autopilot == "c":  # the C node: the bank's configuration as its blob (`firmware.c_app`)
                self.core_config, core_args = build_config(bank, cfg.beta, cfg.ts, stored), {}
            else:
                self.core_config, core_args = self._core(stored, boot_alarms)
            policy = AcceptPolicy.parse([f"name:0x{_panel_name():016X}"] +
                                        ([f"port:{a_panel.name}"] if a_panel is not None else []))
            ap_ports: list[Any] = [a_sens, a_panel] if a_panel is not None else []
            if cfg.plotter_route is not None and cfg.plotter_via != "n2k":
                # the plotter's NMEA 0183 output to the autopilot's third port (`_add_plotter`)
                self._plotter_port = _TappedPort(open_line_port(f"local:{hub}-plotter"), self.tap)
                ap_ports.append(_TappedPort(open_line_port(f"local:{hub}-plotter"), self.tap))
                self._ports += [self._plotter_port, ap_ports[-1]]
            if cfg.nav_port:
                ap_ports.append(_TappedPort(open_line_port(cfg.nav_port), self.tap))
                self._ports.append(ap_ports[-1])
            #: the C node's NMEA 0183 input: the sensor port on the NMEA 0183 wiring
            self._c_ports = [a_sens] if cfg.autopilot == "c" and a_sens is not None else []
            self._ap_args: dict[str, Any] = dict(
                can_bus=self.buses["autopilot"], ports=ap_ports, clock=self.clock,
                lockstep=self.lockstep, heading_from=src, speed_from=src, policy=policy)
            self.autopilot: Any
            if cfg.autopilot == "c":
                self.autopilot = self._c_node()
            else:
                self.autopilot = AutopilotNode(
                    cfg=self.core_config, boot_alarms=boot_alarms, settings=settings, **self._ap_args,
                    **core_args)
            self.panel = BridgePanel(self.buses["panel"], self.clock, AUTOPILOT_NAME.value, port=p_panel,
                                     via=cfg.panel_via)
            self.plant_node = PlantNode(self.plant, self.buses["plant"], p_sens, clock=self.clock, ts=cfg.ts,
                                        heading_from=src, speed_from=src, answer_timeout=0.0,
                                        lockstep=self.lockstep)
        else:
            try:
                self._start_external(cfg, src, uid)
            except BaseException:  # e.g. the autopilot process cannot start: release what was opened
                if hasattr(self, "plant_node"):
                    self.plant_node.close()
                for port in getattr(self, "_ports", []):
                    if port is not None:
                        port.close()
                for b in self.buses.values():
                    b.shutdown()
                self.buses.clear()
                self.tap.close()
                raise
        self.plant_node.sim_t = self._sim_t
        self.plotter: Any = None
        if cfg.plotter_route is not None:
            self._add_plotter(cfg)
        self._boot()

    def _add_plotter(self, cfg: StandConfig) -> None:
        """The chart plotter beside the panel (track control): its own handle on the bus (embedded: an
        acceptance filter for the GNSS fix), its NMEA 0183 output on the autopilot's plotter port."""
        from bus.devices.plotter import ChartPlotter

        if cfg.plotter_via not in ("n2k", "n0183", "both"):
            raise ValueError(f"plotter must be n2k, n0183 or both, not {cfg.plotter_via!r}")
        if not self.embedded:
            if cfg.plotter_via != "n2k":
                raise StandError("the plotter's NMEA 0183 output needs the in-process autopilot; use "
                                 "[bus] plotter = \"n2k\" with an autopilot process")
            from bus.transports.can_spec import open_can

            raw: Any = open_can(cfg.can)
        elif cfg.can.startswith("virtual"):
            raw = can.Bus(interface="virtual", channel=self._raw_channel, receive_own_messages=False)
        else:
            raw = InProcessBus(self._raw_channel, clock=self.clock)
            raw.set_acceptance(_acceptance({129025, 129026, 129029}))
            self._raw["plotter"] = raw
        self.buses["plotter"] = _tapped(raw, self.clock, cfg.seed * 7 + len(self.buses), self.tap)
        kw: dict[str, Any] = {}
        if cfg.plotter_arrival_m is not None:
            kw["arrival_m"] = cfg.plotter_arrival_m
        self.plotter = ChartPlotter(self.buses["plotter"], self.clock, cfg.plotter_route or [],
                                    port=getattr(self, "_plotter_port", None), via=cfg.plotter_via, **kw)
        self.plotter.start()

    # ---- the C node in process ----------------------------------------------------------------------------
    def _c_node(self) -> Any:
        """The C node (firmware/c/app on the host board, `firmware.c_app.CAppNode`) on the autopilot's handle
        of the in-process bus: every frame it receives handed to it, every frame it sends put on the bus (it
        encodes and decodes them itself); the bank's configuration as its blob, the run's settings file as
        its store; a fresh static RAM (a power-on) each time it is built."""
        from firmware.c_app import CAppNode, CAppUnavailable, load_lib

        try:
            lib = load_lib()
        except CAppUnavailable as exc:
            raise StandError(str(exc)) from None
        a = self._ap_args
        pol = AcceptPolicy.parse([f"name:0x{_panel_name():016X}"])
        node = CAppNode(a["can_bus"], self.core_config, lockstep=self.lockstep, policy=pol,
                        settings_path=self.config.settings_file, lib=lib, clock=self.clock, board_clock=True,
                        direct=True, ports=self._c_ports)
        raw = self._raw.get("autopilot")
        if raw is not None:
            node.batch = _batch_when_idle(self.buses["autopilot"], raw)
            # under the idle fault section and the unobserved ObservedBus: the frames packed off the queue
            node.batch_take = raw.take_packed
        return node

    # ---- the autopilot's core -----------------------------------------------------------------------------
    def _core(self, stored: Any, boot_alarms: int) -> tuple[core_io.Config, dict[str, Any]]:
        """The integer Config and the node's core arguments (docs/architecture.md, "Core selection in the
        autopilot node"): for the C build its step and records (`firmware.c_core.CCoreStep`), for the twin
        the float twin of the same design in the core's place, for the Python core nothing. With
        `core_hook`, the hook's step function steps instead (it is given the one the node would use)."""
        cfg = self.config
        design = None
        if self.core_build == "twin":
            design = build_design(self._bank, cfg.beta, cfg.ts, stored)
            config = design.config
        else:
            config = build_config(self._bank, cfg.beta, cfg.ts, stored)
        args = make_core(self.core_build, config, boot_alarms, design)
        if cfg.core_hook is not None:
            args["step_fn"] = cfg.core_hook(args.get("step_fn") or core_step, config, boot_alarms)
        return config, args

    # ---- clock ----------------------------------------------------------------------------------------
    def _set_time(self, t: float) -> None:
        self._sim_t = t
        self._now = EPOCH0 + t

    @property
    def sim_time(self) -> float:
        return self._sim_t

    # ---- external autopilot ---------------------------------------------------------------------------
    def _start_external(self, cfg: StandConfig, src: str, uid: int) -> None:
        if cfg.nmea.startswith("local") and src == "n0183":
            raise StandError("NMEA 0183 wiring with an autopilot process needs a real NMEA port "
                             "(udp:HOST:PORT, tcp:..., zenoh...), not local")
        try:
            from bus.transports.can_spec import open_can
        except ImportError as exc:
            raise StandError(f"real transports need bus.transports: {exc}") from None
        chan_plant = open_can(cfg.can)
        chan_panel = open_can(cfg.can)
        # the plant's handle taps what it sends and what it receives: every frame on the bus (the panel's
        # handle receives the same frames and is not tapped, so nothing is logged twice)
        self.buses["plant"] = _tapped(chan_plant, self.clock, cfg.seed * 7, self.tap, rx=True)
        self.buses["panel"] = FaultyBus(ObservedBus(chan_panel, owns_inner=True), self.clock,
                                        cfg.seed * 7 + 1)
        nmea_spec = cfg.nmea
        port: Any = None
        if nmea_spec.startswith("local"):
            # an in-process port cannot reach another process
            import socket

            with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as so:
                so.bind(("127.0.0.1", 0))
                nmea_spec = f"udp:127.0.0.1:{so.getsockname()[1]}"  # the autopilot's (unused) NMEA output
        else:
            port = _TappedPort(open_line_port(nmea_spec), self.tap)
        self._ports = [port]
        self.autopilot = None
        self.core_config = None
        self.panel = BridgePanel(self.buses["panel"], self.clock, AUTOPILOT_NAME.value,
                                 tick_s=cfg.ts if self.lockstep else None)
        marker = self.lockstep and src == "n0183" and not nmea_spec.startswith("local")
        self.plant_node = PlantNode(self.plant, self.buses["plant"], port, clock=self.clock, ts=cfg.ts,
                                    heading_from=src, speed_from=src, marker=marker,
                                    answer_timeout=cfg.answer_timeout, lockstep=self.lockstep)
        if self.lockstep:
            sync = self.external_sync = PlantSession(
                self.plant_node, self.panel, wall=min(2.0, max(0.5, cfg.answer_timeout)),
                faulty=self._faulty, status_sync=True)
            _observed(self.buses["plant"]).on_recv.append(sync.pending.seen)
            _observed(self.buses["panel"]).on_send.append(sync.pending.sent)
        # a zenoh endpoint on port 0: the port the stand's session was given (the autopilot connects there)
        ap_nmea = _resolved(_peer_spec(nmea_spec), _link_of(port))
        ap_can = _resolved(_peer_spec(cfg.can), _link_of(chan_plant))
        bank = cfg.bank or ("paper" if cfg.plant == "paper" else "linearized")
        if cfg.autopilot == "pil":
            # the MCU (firmware/pil.py): the image's own bank and period; its NMEA 0183 port is UART1
            cmd = [sys.executable, "-m", "firmware.cli", "pil", "--can", ap_can, "--clock", cfg.clock,
                   "--accept-from", f"name:0x{_panel_name():016X}",
                   # the default wiring: the sensor line's sentences to the image's UART1
                   *(["--nmea", ap_nmea, "--heading-from", "n0183", "--speed-from", "n0183"]
                     if src == "n0183" else []),
                   "--idle-timeout", f"{_idle_timeout(cfg.answer_timeout):g}", "--json"]
            if cfg.settings_file:
                cmd += ["--settings", cfg.settings_file]
            cmd += cfg.autopilot_extra
            self.autopilot_cmd = cmd
            log = open(self.run_dir / "autopilot.stderr", "wb") if self.run_dir else subprocess.DEVNULL  # noqa: SIM115
            self._procs.append(subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=log))
            return
        if cfg.autopilot == "c":  # the C node (`autopilot run --firmware c`): no NMEA 0183 port
            ap_nmea = "none"
        cmd = [sys.executable, "-m", "firmware.cli", "run", "--can", ap_can, "--nmea", ap_nmea,
               "--heading-from", src, "--speed-from", src, "--clock", cfg.clock, "--ts", str(cfg.ts),
               "--bank", bank, "--accept-from", f"name:0x{_panel_name():016X}",
               # the autopilot stops after this long without System Time (an orphan's end, _idle_timeout)
               "--idle-timeout", f"{_idle_timeout(cfg.answer_timeout):g}", "--json"]
        if cfg.beta is not None:
            cmd += ["--beta", str(cfg.beta)]
        if cfg.settings_file:
            cmd += ["--settings", cfg.settings_file]
        if cfg.autopilot == "c":
            cmd += ["--firmware", "c"]
        elif cfg.core != "fixed":
            cmd += ["--core", self.core_build]
        cmd += cfg.autopilot_extra
        self.autopilot_cmd = cmd
        log = open(self.run_dir / "autopilot.stderr", "wb") if self.run_dir else subprocess.DEVNULL  # noqa: SIM115
        self._procs.append(subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=log))

    # ---- boot -------------------------------------------------------------------------------------------
    def _service_all(self, timeout: float = 0.0) -> None:
        """One service round: the in-process autopilot, the panel, the plant's dispatcher."""
        if self.autopilot is not None:
            self.autopilot.service(0.0)
        self.panel.service(0.0)
        self.plant_node.dispatch(timeout)

    def _faulty(self) -> bool:
        return any(b.active or b._tx_delayed or b._rx_delayed for b in self.buses.values())

    def _boot(self) -> None:
        """Address claims at -0.5 s; 0.5 s of simulated time for the claims; find the autopilot
        (`PlantSession.boot`)."""
        ap = self.autopilot
        session = self.external_sync or PlantSession(self.plant_node, self.panel)
        session.on_time = self._set_time
        if ap is not None:
            session.services = [ap.service]
            session.starts = [ap.start]
        proc = self._procs[0] if self._procs else None
        try:
            session.boot(external=ap is None, deadline=self.config.boot_timeout,
                         exited=proc.poll if proc is not None else None)
        except SessionError as exc:
            if exc.reason == "no_autopilot" and ap is None:
                raise StandError(f"the autopilot process did not claim an address within "
                                 f"{self.config.boot_timeout:g} s") from None
            raise StandError(str(exc)) from None
        finally:
            session.services, session.starts = [], []
        self._t_wall = time.monotonic()

    # ---- the tick ---------------------------------------------------------------------------------------
    def tick(self) -> None:
        """One control period."""
        pn = self.plant_node
        ap = self.autopilot
        sync = self.external_sync
        # the panel follows up a command the autopilot's status has not shown (sent again, before the tick's
        # frames, as the officer's presses are; bus/devices/panel.py)
        self.panel.follow_up()
        if sync is not None:
            sync.node = pn  # the current plant node (a plant restart replaces it)
            sync.settle()
        if not self.lockstep:
            target = self._t_wall + self._sim_t + self.config.ts
            while True:
                left = target - time.monotonic()
                if left <= 0:
                    break
                time.sleep(min(left, 0.01))
        pn.publish()
        if self.plotter is not None:  # the fix just published; its track data before the autopilot steps
            self.plotter.tick()
        if ap is not None:
            ap.service(0.0)
            if not self.lockstep:
                ap.step()
                pn.answered = True
        raw_panel = self._raw.get("panel") if self.embedded else None
        if raw_panel is None or raw_panel.pending() or pn.k % 10 == 0:
            self.panel.service(0.0)
        if ap is None:
            pn.wait_answer(self.config.answer_timeout if self.lockstep else 0.0)
            if not self.lockstep:
                pn.answered = True
        else:
            pn.dispatch(0.0)
        pn.advance()
        self._set_time(pn.sim_t)
        for b in self.buses.values():
            if b.active or b._tx_delayed or b._rx_delayed:
                b.pump()
        if sync is not None:
            sync.catch_up()

    def run(self, seconds: float) -> None:
        for _ in range(int(round(seconds / self.config.ts))):
            self.tick()

    # ---- operator and engine ------------------------------------------------------------------------------
    def set_speed_order(self, m_s: float) -> None:
        if not math.isfinite(m_s):
            raise ValueError(f"speed order must be finite, got {m_s!r}")
        self.plant_node.pending_speed = m_s
        self.plant_node.pending_rpm = self.plant_node.pending_stw = None

    def set_stw_order(self, m_s: float) -> None:
        """A speed-through-water order: the engine's speed governor holds `m_s` in a seaway (the telegraph,
        `set_speed_order`, gives the calm-water table's rpm)."""
        if not math.isfinite(m_s):
            raise ValueError(f"speed-through-water order must be finite, got {m_s!r}")
        self.plant_node.pending_stw = m_s
        self.plant_node.pending_speed = self.plant_node.pending_rpm = None

    def set_rpm_order(self, rpm: float) -> None:
        if not math.isfinite(rpm):
            raise ValueError(f"rpm order must be finite, got {rpm!r}")
        self.plant_node.pending_rpm = rpm
        self.plant_node.pending_speed = self.plant_node.pending_stw = None

    # ---- faults -------------------------------------------------------------------------------------------
    def inject(self, kind: str, **params: Any) -> None:
        """`inject("bus", loss=0.1, delay=0.05, duplicate=0.01, reorder=0.01, target="autopilot")`;
        `inject("gyro" | "log" | "gnss" | "rudder", mode="dropout" | "freeze" | "spike" | "nan", ...)`;
        `inject("gear", mode="stuck" | "slow" | "offset", value=...)`."""
        if kind == "bus":
            target = params.pop("target", "autopilot" if self.autopilot is not None else "plant")
            direction = params.pop("direction", None)
            bus = self.buses.get(target)
            if bus is None:
                raise ValueError(f"no bus handle {target!r} (one of {', '.join(self.buses)})")
            if not params:
                raise ValueError("bus fault needs loss=, delay=, duplicate= or reorder=")
            for k, v in params.items():
                bus.set_fault(k, v, direction)
        elif kind in SENSOR_FAULTS or kind == "gear":
            p = dict(params)
            mode = p.pop("mode", None)
            if mode is None:
                raise ValueError(f"{kind} fault needs mode=")
            self.plant.inject(kind, mode, **p)
        else:
            raise ValueError(f"unknown fault kind {kind!r} (bus, gear, {', '.join(SENSOR_FAULTS)})")

    def clear(self, kind: str) -> None:
        if kind == "bus":
            for b in self.buses.values():
                b.clear()
        else:
            self.plant.clear(kind)

    def restart(self, node: str = "autopilot") -> None:
        """Power-cycle the in-process autopilot: a new node boots (STANDBY, settings reloaded from the
        store, a fresh address claim: it cannot answer for 250 ms, which the plant counts as missed ticks)."""
        if node != "autopilot":
            raise ValueError(f"only the autopilot can be restarted, not {node!r}")
        if self.autopilot is None:
            raise ValueError("restart needs the in-process autopilot")
        settings = None
        boot_alarms = 0
        stored: Any
        if self.config.settings_file:
            from firmware.hal.settings_file import SettingsFile

            settings = SettingsFile(self.config.settings_file)
            boot_alarms = core_io.ALARM_SETTINGS_CORRUPT if settings.corrupt else 0
            stored = settings.settings
        else:
            from firmware.settings import DEFAULTS as stored
        if self.config.autopilot == "c":  # a power-on: a fresh copy of the library, its settings reloaded
            self.autopilot.close()
            self.core_config = build_config(self._bank, self.config.beta, self.config.ts, stored)
            self.autopilot = self._c_node()
        else:
            self.core_config, core_args = self._core(stored, boot_alarms)
            self.autopilot = AutopilotNode(cfg=self.core_config, boot_alarms=boot_alarms, settings=settings,
                                           **self._ap_args, **core_args)
        self.autopilot.start()
        self.restarts = getattr(self, "restarts", 0) + 1

    # ---- state ------------------------------------------------------------------------------------------
    def snapshot(self) -> Snapshot:
        """SI values: the autopilot's from what was decoded off the bus, the ship's from the plant."""
        s = self.plant.state
        st = self.panel.status
        ext = self.panel.ext
        snap: Snapshot = {
            "t": self._sim_t,
            "heading": s.heading,
            "setpoint": ext.get("setpoint_rad"),
            "heading_to_steer": st.get("heading_to_steer"),
            "rudder_order": self.plant_node.order,
            "rudder_angle": s.rudder,
            "stw": s.stw,
            "rpm": s.rpm,
            "controller": ext.get("controller"),
            "mode": ext.get("mode"),
            "alarms": ext.get("alarms"),
            "alarms_unacked": ext.get("alarmsUnacked"),
            "lat": s.lat,
            "lon": s.lon,
        }
        wf = self.plant.wave_yaw
        if wf is not None:
            snap["heading_lf"] = (s.heading - wf) % (2.0 * math.pi)
        return snap

    def counters(self) -> dict[str, Any]:
        out: dict[str, Any] = {"plant": dict(self.plant_node.counters),
                               "tap": {"frames": self.tap.frames, "sentences": self.tap.sentences}}
        out["faults"] = {k: dict(b.counters) for k, b in self.buses.items()}
        if self.external_sync is not None:
            out["sync"] = self.external_sync.counters()
        if self.autopilot is not None:
            out["autopilot"] = self.autopilot.summary()
        return out

    def close(self) -> dict[str, Any] | None:
        """Flush and close the logs and buses; stop an external autopilot (its JSON summary is returned)."""
        summary = None
        for p in self._procs:
            if p.poll() is None:
                p.terminate()
            try:
                outb, _ = p.communicate(timeout=STOP_WAIT_S)
            except subprocess.TimeoutExpired:
                p.kill()  # what it printed before the kill is still read below
                outb, _ = p.communicate(timeout=STOP_WAIT_S)
            text = outb.decode(errors="replace").strip().splitlines() if outb else []
            summary = _last_json_object(text)
            # what the stand saw of the process's end, for a report or a test that found no summary
            self.autopilot_exit = {"returncode": p.returncode, "stdout_lines": len(text),
                                   "stdout_tail": [ln[:200] for ln in text[-3:]],
                                   "summary": summary is not None}
            err = self.run_dir / "autopilot.stderr" if self.run_dir else None
            if err is not None and err.exists():
                self.autopilot_exit["stderr_tail"] = [
                    ln[:200] for ln in err.read_text(errors="replace").strip().splitlines()[-3:]]
        self._procs.clear()
        if self.config.autopilot == "c" and self.autopilot is not None:
            self.autopilot.close()  # the C node's private copy of its library
        self.tap.close()
        self.plant_node.close()
        for port in self._ports:
            if port is not None:
                port.close()
        for b in self.buses.values():
            b.shutdown()
        self.buses.clear()
        return summary

    def __enter__(self) -> Stand:
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()


def _last_json_object(lines: list[str]) -> dict[str, Any] | None:
    """The autopilot process's `--json` summary: the last line of its stdout that is a JSON object (a line a
    library printed after it, e.g. at its transport's shutdown, does not hide it)."""
    import json

    for line in reversed(lines):
        line = line.strip()
        if line.startswith("{"):
            try:
                obj = json.loads(line)
            except ValueError:
                continue
            if isinstance(obj, dict):
                return obj
    return None


#: what `StandConfig.autopilot` takes: the Python node, the MCU on QEMU, the C node on the host
AUTOPILOTS = ("node", "pil", "c")

#: wall s an autopilot process the stand starts may go without System Time before it stops by itself. The
#: stand stops it at close (SIGTERM), so this only ends an orphan: generous, because on a loaded machine the
#: stand's own process can stall for seconds between two ticks (5 s stopped the autopilot mid-run in CI at
#: load 13, its summary then counting a single tick), and a wait just above the answer timeout is timing
STAND_IDLE_TIMEOUT_S = 60.0

#: wall s the stand waits for an autopilot process to print its summary and exit once stopped (and again
#: after a kill); only a slow process's shutdown (Zenoh's session at load) reaches it
STOP_WAIT_S = 60.0


def _idle_timeout(answer_timeout: float) -> float:
    """`--idle-timeout` of an autopilot process the stand starts: above the plant's answer wait, and never
    under STAND_IDLE_TIMEOUT_S."""
    return max(STAND_IDLE_TIMEOUT_S, 2.0 * answer_timeout + 1.0)


#: wall s the stand waits for the MCU's answer to a lockstep tick before it counts the tick missed
PIL_ANSWER_TIMEOUT = 5.0


def _pil_config(cfg: StandConfig) -> None:
    """The stand's settings for the MCU (`autopilot = "pil"`): a real transport for its process (Zenoh on a
    port the system picks unless `can` names one), either wiring (the default: heading, rate of turn and
    speed as NMEA 0183 on the image's UART1, `autopilot pil --nmea`), the image's bank and period (its
    generated tables: `firmware/c/gen/ap_tables.h`)."""
    if cfg.can.split(":")[0] in ("inproc", "virtual"):
        cfg.can = "zenoh:tcp/127.0.0.1:0"
    if cfg.wiring != "n2k" and cfg.nmea.startswith("local"):
        cfg.nmea = "zenoh:tcp/127.0.0.1:0"  # the sensor line to the MCU's process (its UART1), as the bus
    if cfg.panel_via != "n2k":
        raise StandError("the MCU takes the panel's commands over NMEA 2000 only (panel_via n2k)")
    bank = cfg.bank or ("paper" if cfg.plant == "paper" else "linearized")
    if bank != "paper":
        raise StandError(f"the MCU's image runs the paper bank (its generated tables), not {bank!r}: "
                         "--bank paper (or the paper plant)")
    if abs(cfg.ts - 0.1) > 1e-9:
        raise StandError(f"the MCU's image runs a 0.1 s task period, not {cfg.ts:g} s")
    if cfg.core != "fixed":
        raise StandError(f"the MCU runs its own C build of the integer core (no --core {cfg.core})")
    # QEMU's answer through SLCAN takes 10-20 ms, but on a loaded machine an emulator turn can pass a second
    # (a closed-loop test at load 16 missed 1-49 of 50 ticks at 1 s): in lockstep a slow answer is not a
    # lost one, so the stand waits up to 5 s before it counts a missed tick
    cfg.answer_timeout = max(cfg.answer_timeout, PIL_ANSWER_TIMEOUT)


def _c_node_config(cfg: StandConfig) -> None:
    """The stand's settings for the C node (`autopilot = "c"`: firmware/c/app on the host board): in process
    either wiring (NMEA 0183 heading and speed on its second UART, `firmware.c_app.CAppNode(ports=...)`), as
    its own process (`autopilot run --firmware c`) the all-NMEA 2000 wiring; the panel on NMEA 2000 (the
    node takes no commands and sends nothing on NMEA 0183); its own C build of the integer core; any bank
    (its configuration reaches the node as a blob, `firmware.c_app`)."""
    embedded = cfg.can.split(":")[0] in ("inproc", "virtual") and cfg.nmea.startswith("local")
    if cfg.wiring != "n2k" and not embedded:
        raise StandError("the C node as its own process (autopilot run --firmware c) reads no NMEA 0183: it "
                         "needs the all-NMEA 2000 wiring ([bus] wiring = \"n2k\"); in process it takes both")
    if cfg.panel_via != "n2k":
        raise StandError("the C node takes the panel's commands over NMEA 2000 only (panel_via n2k)")
    if cfg.core not in ("fixed", "c"):
        raise StandError(f"the C node runs its own C build of the integer core (no --core {cfg.core})")
    if cfg.nav_port or cfg.gnss_port or (cfg.plotter_route is not None and cfg.plotter_via != "n2k"):
        raise StandError("the C node reads only heading and speed on NMEA 0183 (no nav_port, gnss_port or "
                         "NMEA 0183 plotter)")


def _batch_when_idle(fb: FaultyBus, raw: InProcessBus) -> Callable[[], bool]:
    """`CAppNode.batch` on the stand's in-process bus: the C node's frames go in and out in one call each
    while the fault section of its handle holds nothing and draws nothing (no fault set, nothing delayed,
    held or ready, no receive filter, nobody observing what it receives: its frames are then read off the
    in-process bus's queue directly, packed, `CAppNode.batch_take`) and few frames wait
    (`firmware.c_app.BATCH_MAX`: the node takes every one of them in this poll), so that the batches are
    exactly what the driver's callbacks would have passed, in the same order."""
    from firmware.c_app import BATCH_MAX

    obs = _observed(fb)

    def batch() -> bool:
        return not (fb.active or fb._tx_delayed or fb._rx_delayed or fb._rx_ready or fb._filters
                    or fb._tx_held is not None or fb._rx_held is not None or obs.on_recv or obs.shared
                    or raw._filters) and raw.pending() <= BATCH_MAX

    return batch


def _acceptance(pgns: set[int]) -> Any:
    """An acceptance filter: every PDU1 frame (network management, addressed) and the listed PDU2 PGNs."""
    wanted = frozenset(pgns)

    def accept(aid: int) -> bool:
        pgn = ids.pgn_of(aid)
        return ids.is_pdu1(pgn) or pgn in wanted

    return accept


# what each in-process handle needs (hardware-style acceptance filters; the tap sees every frame anyway)
_ACCEPT = {
    "plant": _acceptance({127245}),
    "panel": _acceptance({127237, 65300, 65302}),
}


def _panel_name() -> int:
    from bus.devices.panel import PANEL_NAME

    return PANEL_NAME.value


def _link_of(handle: Any) -> Any:
    """The Zenoh link (`ZenohLink`) of a bus or of a port under its wrappers (each holds the next in
    `.port`), or None."""
    for _ in range(4):
        if handle is None or hasattr(handle, "link"):
            break
        handle = getattr(handle, "port", None)
    return getattr(handle, "link", None)


def _resolved(spec: str, link: Any) -> str:
    """``zenoh:HOST:0`` -> ``zenoh:`` and the endpoint the session listens on (the system picked the port)."""
    if spec.startswith("zenoh:") and spec.endswith(":0") and link is not None and link.listen:
        return f"zenoh:{link.listen[0]}"
    return spec


def _peer_spec(spec: str) -> str:
    """The autopilot's side of a transport spec (a TCP server becomes a client and so on)."""
    if spec.startswith("tcp-server:"):
        return "tcp:" + spec[len("tcp-server:"):]
    return spec


def quote(cmd: list[str]) -> str:
    return " ".join(shlex.quote(c) for c in cmd)
