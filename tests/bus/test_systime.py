"""System Time 126992 helpers and N2kNode.send_si / N2kMessage.si."""

from __future__ import annotations

import pytest
from nmea2000 import NMEA2000Decoder

from bus.n2k import pgns, systime
from bus.n2k.claim import make_name
from bus.n2k.node import N2kNode


def test_system_time_exact_roundtrip():
    t = 1_765_600_000.1234
    date, tod = systime.to_raw(t)
    assert systime.from_raw(date, tod) == pytest.approx(t, abs=1e-9)
    for k in range(0, 100_000, 997):  # lockstep ticks of 0.05 s survive exactly
        s = 1_700_000_000 + k * 0.05
        assert systime.from_raw(*systime.to_raw(s)) == pytest.approx(s, abs=5e-5)
    assert systime.to_raw(86400.0) == (1, 0)
    with pytest.raises(ValueError):
        systime.to_raw(-1.0)


def test_system_time_decodes_in_nmea2000():
    fields = systime.system_time_fields(1_700_000_000.5, sid=9)
    payload = pgns.encode_raw(126992, fields)
    import can

    from bus.n2k import ids

    r = NMEA2000Decoder(units="si").decode(
        can.Message(arbitration_id=ids.compose(3, 126992, 1), is_extended_id=True, data=payload)
    )
    f = {x.id: x for x in r.fields}
    assert f["date"].value.isoformat() == "2023-11-14"
    assert f["time"].raw_value == pytest.approx(1_700_000_000.5 % 86400)
    assert f["source"].raw_value == 5 and f["sid"].value == 9


def test_send_si_and_message_si(new_bus, clock):
    a = N2kNode(new_bus(), make_name("heading", 1), 20, clock=clock, heartbeat_interval=None)
    b = N2kNode(new_bus(), make_name("autopilot", 2), 21, clock=clock, heartbeat_interval=None)
    a.start()
    b.start()
    clock.advance(0.3)
    a.poll()
    b.poll()
    assert a.send_si(127250, {"sid": 0, "heading": 1.5, "deviation": None, "reference": 0})
    assert a.send_si(127251, {"sid": 0, "rate": float("nan")})
    msgs = b.poll()
    assert msgs[0].si() == {"sid": 0, "heading": 1.5, "deviation": None, "variation": None, "reference": 0}
    assert msgs[1].raw == {"sid": 0, "rate": 0x7FFFFFFE}  # NaN goes out as "error"
    assert msgs[1].si()["rate"] is None
