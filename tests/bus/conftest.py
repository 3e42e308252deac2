"""Shared fixtures of the bus tests: golden vectors, a fake clock, virtual buses."""

from __future__ import annotations

import itertools
import json
from collections.abc import Callable, Iterator
from pathlib import Path

import can
import pytest

#: copies of shared/vectors (n2k_golden.json, n2k_golden.candump.log), so that a clean clone runs them
VECTORS = Path(__file__).resolve().parent / "vectors"

_counter = itertools.count()


@pytest.fixture(scope="session")
def golden() -> dict:
    return json.loads((VECTORS / "n2k_golden.json").read_text())


@pytest.fixture(scope="session")
def golden_log() -> list[str]:
    return (VECTORS / "n2k_golden.candump.log").read_text().splitlines()


class FakeClock:
    def __init__(self, t: float = 1000.0) -> None:
        self.t = t

    def __call__(self) -> float:
        return self.t

    def advance(self, dt: float) -> None:
        self.t += dt


@pytest.fixture
def clock() -> FakeClock:
    return FakeClock()


@pytest.fixture
def new_bus() -> Iterator[Callable[[], can.BusABC]]:
    """A factory of virtual buses on one fresh channel (all see each other's frames)."""
    channel = f"bus-test-{next(_counter)}"
    opened: list[can.BusABC] = []

    def make() -> can.BusABC:
        b = can.Bus(interface="virtual", channel=channel, ignore_config=True)
        opened.append(b)
        return b

    yield make
    for b in opened:
        b.shutdown()


def _drain(bus: can.BusABC) -> list[can.Message]:
    out = []
    m = bus.recv(0)
    while m is not None:
        out.append(m)
        m = bus.recv(0)
    return out


@pytest.fixture
def drain() -> Callable[[can.BusABC], list[can.Message]]:
    """Every frame waiting on a bus."""
    return _drain

