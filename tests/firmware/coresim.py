"""Helpers for the core tests: a Design and a driver that feeds wire-unit inputs."""

from __future__ import annotations

from firmware.core import Inputs, Outputs, State, reset, step
from firmware.design.config import design_for
from firmware.settings import DEFAULTS, Settings


class Driver:
    def __init__(self, settings: Settings = DEFAULTS, bank: str = "paper", ts: float = 0.1,
                 boot_alarms: int = 0, law: int = 0) -> None:
        """``law``: 0 the paper's PID (what most core tests pin down), 1 the planned law."""
        self.design = design_for(bank, ts=ts, settings=settings.with_changes(law=law))
        self.cfg = self.design.config
        self.st = State()
        self.inp = Inputs()
        self.out = Outputs()
        reset(self.cfg, self.st, boot_alarms)
        self.heading = 10000
        self.stw = 1275
        self.rudder = 0
        self.send_heading = True
        self.send_stw = True
        self.send_rudder = True
        self.follow = True  # rudder feedback follows the order (ideal gear)
        self.rot = 0  # rate of turn sent every tick, 3.125e-8 rad/s

    def tick(self, cmd: int = 0, arg: int = 0, overrun: int = 0) -> Outputs:
        i = self.inp
        i.heading, i.heading_fresh = self.heading, int(self.send_heading)
        i.stw, i.stw_fresh = self.stw, int(self.send_stw)
        i.rudder, i.rudder_fresh = self.rudder, int(self.send_rudder)
        i.rot, i.rot_fresh = self.rot, 1
        i.cmd, i.cmd_arg, i.overrun = cmd, arg, overrun
        step(self.cfg, self.st, i, self.out)
        if self.follow and self.out.rudder_order_valid:
            self.rudder = self.out.rudder_order
        return self.out

    def run(self, n: int) -> Outputs:
        for _ in range(n):
            self.tick()
        return self.out
