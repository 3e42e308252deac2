"""IMC design (Table 1), discretisation vs C(s), quantisation, banks."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from firmware.design import banks
from firmware.design.config import build_design, design_for
from firmware.design.discretise import check_against_continuous, discretise
from firmware.design.imc import controller_tf, imc_gains, pid_tf
from firmware.design.quantise import from_mant_shift, quant_error, to_mant_shift

T1 = banks.PAPER_TABLE1


@pytest.mark.parametrize("i", range(4))
def test_table1_reproduced_in_paper_sign(i: int) -> None:
    g = imc_gains(T1["K"][i], T1["T"][i], 40.0)
    for name, tol in (("Kp", 0.005), ("Kd", 0.005), ("gamma", 0.005), ("Ki", 0.01)):
        printed = T1[name][i]
        got = getattr(g, name)
        rel = abs(got - printed) / abs(printed)
        assert rel < tol, (name, i, got, printed)  # Ki is printed with two significant digits: 1%


def test_paper_bank_is_starboard_positive() -> None:
    b = banks.paper_bank()
    assert [p.K for p in b.points] == [-k for k in T1["K"]]
    assert all(p.K > 0 for p in b.points)
    g = imc_gains(b.points[0].K, b.points[0].T, b.beta)
    assert g.Kp > 0 and g.Ki > 0


def test_pid_form_equals_eq28() -> None:
    import numpy as np

    for k, t in zip(T1["K"], T1["T"], strict=True):
        g = imc_gains(-k, t, 40.0)
        n1, d1 = controller_tf(-k, t, 40.0)
        n2, d2 = pid_tf(g)
        # C = n1/d1 and n2/d2: cross-multiplied polynomials equal
        lhs = np.polymul(n1, d2)
        rhs = np.polymul(n2, d1)
        assert np.allclose(lhs, rhs, rtol=1e-9, atol=1e-12)


@pytest.mark.parametrize("ts", [0.02, 0.05, 0.1, 0.2, 0.5, 1.0])
@pytest.mark.parametrize("i", range(4))
def test_discretisation_within_1db_5deg(ts: float, i: int) -> None:
    b = banks.paper_bank()
    g = imc_gains(b.points[i].K, b.points[i].T, b.beta)
    r = check_against_continuous(g, ts)
    assert r["max_mag_err_db"] < 1.0
    assert r["max_phase_err_deg"] < 5.0


def test_discretisation_check_is_sensitive() -> None:
    """A wrong discretisation (derivative filter pole off) fails the same check."""
    import numpy as np

    from firmware.design import discretise as dz

    b = banks.paper_bank()
    g = imc_gains(b.points[3].K, b.points[3].T, b.beta)
    d = discretise(g, 0.5)
    bad = dz.DiscretePid(**{**d.__dict__, "a": d.a * 0.9})
    w = np.logspace(-2, math.log10(0.1 * math.pi / 0.5), 50)
    err = np.abs(20 * np.log10(np.abs(dz.discrete_response(bad, w)) / np.abs(dz.continuous_response(g, w))))
    assert err.max() > 1.0


def test_ts_out_of_range() -> None:
    with pytest.raises(ValueError):
        design_for("paper", ts=0.01)
    with pytest.raises(ValueError):
        design_for("paper", ts=1.5)


@pytest.mark.parametrize("v", [1.83, -11.5, 0.0008, 1e-7, 0.9990, 123.4, -2.5e-5])
def test_mant_shift(v: float) -> None:
    m, s = to_mant_shift(v)
    assert abs(m) < 2**30 and 0 <= s <= 62
    assert abs(from_mant_shift(m, s) - v) <= abs(v) * 2**-29
    _, _, _, rel = quant_error(v)
    assert rel < 2e-9


def test_generated_tables_match_design() -> None:
    d = design_for("paper", ts=0.1)
    cfg = d.config
    for i, dp in enumerate(d.discrete):
        pairs = (("kp", "kp"), ("ki", "ki"), ("kd", "kd"), ("da", "a"), ("db", "b"), ("pf", "alpha"))
        for name, attr in pairs:
            q = from_mant_shift(getattr(cfg, name + "_m")[i], getattr(cfg, name + "_s")[i])
            assert q == pytest.approx(getattr(dp, attr), rel=1e-8)
    assert cfg.n_points == 4
    assert cfg.thr[:3] == (638, 1020, 1530)
    assert cfg.thr[3:] == (0, 0, 0)
    assert cfg.kp_m[4:] == (0, 0)


def test_beta_per_bank_and_override() -> None:
    d = design_for("paper", beta=20.0)
    assert d.bank.beta == 20.0 and d.gains[0].gamma == pytest.approx(20.0 / 3)
    d2 = build_design(banks.paper_bank(), design_for("paper").settings.with_changes(beta=300))
    assert d2.bank.beta == 30.0


def test_user_bank_toml(tmp_path: Path) -> None:
    f = tmp_path / "ship.toml"
    f.write_text('name = "mine"\nu_nom = 8.0\nsign = "paper"\nbeta = 30\n'
                 "[[points]]\nspeed_ratio = 1.0\nK = -0.05\nT = 20.0\n"
                 "[[points]]\nspeed_ratio = 0.5\nK = -0.02\nT = 10.0\nspeed = 4.2\n")
    b = banks.get_bank(str(f))
    assert b.name == "mine" and b.beta == 30.0
    assert [p.speed for p in b.points] == [4.2, 8.0]  # sorted by speed
    assert b.points[0].K == 0.02  # paper sign converted
    d = build_design(b)
    assert d.config.n_points == 2 and d.config.thr[0] == 420


@pytest.mark.parametrize("text, msg", [
    ("u_nom = 8.0\n", "points"),
    ('u_nom = 8.0\nsign = "left"\n[[points]]\nspeed_ratio = 1\nK = 0.1\nT = 5\n', "sign"),
    ("u_nom = 8.0\n[[points]]\nspeed_ratio = 1\nK = -0.1\nT = 5\n", "K must be > 0"),
    ("u_nom = 8.0\n[[points]]\nspeed_ratio = 1\nT = 5\n", "needs"),
    ("u_nom = [\n", "cannot read"),
])
def test_bad_bank_files(tmp_path: Path, text: str, msg: str) -> None:
    f = tmp_path / "bad.toml"
    f.write_text(text)
    with pytest.raises(banks.BankError, match=msg):
        banks.load_bank_toml(f)


def test_missing_bank_file() -> None:
    with pytest.raises(banks.BankError, match="no such"):
        banks.get_bank("/nonexistent/bank.toml")


def test_linearized_bank_file_loads() -> None:
    b = banks.linearized_bank()
    assert b.u_nom == 7.0
    assert [round(p.speed_ratio, 3) for p in b.points] == [0.5, 0.8, 1.2, 1.5]
    assert all(p.K > 0 and p.T > 0 for p in b.points)
    d = build_design(b)
    assert d.config.thr[:3] == (350, 560, 840)


def test_linearized_bank_regenerates_identically() -> None:
    from plant_emulator import linearize as lin

    fits = [lin.linearize(s) for s in (3.5, 5.6, 8.4, 10.5)]
    regenerated = banks.bank_from_dict(__import__("tomllib").loads(lin.bank_toml(fits, 7.0)))
    stored = banks.linearized_bank()
    for a, b in zip(regenerated.points, stored.points, strict=True):
        assert a.K == pytest.approx(b.K, rel=1e-9)
        assert a.T == pytest.approx(b.T, rel=1e-9)
        assert a.speed == b.speed


def test_default_point_is_the_nominal_speed_controller() -> None:
    assert banks.paper_bank().default_point() == 2  # (0.8, 1.2] U_nom
    assert banks.linearized_bank().default_point() == 2
