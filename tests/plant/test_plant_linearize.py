import math

import numpy as np
import pytest

from plant_emulator.linearize import bank_toml, linearize, state_space, steady_yaw_rate

# Lcontainer (container-ship.md section 10.1), 4-state with roll: U -> (K, T_eq)
LCONTAINER = {3.5: (0.0584, 218.0), 7.0: (0.1168, 109.0), 10.5: (0.1753, 72.7)}


@pytest.mark.parametrize("speed", [3.5, 7.0, 10.5])
def test_linear_model_predicts_the_nonlinear_steady_yaw_rate(speed):
    fit = linearize(speed)
    for deg, tol in ((0.1, 0.01), (0.5, 0.03)):
        d = math.radians(deg)
        r = steady_yaw_rate(speed, d, duration=2500.0)
        assert r == pytest.approx(fit.K * d, rel=tol)
        assert steady_yaw_rate(speed, -d, duration=2500.0) == pytest.approx(-r, rel=1e-9)


def test_nomoto_parameters_are_consistent_and_near_lcontainer():
    fits = [linearize(s) for s in (3.5, 7.0, 10.5)]
    for f in fits:
        assert f.K > 0 and f.T > 0  # starboard-positive convention
        assert f.T == pytest.approx(f.T1 + f.T2 - f.T3, rel=1e-12)
        assert f.T1 > f.T2 > 0
        k_ref, t_ref = LCONTAINER[f.speed]
        assert abs(f.K / k_ref - 1) < 0.2 and abs(f.T / t_ref - 1) < 0.2
    # the slipstream: K' = K L / U rises with speed (Lcontainer's stays at 2.92)
    kp = [f.K_prime for f in fits]
    assert kp[0] < kp[1] < kp[2]


def test_first_order_T_matches_the_low_frequency_phase_of_the_full_model():
    A, B, _ = state_space(7.0)
    fit = linearize(7.0)
    w = 1e-4
    g = (np.array([[0, 1, 0, 0]]) @ np.linalg.solve(1j * w * np.eye(4) - A, B))[0, 0]
    assert -np.angle(g) / w == pytest.approx(fit.T, rel=1e-3)
    assert abs(g) == pytest.approx(fit.K, rel=1e-3)


def test_bank_toml_format():
    import tomllib

    fits = [linearize(s) for s in (3.5, 5.6)]
    doc = tomllib.loads(bank_toml(fits, 7.0))
    assert doc["name"] == "linearized" and doc["u_nom"] == 7.0 and doc["sign"] == "starboard-positive"
    assert [p["speed_ratio"] for p in doc["points"]] == [0.5, 0.8]
    assert doc["points"][0]["K"] == fits[0].K and doc["points"][1]["T"] == fits[1].T


def test_self_propulsion_point_scales_with_speed():
    # n is proportional to U in steady straight running: the advance ratio J, hence the slipstream's share
    # of the rudder inflow, is the same at every speed; K' changes with speed only through the roll
    # restoring moment W' GM' (proportional to 1/U^2 in primed form). See docs/plant.md.
    fits = [linearize(s) for s in (3.5, 7.0, 10.5)]
    ratios = [f.rpm / f.speed for f in fits]
    assert max(ratios) - min(ratios) < 1e-9 * ratios[0]
    # roll frozen: the sway-yaw model obeys plain Nomoto scaling (K' and T' constant)
    kp = [f.K_2dof * 175.0 / f.speed for f in fits]
    tp = [f.T_2dof * f.speed / 175.0 for f in fits]
    assert max(kp) - min(kp) < 1e-6 * kp[0] and max(tp) - min(tp) < 1e-6 * tp[0]
