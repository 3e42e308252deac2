"""The engineering-units layer: SI <-> raw, not available, error, range checks."""

from __future__ import annotations

import math

import pytest

from bus.n2k import pgns, units
from bus.n2k.pgns import EncodeError
from bus.n2k.units import ERROR, from_si, status, to_si


def test_golden_values_in_si(golden):
    for m in golden["messages"]:
        raw = {k: v["raw"] for k, v in m["fields"].items() if v.get("raw") is not None}
        si = to_si(m["pgn"], raw)
        for k, v in m["fields"].items():
            if v.get("raw") is None:
                continue
            expected = v["value"]
            if expected is None:
                assert si[k] is None, (m["pgn"], k)
            else:
                assert si[k] == pytest.approx(expected, rel=1e-9, abs=1e-12), (m["pgn"], k)


def test_from_si_reproduces_golden_raw(golden):
    for m in golden["messages"]:
        if m["pgn"] in (126996, 60928, 59904):
            continue
        values = {k: v["value"] for k, v in m["fields"].items()}
        raw = from_si(m["pgn"], values)
        assert raw == {k: v["raw"] for k, v in m["fields"].items()}, m["pgn"]


def test_none_is_not_available_and_nan_is_error():
    raw = from_si(127250, {"heading": None, "deviation": math.nan, "variation": ERROR})
    assert raw == {"heading": 65535, "deviation": 32766, "variation": 32766}
    assert to_si(127250, raw) == {"heading": None, "deviation": None, "variation": None}
    assert status(127250, raw) == {"heading": "n/a", "deviation": "error", "variation": "error"}
    assert status(127250, {"heading": 65533, "sid": 3}) == {"heading": "reserved", "sid": "ok"}


def test_out_of_range_is_a_clear_error():
    with pytest.raises(EncodeError, match=r"127245\.position.*rad"):
        from_si(127245, {"position": 4.0})
    with pytest.raises(EncodeError, match="heading"):
        from_si(127250, {"heading": -0.1})
    with pytest.raises(EncodeError):
        from_si(127250, {"heading": math.inf})
    with pytest.raises(EncodeError):
        from_si(127250, {"reference": 3})  # 3 is the n/a code, not a value
    with pytest.raises(EncodeError):
        from_si(127250, {"heading": "north"})
    with pytest.raises(EncodeError):
        from_si(127250, {"bogus": 1.0})
    # the largest valid values pass
    assert from_si(127250, {"heading": 6.5532})["heading"] == 65532
    assert from_si(127245, {"position": -3.2768})["position"] == -32768


def test_rounding_to_nearest_step():
    assert from_si(127250, {"heading": 2.15374})["heading"] == 21537
    assert from_si(127250, {"heading": 2.15376})["heading"] == 21538
    assert from_si(127251, {"rate": math.radians(3.0)})["rate"] == 1675516
    assert from_si(127237, {"rateOfTurnOrder": math.radians(1.0)})["rateOfTurnOrder"] == 559


def test_system_time_fields():
    raw = from_si(126992, {"sid": 0, "source": 5, "date": 20000, "time": 3723.5})
    assert raw == {"sid": 0, "source": 5, "date": 20000, "time": 37235000}
    assert to_si(126992, raw)["time"] == pytest.approx(3723.5)
    payload = pgns.encode_raw(126992, raw)
    assert payload[1] >> 4 == 0xF  # reserved nibble all ones


def test_lookup_and_strings_pass():
    assert to_si(126996, {"modelId": "x", "certificationLevel": 1}) == {
        "modelId": "x",
        "certificationLevel": 1,
    }
    assert units.raw_to_si(127237, {"steeringMode": 7}) == {"steeringMode": None}
