"""The autopilot node: the firmware process on the bus (its command line, `autopilot run`, is in
`firmware/run_cli.py`).

    HAL in (n0183_in / n2k_in -> InputLatch) -> core.step() -> HAL out (127245, 127237 + 65300, HTD/ALR/TXT)

`AutopilotNode` owns an `N2kNode` (NAME class 40 function 150, autopilot) on a python-can bus, its NMEA 0183
line ports, the core's records and the settings store. Two clocks:

* `lockstep`: the node steps once for each System Time 126992 it receives (the plant is the time master)
  and answers with its 127245 (an order, or "no order" in STANDBY) and, when due, its status frames. Its
  clock is the simulated time carried by the 126992 frames, never the wall clock.
* `realtime`: a fixed-rate task loop on the monotonic clock, deadline based (the next deadline is the
  previous one plus Ts, not "now plus Ts", so jitter does not accumulate); lateness (jitter) and overruns
  are measured, an overrun is passed to the core (`Inputs.overrun`, task-overrun alarm) and the missed
  periods are skipped, not caught up in a burst.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from typing import Any

import can

from bus.cli_common import UsageError
from bus.n2k import proprietary, systime
from bus.n2k.claim import Name, make_name
from bus.n2k.node import N2kNode, ProductInfo
from bus.n2k.pgns import U16_MAX, U32_MAX
from firmware.core import io as core_io
from firmware.core.autopilot import reset as core_reset
from firmware.core.autopilot import step as core_step
from firmware.hal import outputs
from firmware.hal.accept import AcceptPolicy
from firmware.hal.inputs import InputLatch
from firmware.hal.n0183_in import N0183Input
from firmware.hal.n2k_in import PGN_TIME, N2kInput

DEFAULT_ADDRESS = 20
DEFAULT_UNIQUE = 0x0A0001
DEFAULT_NAME = make_name("autopilot", DEFAULT_UNIQUE)
STATUS_PERIOD_MS = 250
HTD_PERIOD_MS = 1000
StepFn = Callable[[core_io.Config, core_io.State, core_io.Inputs, core_io.Outputs], None]
STALE_WINDOW = 2.0  #: s: a System Time this much older than the last one stepped on is a stale copy
PREFETCH_WAIT = 0.002  #: s: lockstep with the marker: wait this long on the sensor port before the CAN bus


class Codes:
    """Command codes of the core, by the names the HAL drivers use."""

    NONE = core_io.CMD_NONE
    ENGAGE = core_io.CMD_ENGAGE
    STANDBY = core_io.CMD_STANDBY
    SET_HEADING = core_io.CMD_SET_HEADING
    CHANGE_HEADING = core_io.CMD_CHANGE_HEADING
    SET_RUDDER_LIMIT = core_io.CMD_SET_RUDDER_LIMIT
    SET_OFF_HEADING_LIMIT = core_io.CMD_SET_OFF_HEADING_LIMIT
    OVERRIDE_RUDDER = core_io.CMD_OVERRIDE_RUDDER
    ACK = core_io.CMD_ACK
    TRIAL = core_io.CMD_TRIAL
    SET_ROT = core_io.CMD_SET_ROT
    SET_HEADING_STBD = core_io.CMD_SET_HEADING_STBD
    SET_HEADING_PORT = core_io.CMD_SET_HEADING_PORT
    SET_RADIUS = core_io.CMD_SET_RADIUS
    SET_TURN_MODE = core_io.CMD_SET_TURN_MODE
    NAV = core_io.CMD_NAV
    TURN_RATE = core_io.TURN_RATE
    TURN_RADIUS = core_io.TURN_RADIUS


class TaskStats:
    """Jitter (lateness of each tick against its deadline) and overruns of the task loop.

    Samples are kept in bounded lists: past `MAX_SAMPLES` every other one is dropped (the percentiles
    stay representative of the whole run, memory stays bounded in a run of days)."""

    MAX_SAMPLES = 100_000

    def __init__(self) -> None:
        self.lateness: list[float] = []
        self.exec_time: list[float] = []
        self.overruns = 0
        self.skipped = 0
        self._keep = 1  # keep one sample in `_keep`
        self._n = 0

    def add(self, late: float, exec_time: float) -> None:
        self._n += 1
        if self._n % self._keep:
            return
        self.lateness.append(late)
        self.exec_time.append(exec_time)
        if len(self.lateness) >= self.MAX_SAMPLES:
            del self.lateness[::2]
            del self.exec_time[::2]
            self._keep *= 2

    def summary(self) -> dict[str, Any]:
        def pct(xs: list[float], q: float) -> float | None:
            if not xs:
                return None
            s = sorted(xs)
            return s[min(len(s) - 1, int(q * (len(s) - 1) + 0.5))] * 1e6

        return {
            "jitter_us_median": pct(self.lateness, 0.5),
            "jitter_us_p99": pct(self.lateness, 0.99),
            "jitter_us_max": (max(self.lateness) * 1e6) if self.lateness else None,
            "exec_us_median": pct(self.exec_time, 0.5),
            "exec_us_p99": pct(self.exec_time, 0.99),
            "overruns": self.overruns,
            "skipped_periods": self.skipped,
        }


class AutopilotNode:
    """The autopilot on its buses: HAL drivers around the integer core."""

    def __init__(
        self,
        can_bus: can.BusABC,
        ports: list[Any],
        cfg: core_io.Config,
        *,
        clock: Callable[[], float] | None = None,
        lockstep: bool = True,
        heading_from: str = "n0183",
        speed_from: str = "n0183",
        policy: AcceptPolicy | None = None,
        name: Name = DEFAULT_NAME,
        address: int = DEFAULT_ADDRESS,
        boot_alarms: int = 0,
        settings: Any = None,
        wait_marker: bool = False,
        marker_timeout: float = 1.0,
        nmea_out: bool = True,
        step_fn: StepFn | None = None,
        core: str | None = None,
        records: tuple[Any, Any, Any] | None = None,
    ) -> None:
        if heading_from not in ("n0183", "n2k") or speed_from not in ("n0183", "n2k"):
            raise ValueError("heading_from / speed_from must be n0183 or n2k")
        self.cfg = cfg
        #: the step function: None is the fixed-point core (`firmware.core.autopilot.step`);
        #: `TwinCore(design).step` the twin; a recorder's wrapper (the stand's `StandConfig.core_hook`)
        self.step_fn = step_fn
        self.core = core if core is not None else ("fixed" if step_fn is None else "custom")
        self.lockstep = lockstep
        self.ts_ms = cfg.ts_ms
        self.ts = cfg.ts_ms / 1000.0
        self._sim_t = 0.0
        self._t_stepped = 0.0  # simulated time of the last lockstep step
        self.clock: Callable[[], float] = clock if clock is not None else (
            self._lockstep_clock if lockstep else time.monotonic)
        self.policy = policy or AcceptPolicy()
        self.n2k = N2kNode(can_bus, name, address, clock=self.clock,
                           product_info=ProductInfo(model_id="steering-stand autopilot", product_code=150))
        self.ports = ports
        self.latch = InputLatch()
        self.n2k_in = N2kInput(self.latch, Codes, self.policy, heading=heading_from == "n2k",
                               speed=speed_from == "n2k", name_table=self.n2k.claimer.table)
        self.n0183_in = N0183Input(self.latch, Codes, self.policy, heading=heading_from == "n0183",
                                   speed=speed_from == "n0183")
        #: the core's records: the Python core's, or (`records`) the ones the step function owns, already
        #: reset (the C core's ctypes records, `firmware.c_core.CCoreStep.records`: the HAL fills and reads
        #: them directly, a step copies nothing)
        self.inp: Any
        self.out: Any
        self.state: Any
        if records is None:
            self.inp, self.out, self.state = core_io.Inputs(), core_io.Outputs(), core_io.State()
            core_reset(cfg, self.state, boot_alarms)
        else:
            self.inp, self.out, self.state = records
        self.settings = settings
        self.wait_marker = wait_marker
        self.marker_timeout = marker_timeout
        self.nmea_out = nmea_out and bool(ports)
        self.ticks = 0
        self.time_frames = 0
        self.marker_waits_failed = 0
        self._markers_coming = False  # the last marker wait found its marker (the prefetch pays off)
        self._status_acc = STATUS_PERIOD_MS  # first status on the first tick
        self._htd_acc = HTD_PERIOD_MS
        self._overrun_next = 0
        self.alarms = outputs.AlarmTracker()
        self.stats = TaskStats()
        self.settings_saves = 0
        self._claims_requested = False
        self._t_request = -1e18
        self._hold: Callable[[], None] | None = getattr(can_bus, "hold", None)
        self._flush: Callable[[], None] = getattr(can_bus, "flush", lambda: None)
        if not callable(self._hold):
            self._hold = None

    # ---- clocks -------------------------------------------------------------------------------------
    def _lockstep_clock(self) -> float:
        return self._sim_t

    # ---- start ----------------------------------------------------------------------------------------
    def start(self) -> None:
        self.n2k.start()
        for line in outputs.txt_sentences("steering-stand autopilot boot, STANDBY"):
            self._write(line)

    def _write(self, line: str) -> None:
        for p in self.ports:
            p.write_line(line)

    # ---- input ----------------------------------------------------------------------------------------
    def read_nmea(self) -> None:
        feed = self.n0183_in.feed
        for p in self.ports:
            lines = p.read_lines()
            if lines:
                name = p.name
                for line in lines:
                    feed(line, name)

    def service(self, timeout: float = 0.0) -> int:
        """Read everything waiting on the ports and the CAN bus; in lockstep step once per 126992.

        Resynchronisation (lockstep): a System Time no newer than the last one stepped on (a duplicate, or
        one overtaken by a later one, up to `STALE_WINDOW` s back) is dropped (`time.stale`); of several
        in one batch only the newest is stepped on (`time.superseded`: the plant has given up the older
        ticks); a tick whose `$PSSTK` marker wait finds a newer tick's marker is not stepped on either
        (`time.superseded`). So one late or doubled frame never leaves the node answering a tick behind.

        Returns the number of steps taken."""
        self.read_nmea()
        msgs = self.n2k.poll(timeout)
        steps = 0
        feed = self.n2k_in.feed
        newest = -1
        if self.lockstep:
            for i, m in enumerate(msgs):
                if m.pgn == PGN_TIME:
                    newest = i
        for i, m in enumerate(msgs):
            if m.pgn == PGN_TIME:
                self.time_frames += 1
                if self.lockstep:
                    raw = m.raw
                    if raw is not None and raw["time"] <= U32_MAX and raw["date"] <= U16_MAX:
                        t = systime.from_raw(raw["date"], raw["time"])
                        if self.ticks and 0.0 <= self._t_stepped - t <= STALE_WINDOW:
                            self.latch.drop("time.stale")
                            continue
                        if i != newest:
                            self.latch.drop("time.superseded")
                            continue
                        self._sim_t = t
                        if self.wait_marker and not self._await_marker(raw["sid"]):
                            self.latch.drop("time.superseded")
                            continue
                        self._t_stepped = t
                        self.step()
                        steps += 1
                    else:
                        self.latch.drop("time.na")
            else:
                feed(m.pgn, m.src, m.payload, m.raw)
        return steps

    def _marker_state(self, sid: int) -> int:
        """-1: a newer tick's marker has come (the plant has moved on: tick `sid` is stale, even if its own
        marker came too); 1: the marker of tick `sid` has come (consumed, with the older ones); 0: not yet."""
        markers = self.n0183_in.markers
        found = False
        for m in markers:
            d = (m - sid) % 253
            if d == 0:
                found = True
            elif d < 127:
                return -1
        if found:
            self._markers_coming = True
            while markers.popleft() != sid:
                pass
            return 1
        return 0

    def _await_marker(self, sid: int) -> bool:
        """Lockstep over a non-synchronous NMEA 0183 port: wait for the plant's `$PSSTK,<sid>` marker,
        sent after the tick's sentences, so that they are all in before the step. False if a newer tick's
        marker came first (the plant has moved on: this tick is not stepped on); after `marker_timeout`
        s without it the step goes ahead (`marker_waits_failed`)."""
        state = self._marker_state(sid)
        if state:
            return state > 0
        deadline = time.monotonic() + self.marker_timeout
        while True:
            self.read_nmea()
            state = self._marker_state(sid)
            if state:
                return state > 0
            left = deadline - time.monotonic()
            if left <= 0:
                self.marker_waits_failed += 1
                self._markers_coming = False
                return True
            # block on the first port (the sensor link) for the next line rather than spinning
            if self._wait_sensor_lines(min(left, 0.005)):
                state = self._marker_state(sid)
                if state:
                    return state > 0

    def _wait_sensor_lines(self, timeout: float) -> bool:
        """Block up to `timeout` s on the first port (the sensor link) for lines; feed them; True if any."""
        p = self.ports[0]
        lines = p.wait_lines(timeout)
        feed = self.n0183_in.feed
        for line in lines:
            feed(line, p.name)
        return bool(lines)

    # ---- the task ---------------------------------------------------------------------------------------
    def step(self) -> None:
        out = self.out
        self.latch.fill(self.inp, core_io.CMD_NONE)
        self.inp.overrun = self._overrun_next
        self._overrun_next = 0
        (self.step_fn or core_step)(self.cfg, self.state, self.inp, out)
        self.ticks += 1
        n2k = self.n2k
        if (not self._claims_requested or self.n2k_in.unknown_source) and n2k.claimed:
            self._request_claims()
        if out.rudder_order_valid:
            n2k.send_payload(127245, outputs.rudder_order_payload(out.rudder_order))
        elif self.lockstep:
            n2k.send_payload(127245, outputs.NO_ORDER_PAYLOAD)
        # the answer is out: what follows is off the lockstep's critical path; on a bus that can hold frames
        # (Zenoh) they leave together at the end of the step
        hold = self._hold
        if hold is not None:
            hold()
        try:
            self._after_order(out, n2k)
        finally:
            if hold is not None:
                self._flush()

    def _after_order(self, out: core_io.Outputs, n2k: N2kNode) -> None:
        self._status_acc += self.ts_ms
        if self._status_acc >= STATUS_PERIOD_MS:
            self._status_acc -= STATUS_PERIOD_MS
            hv = bool(out.status & core_io.STATUS_HEADING_VALID)
            n2k.send_payload(127237, outputs.htc_status_payload(out, self.latch.heading, hv))
            wide = outputs.alarms_payload(out)  # NAV's alarm bits 8-13: 65302 just before the 65300
            if wide is not None:
                n2k.send_payload(proprietary.ALARMS_PGN, wide, prio=proprietary.PRIORITY)
            n2k.send_payload(proprietary.STATUS_PGN, outputs.status_ext_payload(out),
                             prio=proprietary.PRIORITY)
        if self.nmea_out:
            self._htd_acc += self.ts_ms
            if self._htd_acc >= HTD_PERIOD_MS:
                self._htd_acc -= HTD_PERIOD_MS
                hv = bool(out.status & core_io.STATUS_HEADING_VALID)
                self._write(outputs.htd_sentence(out, self.latch.heading, hv))
        if out.alarms != self.alarms.active or out.alarms_unacked != self.alarms.unacked:
            for line in self.alarms.changes(self.clock(), out.alarms, out.alarms_unacked):
                if self.nmea_out:
                    self._write(line)
        if out.settings_dirty and self.settings is not None:
            self.settings.save_from(out)
            self.settings_saves += 1

    def _request_claims(self) -> None:
        """Ask the network for its address claims (once after our own claim, then when a command came from
        an address whose claim we have not seen, at most every 2 s): the command policy goes by NAME."""
        now = self.clock()
        self.n2k_in.unknown_source = False
        if self._claims_requested and now - self._t_request < 2.0:
            return
        self._claims_requested = True
        self._t_request = now
        self.n2k.request(60928)

    def run_realtime(self, duration: float | None, stop: Callable[[], bool]) -> None:
        """Deadline-based fixed-rate loop on the monotonic clock."""
        ts = self.ts
        t_start = time.monotonic()
        next_t = t_start
        stats = self.stats
        while not stop():
            now = time.monotonic()
            if duration is not None and now - t_start >= duration:
                break
            if now < next_t:
                self.service(min(next_t - now, 0.05))
                continue
            late = now - next_t
            self.service(0.0)
            t0 = time.monotonic()
            self.step()
            t1 = time.monotonic()
            stats.add(late, t1 - t0)
            next_t += ts
            if t1 > next_t:  # the step ended after the next deadline: overrun, skip the missed periods
                stats.overruns += 1
                self._overrun_next = 1
                missed = math.floor((t1 - next_t) / ts) + 1
                stats.skipped += missed
                next_t += missed * ts

    def run_lockstep(self, idle_timeout: float, max_ticks: int | None, stop: Callable[[], bool]) -> None:
        """Step on each System Time until `stop()`, `max_ticks` steps, or `idle_timeout` s without one.

        With the `$PSSTK` marker wait, once markers are coming (the last wait found its marker), the loop
        first waits (up to `PREFETCH_WAIT` s) on the sensor port: the plant sends a tick's sentences and
        marker just before its CAN frames, and the NMEA 0183 link is the quicker path, so they are read
        and parsed while the CAN frames are still on their way instead of after the 126992 (the step sees
        the same inputs: a tick's sentences are sent only after the previous answer). A marker wait that
        runs out stops the prefetch until a marker comes again."""
        last = time.monotonic()
        prefetch = self.wait_marker and bool(self.ports)
        while not stop():
            if prefetch and self._markers_coming:
                self._wait_sensor_lines(PREFETCH_WAIT)
            n = self.service(0.01)
            now = time.monotonic()
            if n:
                last = now
                if max_ticks is not None and self.ticks >= max_ticks:
                    break
            elif now - last > (idle_timeout if self.ticks else max(idle_timeout, 60.0)):
                break  # before the first tick the plant may still be starting: wait at least 60 s

    def summary(self) -> dict[str, Any]:
        out = self.out
        return {
            "ticks": self.ticks,
            "core": self.core,
            "clock": "lockstep" if self.lockstep else "realtime",
            "address": self.n2k.address,
            "name": f"0x{self.n2k.name.value:016X}",
            "mode": out.mode,
            "controller": out.controller,
            "switches": out.switches,
            "alarms": out.alarms,
            "alarms_unacked": out.alarms_unacked,
            "heading_to_steer": out.heading_to_steer,
            "rudder_order": out.rudder_order,
            "time_frames": self.time_frames,
            "marker_waits_failed": self.marker_waits_failed,
            "settings_saves": self.settings_saves,
            "hal": self.latch.counters(),
            "n2k": self.n2k.counters,
            "task": self.stats.summary() if not self.lockstep else None,
            "accept_from": self.policy.describe(),
        }


def build_design(bank: str | None, beta: float | None, ts: float, settings: Any) -> Any:
    """The `firmware.design.config.Design` of the bank (its `config` is the core's; the twin needs it all)."""
    from firmware.design.banks import BankError
    from firmware.design.config import design_for

    if not (0.02 <= ts <= 1.0) or not math.isfinite(ts):
        raise UsageError(f"--ts {ts} outside 0.02..1 s")
    if beta is not None and not (math.isfinite(beta) and beta > 0):
        raise UsageError(f"--beta {beta} must be a positive number of seconds")
    try:
        name = bank if bank is not None else settings.bank
        if name.endswith(".toml"):
            from firmware.design.banks import load_bank_toml
            from firmware.design.config import build_design as _build

            return _build(load_bank_toml(name).with_beta(beta), settings, ts)
        return design_for(name, ts, settings, beta)
    except (BankError, OSError, ValueError) as exc:
        raise UsageError(f"bank: {exc}") from None


def build_config(bank: str | None, beta: float | None, ts: float, settings: Any) -> core_io.Config:
    cfg: core_io.Config = build_design(bank, beta, ts, settings).config
    return cfg


def make_step_fn(core: str, design: Any) -> Any:
    """None for the Python integer core (the node's default); the twin's step for `twin` (imported only
    then). The C core needs its records: `make_core`."""
    if core in ("fixed", "python"):
        return None
    if core == "twin":
        from firmware.twin_core import TwinCore

        return TwinCore(design).step
    raise UsageError(f"--core {core}: fixed, python or twin")


def make_core(build: str, cfg: core_io.Config, boot_alarms: int = 0, design: Any = None) -> dict[str, Any]:
    """The `AutopilotNode` arguments of a resolved core build (`firmware.c_core.resolve(name).build`) for
    the node's `cfg`: `c`: the C core's step and records (`firmware.c_core.CCoreStep`, reset with
    `boot_alarms`); `python`: none but the name (the node's default core); `twin`: the twin's step (of
    `design`, whose `config` is `cfg`)."""
    if build == "c":
        from firmware.c_core import CCoreStep

        c = CCoreStep(cfg, boot_alarms)
        return {"step_fn": c.step, "records": c.records, "core": "c"}
    if build == "python":
        return {"core": "python"}
    return {"step_fn": make_step_fn(build, design), "core": build}
