import pytest

from plant_emulator.maneuvers import turning_circle, zigzag, zigzag_limits


def test_zigzag_10_10_container_mss():
    d = zigzag(10, 70, "mss")
    assert d["L_over_V"] == pytest.approx(175 / d["approach_speed"])
    lim1, lim2 = zigzag_limits(10, 175, d["approach_speed"])
    assert d["imo_limit1_deg"] == pytest.approx(5 + 0.5 * 175 / d["approach_speed"]) == lim1
    assert d["imo_limit2_deg"] == pytest.approx(17.5 + 0.75 * 175 / d["approach_speed"]) == lim2
    assert 0 < d["overshoot1_deg"] < lim1 and 0 < d["overshoot2_deg"] < lim2
    assert 0 < d["time_to_second_execute_s"] < d["time_to_third_execute_s"]
    assert 0 < d["initial_turning_L"] < 2.5 and d["pass"] is True


def test_zigzag_20_20_needs_a_35_degree_gear():
    with pytest.raises(ValueError, match="limit of 10"):
        zigzag(20, 70, "mss")
    d = zigzag(20, 70, "paper")
    assert d["imo_limit1_deg"] == 25.0 and d["imo_limit2_deg"] is None
    assert d["overshoot1_deg"] > 0 and d["pass"] == (d["overshoot1_deg"] <= 25.0)


def test_imo_limits_by_l_over_v():
    assert zigzag_limits(10, 100, 20) == (10.0, 25.0)  # L/V = 5 s
    assert zigzag_limits(10, 175, 7) == pytest.approx((17.5, 36.25))
    assert zigzag_limits(10, 300, 5) == (20.0, 40.0)


def test_turning_circle_mirrors_and_checks_imo():
    stbd = turning_circle(35, 80, "paper")
    port = turning_circle(-35, 80, "paper")
    for key in ("advance_m", "transfer_m", "tactical_diameter_m", "steady_radius_m", "final_speed"):
        assert port[key] == pytest.approx(stbd[key], rel=1e-9)
    assert stbd["advance_m"] > stbd["transfer_m"] > 0
    assert stbd["tactical_diameter_m"] > 2 * stbd["steady_radius_m"] * 0.9
    assert stbd["final_speed"] < stbd["approach_speed"]
    assert stbd["pass"] == (stbd["advance_L"] <= 4.5 and stbd["tactical_diameter_L"] <= 5.0)
    # the MSS gear allows only 10 deg: the maximum permissible angle; a wider circle
    mss = turning_circle(35, 80, "mss")
    assert mss["rudder_applied_deg"] == pytest.approx(10.0)
    assert mss["tactical_diameter_m"] > stbd["tactical_diameter_m"]


def test_paper_plant_manoeuvres():
    d = zigzag(10, 100, "paper", model="paper")
    assert d["L"] == 230.66 and d["approach_speed"] == pytest.approx(12.75)
    assert d["overshoot1_deg"] > 0
