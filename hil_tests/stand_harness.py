"""A steering stand for the system tests: the plant node and the bridge panel in this process, the autopilot
as its own `autopilot run` process, on real transports, in lockstep.

It is `stand.runtime.Stand`'s external-autopilot mode assembled from the same public pieces (`Plant`,
`plant_emulator.node.PlantNode`, `stand.panel.BridgePanel`, `bus.transports.can_spec.open_can`), with one
difference: the boot waits are parameters. In the QEMU guest (software emulation, on a machine shared by
others) `autopilot run` can take minutes to import and claim its address, beyond the runtime's fixed 30 s;
lockstep makes that slowness cost wall time only, never results.
"""

from __future__ import annotations

import json
import math
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

# the plant's numpy/scipy/numba imports take a minute or more in the emulated guest: they are done in
# VcanStand(), so that `autopilot_command` and `spawn_autopilot` can start the autopilot process first and
# the two imports overlap
EPOCH0 = 1_780_272_000.0  # plant_emulator.node.EPOCH0 (checked in VcanStand)
PANEL_NAME_VALUE = 0xC0508C00FA0C0001  # stand.panel.PANEL_NAME (checked in VcanStand)


class HarnessError(RuntimeError):
    pass


def autopilot_command(*, can: str, nmea: str, wiring: str = "n0183", ts: float = 0.5,
                      bank: str = "paper") -> list[str]:
    """The `autopilot run` command line of a lockstep stand run (as stand.runtime builds it)."""
    src = "n2k" if wiring == "n2k" else "n0183"
    return [sys.executable, "-m", "firmware.cli", "run", "--can", can, "--nmea", nmea, "--heading-from", src,
            "--speed-from", src, "--clock", "lockstep", "--ts", str(ts), "--bank", bank,
            "--accept-from", f"name:0x{PANEL_NAME_VALUE:016X}", "--idle-timeout", "900", "--json"]


def spawn_autopilot(cmd: list[str], stderr_path: Path) -> subprocess.Popen[bytes]:
    stderr_path.parent.mkdir(parents=True, exist_ok=True)
    with open(stderr_path, "wb") as err:
        return subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=err)


class VcanStand:
    def __init__(self, *, can: str = "socketcan:vcan0", nmea: str, wiring: str = "n0183",
                 plant: str = "paper", bank: str = "paper", ts: float = 0.5, seed: int = 0, run_dir: Path,
                 answer_timeout: float = 60.0, claim_timeout: float = 600.0,
                 speed: float | None = None, autopilot: subprocess.Popen[bytes] | None = None) -> None:
        from bus.transports.can_spec import open_can
        from plant_emulator import node as plant_node
        from plant_emulator.plant import Plant, PlantConfig
        from stand.panel import PANEL_NAME, BridgePanel

        if plant_node.EPOCH0 != EPOCH0 or PANEL_NAME.value != PANEL_NAME_VALUE:
            raise HarnessError("hil_tests/stand_harness.py constants disagree with the plant node / panel")
        self.ts = ts
        self.sim_t = -0.5
        self.run_dir = run_dir
        run_dir.mkdir(parents=True, exist_ok=True)
        src = "n2k" if wiring == "n2k" else "n0183"
        self.plant = Plant(PlantConfig(model=plant, h=0.1, speed=speed, seed=seed))
        self.bus_plant = open_can(can)
        self.bus_panel = open_can(can)
        self.port = plant_node.open_line_port(nmea)
        self.panel = BridgePanel(self.bus_panel, self.clock, plant_node.AUTOPILOT_NAME)
        self.node = plant_node.PlantNode(self.plant, self.bus_plant, self.port, clock=self.clock, ts=ts,
                                         heading_from=src, speed_from=src, marker=src == "n0183",
                                         answer_timeout=answer_timeout)
        self.answer_timeout = answer_timeout
        self.autopilot_cmd = autopilot_command(can=can, nmea=nmea, wiring=wiring, ts=ts, bank=bank)
        if autopilot is not None:
            if list(autopilot.args) != self.autopilot_cmd:  # type: ignore[arg-type]
                raise HarnessError(f"the autopilot was started as {autopilot.args}, not {self.autopilot_cmd}")
            self.proc = autopilot
        else:
            self.proc = spawn_autopilot(self.autopilot_cmd, run_dir / "autopilot.stderr")
        t0 = time.monotonic()
        try:
            self._boot(claim_timeout)
        except BaseException:
            self.close()
            raise
        self.boot_s = time.monotonic() - t0

    def clock(self) -> float:
        return EPOCH0 + self.sim_t

    def _service(self, timeout: float = 0.0) -> None:
        self.panel.service(0.0)
        self.node.dispatch(timeout)

    def _boot(self, claim_timeout: float) -> None:
        self.node.start()
        self.panel.start()
        for _ in range(5):
            self._service()
            self.sim_t = round(self.sim_t + 0.1, 9)
            self.node.sim_t = self.sim_t
        self.sim_t = 0.0
        self.node.sim_t = 0.0
        self.node.request_claims()
        deadline = time.monotonic() + claim_timeout
        last = 0.0
        while self.node.autopilot_address() is None or self.panel.autopilot_address() is None:
            if self.proc.poll() is not None:
                raise HarnessError(f"autopilot run exited with {self.proc.returncode} "
                                   f"(see {self.run_dir / 'autopilot.stderr'})")
            if time.monotonic() > deadline:
                raise HarnessError(f"autopilot run did not claim an address within {claim_timeout:.0f} s")
            if time.monotonic() - last > 1.0:
                self.node.request_claims()
                last = time.monotonic()
            self._service(0.05)

    def tick(self) -> None:
        pn = self.node
        pn.publish()
        self.panel.service(0.0)
        if not pn.wait_answer(self.answer_timeout) and self.proc.poll() is not None:
            raise HarnessError(f"autopilot run exited with {self.proc.returncode} at tick {pn.k} "
                               f"(see {self.run_dir / 'autopilot.stderr'})")
        pn.advance()
        self.sim_t = pn.sim_t
        self.panel.service(0.0)

    def run(self, seconds: float) -> None:
        for _ in range(int(round(seconds / self.ts))):
            self.tick()

    @property
    def heading(self) -> float:
        return float(self.plant.state.heading)

    def set_speed_order(self, m_s: float) -> None:
        if not math.isfinite(m_s):
            raise ValueError(m_s)
        self.node.pending_speed = m_s

    def close(self) -> dict[str, Any] | None:
        summary = None
        if self.proc.poll() is None:
            self.proc.terminate()
        try:
            out, _ = self.proc.communicate(timeout=60)
            lines = out.decode(errors="replace").strip().splitlines()
            if lines:
                summary = json.loads(lines[-1])
        except (subprocess.TimeoutExpired, ValueError):
            self.proc.kill()
            self.proc.wait(timeout=10)
        self.node.close()
        self.port.close()
        for b in (self.bus_plant, self.bus_panel):
            b.shutdown()
        return summary
