"""plant_emulator's paper plant (plant_emulator/nomoto.py) behind the design sim's ship interface."""

from __future__ import annotations

from typing import Any

from plant_emulator import container, nomoto


class PaperPlant:
    """``psi`` (unwrapped), ``delta``, ``order``, ``advance(ts, disturbance)``; the disturbance (an equivalent
    rudder angle, rad) enters as the yaw moment the paper plant turns back into that rudder angle."""

    def __init__(self, speed: float, psi0: float) -> None:
        self.ship: Any = nomoto.NomotoShip(speed=speed, heading=psi0, gear="paper")
        self.order = 0.0

    @property
    def psi(self) -> float:
        return float(self.ship.state[5])

    @property
    def r(self) -> float:
        return float(self.ship.r)

    @property
    def delta(self) -> float:
        return float(self.ship.gear.angle)

    def advance(self, ts: float, disturbance: float) -> None:
        if disturbance == 0.0:
            self.ship.step(ts, self.order)
            return
        u = self.ship.u
        fn = disturbance * 0.5 * nomoto.RHO_PAPER * nomoto.L_PAPER**3 * u * u * nomoto.N_DELTA_PRIMED
        self.ship.step(ts, self.order, loads=container.Loads(fn=fn))


def factory(speed: float):  # type: ignore[no-untyped-def]
    return lambda psi0: PaperPlant(speed, psi0)


class ContainerPlant:
    """plant_emulator's container ship (with its ``mss`` gear) behind the same interface."""

    def __init__(self, speed: float, psi0: float, gear: str = "mss") -> None:
        self.ship: Any = container.ContainerShip(speed=speed, heading=psi0, gear=gear)
        self.order = 0.0
        self.psi0 = psi0
        self._turns = 0.0

    @property
    def psi(self) -> float:
        return float(self.ship.state[container.IPSI])

    @property
    def r(self) -> float:
        return float(self.ship.state[container.IR])

    @property
    def delta(self) -> float:
        return float(self.ship.gear.angle)

    def advance(self, ts: float, disturbance: float) -> None:
        self.ship.step(ts, self.order)


def container_factory(speed: float, gear: str = "mss"):  # type: ignore[no-untyped-def]
    return lambda psi0: ContainerPlant(speed, psi0, gear)
