"""The plant node's lockstep tick over Zenoh (issue 17, lockfast): the tick's frames leave as one Zenoh put
without a `can.Message` each (`ZenohBus.send_frame` through the devices' handles), the answer is read as
whole samples (`ZenohBus.recv_sample`, a Message only of the frames a device reads), and the frames on the
wire and the plant's run are those of the Message path."""

from __future__ import annotations

import socket
import time
from typing import Any

import can
import pytest

from bus.n2k.claim import Name
from bus.n2k.node import N2kNode
from bus.n2k.pgns import PGNS
from bus.observed import ObservedBus
from bus.transports.zenoh_bus import ZenohBus
from plant_emulator.node import AUTOPILOT_ADDRESS, AUTOPILOT_NAME, PlantNode
from plant_emulator.plant import Plant, PlantConfig

TICKS = 30


def _endpoint() -> str:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return f"tcp/127.0.0.1:{s.getsockname()[1]}"


class CountingZenohBus(ZenohBus):
    """A ZenohBus that counts its Zenoh puts and the python-can `send` / `recv` calls made on it."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self.calls = {"put": 0, "send": 0, "recv": 0}
        put = self._put

        def counted(payload: bytes) -> None:
            self.calls["put"] += 1
            put(payload)

        self._put = counted

    def send(self, msg: can.Message, timeout: float | None = None) -> None:
        self.calls["send"] += 1
        super().send(msg, timeout)

    def recv(self, timeout: float | None = None) -> can.Message | None:
        self.calls["recv"] += 1
        return super().recv(timeout)


def _run(observed: bool) -> dict[str, Any]:
    """Boot a plant node and a stand-in autopilot (its NAME, one 127245 order per System Time) on two Zenoh
    sessions, then TICKS lockstep ticks; `observed`: the plant's bus wrapped in an `ObservedBus` with an
    `on_send` observer (every frame a `can.Message`: the old path)."""
    ep = _endpoint()
    zb = CountingZenohBus("lockfast", listen=ep, session="own")
    ap_bus = ZenohBus("lockfast", connect=ep, session="own")
    seen: list[can.Message] = []
    plant_bus: can.BusABC = ObservedBus(zb, on_send=[seen.append]) if observed else zb
    node = PlantNode(Plant(PlantConfig(model="container")), plant_bus, None, heading_from="n2k",
                     speed_from="n2k", answer_timeout=10.0)
    ap = N2kNode(ap_bus, Name.from_int(AUTOPILOT_NAME), AUTOPILOT_ADDRESS, clock=node.clock)
    order = PGNS[127245].encode({"instance": 0, "directionOrder": 1, "angleOrder": 873})
    try:
        assert zb.wait_for_receivers(5.0) and ap_bus.wait_for_receivers(5.0)
        node.sim_t = -0.5
        node.start()
        ap.start()
        deadline = time.monotonic() + 20.0
        while node.sim_t < 0.0 or node.autopilot_address() is None:
            node.sim_t = min(0.0, node.sim_t + 0.1)
            ap.poll(0.0)
            if node.gear.claimed:
                node.request_claims()
            node.dispatch(0.05)
            assert time.monotonic() < deadline, "the stand-in autopilot was never found"
        ap.poll(0.2)
        node.dispatch(0.05)
        zb.calls.update(put=0, send=0, recv=0)
        wire: list[tuple[int, bytes]] = []
        answered = 0
        for _ in range(TICKS):
            node.publish()
            got_time = False
            t_end = time.monotonic() + 5.0
            while not got_time and time.monotonic() < t_end:
                m = ap_bus.recv(0.2)
                if m is None:
                    continue
                wire.append((m.arbitration_id, bytes(m.data)))
                got_time = (m.arbitration_id >> 8) & 0x3FFFF == 126992
            assert got_time, "no System Time from the plant"
            ap.send_payload(127245, order)
            answered += node.wait_answer(2.0)
            node.advance()
        s = node.plant.state
        return {"calls": dict(zb.calls), "wire": wire, "answered": answered, "order": node.order,
                "counters": dict(node.counters), "state": (s.heading, s.rot, s.rudder, s.lat, s.lon),
                "seen": len(seen)}
    finally:
        node.close()
        if plant_bus is not zb:
            plant_bus.shutdown()
        zb.shutdown()
        ap_bus.shutdown()


@pytest.fixture(scope="module")
def runs() -> dict[str, dict[str, Any]]:
    return {"packed": _run(observed=False), "messages": _run(observed=True)}


def test_a_tick_is_one_put_and_no_message_per_frame(runs: dict[str, dict[str, Any]]) -> None:
    r = runs["packed"]
    assert r["answered"] == TICKS and r["counters"]["missed_ticks"] == 0
    assert r["order"] == pytest.approx(873 * PGNS[127245].field("angleOrder").resolution)
    assert r["calls"]["put"] == TICKS  # the tick's frames leave as one sample
    # no python-can send or recv on the plant's bus: the frames went out by their parts, the answers were
    # read as whole samples (the old path: a send per frame, a recv per frame received and one more)
    assert r["calls"]["send"] == 0 and r["calls"]["recv"] == 0
    assert len(r["wire"]) >= 4 * TICKS  # 127250, 127251, 128259, 127245 and 126992 each tick (GNSS at 1 Hz)


def test_the_wire_and_the_run_are_those_of_the_message_path(runs: dict[str, dict[str, Any]]) -> None:
    old, new = runs["messages"], runs["packed"]
    assert old["seen"] > 0 and old["calls"]["send"] > 0  # the observed bus took the Message path
    assert new["wire"] == old["wire"]  # every frame, in order, byte for byte
    assert new["state"] == old["state"] and new["order"] == old["order"]
    assert new["counters"] == old["counters"]
