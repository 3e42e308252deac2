"""A stand double with the runtime's API (docs/architecture.md, "The stand rig") for fast loop tests:
a Nomoto ship, a PD autopilot with a four-point speed-scheduled controller index, a panel, faults."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

from stand.route import direct


@dataclass
class FakePanel:
    stand: FakeStand
    sent: list[tuple[str, Any]] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)  # the panel's follow-up: the fake loses no command

    def counters(self) -> dict[str, int]:
        return {"commands": len(self.sent), "resent": 0, "confirmed_after_resend": 0, "unconfirmed": 0,
                "pending": 0}

    def engage(self) -> None:
        self.sent.append(("engage", None))
        if not math.isnan(self.stand.gyro()):
            self.stand.mode = 1
            self.stand.hts = self.stand.heading

    def standby(self) -> None:
        self.sent.append(("standby", None))
        self.stand.mode = 0

    def set_heading(self, rad: float) -> None:
        self.sent.append(("set_heading", rad))
        if self.stand.mode in (1, 2):
            self.stand.hts = rad % (2 * math.pi)

    def change_heading(self, rad: float) -> None:
        self.sent.append(("change_heading", rad))
        if self.stand.mode in (1, 2):
            self.stand.hts = (self.stand.hts + rad) % (2 * math.pi)

    def set_rudder_limit(self, rad: float) -> None:
        self.sent.append(("set_rudder_limit", rad))
        self.stand.limit = rad

    def trial(self, amplitude: float = 0.0) -> None:
        self.sent.append(("trial", amplitude))

    def set_xte_limit(self, m: float) -> None:
        self.sent.append(("set_xte_limit", m))

    def set_lookahead(self, m: float) -> None:
        self.sent.append(("set_lookahead", m))

    def ack(self) -> None:
        self.sent.append(("ack", None))
        self.stand.alarms &= ~1


class FakeStand:
    def __init__(
        self,
        lat: float = 38.0,
        lon: float = 5.0,
        heading: float = 0.0,
        speed: float = 7.0,
        u_nom: float = 7.0,
    ) -> None:
        self.sim_time = 0.0
        self.core_build, self.core_notice = "python", None
        self.ts = 0.1
        self.lat, self.lon = lat, lon
        self.heading, self.r, self.rudder, self.order = heading, 0.0, 0.0, 0.0
        self.u = speed
        self.speed_order = speed
        self.u_nom = u_nom
        self.mode = 0
        self.hts = heading
        self.limit = math.radians(10)
        self.alarms = 0
        self.faults: dict[str, dict[str, Any]] = {}
        self.injected: list[tuple[str, dict[str, Any]]] = []
        self.cleared: list[str] = []
        self.closed = False
        self.restarts: list[str] = []
        self.panel = FakePanel(self)

    def gyro(self) -> float:
        return math.nan if "dropout" in self.faults else self.heading

    def set_speed_order(self, m_s: float) -> None:
        self.speed_order = m_s

    def set_stw_order(self, m_s: float) -> None:
        self.speed_order = m_s

    def set_rpm_order(self, rpm: float) -> None:
        self.speed_order = rpm / 20.0

    def inject(self, kind: str, **params: Any) -> None:
        self.faults[kind] = params
        self.injected.append((kind, params))

    def clear(self, kind: str, **params: Any) -> None:
        self.faults.pop(kind, None)
        self.cleared.append(kind)

    def controller(self) -> int:
        f = self.u / self.u_nom
        return 0 if f <= 0.5 else 1 if f <= 0.8 else 2 if f <= 1.2 else 3

    def tick(self) -> None:
        dt = self.ts
        k, t_nomoto = 0.1 * self.u / 7.0, 100.0 * 7.0 / max(self.u, 0.5)
        g = self.gyro()
        if self.mode == 1 and not math.isnan(g):
            err = (self.hts - g + math.pi) % (2 * math.pi) - math.pi
            self.order = max(-self.limit, min(self.limit, 2.0 * err - 40.0 * self.r))
            self.alarms = (
                self.alarms | 1 if abs(err) > math.radians(20) else self.alarms & ~1 | (self.alarms & 1)
            )
        rate = math.radians(5) * dt
        if "gear_failure" not in self.faults:
            self.rudder += max(-rate, min(rate, self.order - self.rudder))
        self.r += dt * (k * self.rudder - self.r) / t_nomoto
        self.heading = (self.heading + self.r * dt) % (2 * math.pi)
        self.u += dt * (self.speed_order - self.u) / 60.0
        self.lat, self.lon = direct(self.lat, self.lon, math.degrees(self.heading), self.u * dt)
        self.sim_time = round(self.sim_time + dt, 6)

    def snapshot(self) -> dict[str, Any]:
        return {
            "t": self.sim_time,
            "heading": self.heading,
            "setpoint": self.hts,
            "heading_to_steer": self.hts,
            "rudder_order": self.order if self.mode else None,
            "rudder_angle": self.rudder,
            "stw": self.u,
            "rpm": self.u * 20,
            "controller": self.controller(),
            "mode": self.mode,
            "alarms": self.alarms,
            "lat": self.lat,
            "lon": self.lon,
        }

    def restart(self, node: str = "autopilot") -> None:
        self.restarts.append(node)
        self.mode = 0

    def counters(self) -> dict[str, Any]:
        return {"frames": int(self.sim_time * 100), "errors": 0}

    def close(self) -> None:
        self.closed = True


def factory(made: list[FakeStand] | None = None):
    def make(sc, run_dir, initial):
        s = FakeStand(
            lat=initial.get("lat", 38.0),
            lon=initial.get("lon", 5.0),
            heading=math.radians(initial.get("heading_deg", 0.0)),
            speed=initial.get("speed_m_s", 7.0),
        )
        if made is not None:
            made.append(s)
        return s

    return make
