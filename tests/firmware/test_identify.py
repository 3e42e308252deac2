"""`autopilot identify`: Nomoto K, T from trial logs (synthetic candump logs of a known ship), refusals, the
bank file, --json."""

from __future__ import annotations

import gzip
import json
import math
import random
from pathlib import Path

import numpy as np
import pytest
from coresim import Driver

from bus.logfiles import candump_line
from bus.n2k import ids, proprietary
from bus.n2k.pgns import encode_raw
from firmware.cli import main
from firmware.core import io
from firmware.design.banks import load_bank_toml
from firmware.design.sim import NomotoShip

K_SHIP, T_SHIP = 0.12, 90.0


# the nonlinear second-order ship (Norrbin / Bech): T1 T2 r'' + (T1 + T2) r' + r + alpha r^3 = K (d + T3 d'),
# the container ship's small-signal model and spiral at 7 m/s (`ship-plant linearize`: K 0.121, T 98.1 s)
NL_K, NL_T1, NL_T2, NL_T3, NL_ALPHA = 0.121, 110.0, 8.2, 20.1, 1.6e4


class CubicShip:
    """`NomotoShip`'s interface (order, delta, psi, r, advance) for the nonlinear second order; states r and
    y = T1 T2 r' - K T3 d (no derivative of the rudder needed), Euler at 0.02 s."""

    def __init__(self, K: float, T1: float, T2: float, T3: float, alpha: float, psi: float = 1.0,
                 stiffness: float = 0.0) -> None:
        self.K, self.T1, self.T2, self.T3, self.alpha = K, T1, T2, T3, alpha
        self.psi, self.r, self.delta, self.order = psi, 0.0, 0.0, 0.0
        self.stiffness, self.psi_ref = stiffness, psi  # a steady wind's weathervane stiffness, 1/s
        self.y = 0.0
        self.gear = NomotoShip(K=K, T=100.0)  # its rudder gear's limits

    def advance(self, ts: float, disturbance: float) -> None:
        n = 5
        h = ts / n
        dmax = self.gear.gear_rate * h
        target = max(-self.gear.gear_max, min(self.gear.gear_max, self.order))
        t12 = self.T1 * self.T2
        for _ in range(n):
            self.delta += max(-dmax, min(dmax, target - self.delta))
            d = self.delta + disturbance
            r = self.r
            dr = (self.y + self.K * self.T3 * d) / t12
            dy = (self.K * d - (self.T1 + self.T2) * dr - r - self.alpha * r ** 3
                  - self.stiffness * (self.psi - self.psi_ref))
            self.psi += r * h
            self.r = r + dr * h
            self.y += dy * h


def write_log(path: Path, *, trial: bool = True, speed: float = 7.0, speed_drift: float = 0.0,
              gap: tuple[float, float] | None = None, seconds: float = 1000.0, noise: float = 0.0,
              helm_deg: float = 0.0, seed: int = 1, gust_deg: float = 0.0, amp_deg: float = 0.0,
              cubic: bool = False, stiffness: float = 0.0) -> Path:
    """The core steering a first-order Nomoto ship (K_SHIP, T_SHIP), its bus as a candump log: 127250,
    127251, 128259 from the sensors, 127245 Position from the gear, 65300 from the autopilot. `gust_deg`: a
    yaw disturbance in rudder degrees (standard deviation) with the 20 s correlation of the wind's gusts
    (a first-order Gauss-Markov process), on top of the constant `helm_deg`. A negative `amp_deg`: the
    two-level PRBS (CMD_TRIAL's negative argument) at |amp_deg| and 3 times it; `stiffness` (1/s, the cubic
    ship): a steady wind's weathervane stiffness, a yaw rate -stiffness (psi - psi_0) in the model."""
    rng = random.Random(seed)
    gust, a = 0.0, math.exp(-0.1 / 20.0)
    d = Driver(law=1)
    d.follow = False
    ship: NomotoShip | CubicShip = (CubicShip(NL_K, NL_T1, NL_T2, NL_T3, NL_ALPHA, stiffness=stiffness)
                                    if cubic else NomotoShip(K=K_SHIP, T=T_SHIP, psi=1.0))
    arg = round(math.radians(amp_deg) * 1e4)  # CMD_TRIAL's argument: the PRBS amplitude (0 = 1 deg)
    lines = []
    t0 = 1_780_000_000.0
    n = int(seconds * 10)
    for k in range(n):
        t = t0 + k * 0.1
        lost = gap is not None and gap[0] <= k * 0.1 < gap[1]
        d.send_heading = not lost
        hdg = (ship.psi + rng.gauss(0.0, noise)) % (2 * math.pi)
        d.heading = round(hdg * 1e4) % io.HEADING_FULL
        d.rot = round(ship.r / 3.125e-8)
        d.rudder = round(ship.delta * 1e4)
        cmd = io.CMD_ENGAGE if k == 5 else (io.CMD_TRIAL if trial and k == 3000 else 0)
        out = d.tick(cmd, arg if cmd == io.CMD_TRIAL else 0)
        if out.rudder_order_valid:
            ship.order = out.rudder_order / 1e4
        u = speed + speed_drift * k * 0.1 / seconds
        sid = k % 250
        if not lost:
            lines.append(candump_line(t, "vcan0", ids.compose(2, 127250, 10), encode_raw(
                127250, {"sid": sid, "heading": d.heading, "reference": 0})))
            lines.append(candump_line(t, "vcan0", ids.compose(2, 127251, 10), encode_raw(
                127251, {"sid": sid, "rate": d.rot})))
        lines.append(candump_line(t, "vcan0", ids.compose(2, 127245, 11), encode_raw(
            127245, {"instance": 0, "position": d.rudder})))
        if k % 10 == 0:
            lines.append(candump_line(t, "vcan0", ids.compose(2, 128259, 12), encode_raw(
                128259, {"sid": sid, "speedWaterReferenced": round(u * 100)})))
        if k % 2 == 0:
            lines.append(candump_line(t, "vcan0", ids.compose(3, proprietary.STATUS_PGN, 20),
                                      proprietary.encode_status(out.mode, 0, 0, 0, out.setpoint, 0)))
        gust = a * gust + gust_deg * math.sqrt(1.0 - a * a) * rng.gauss(0.0, 1.0)
        ship.advance(0.1, math.radians(helm_deg + gust))
    path.parent.mkdir(parents=True, exist_ok=True)
    text = "\n".join(lines) + "\n"
    if path.suffix == ".gz":
        with gzip.open(path, "wt") as fh:
            fh.write(text)
    else:
        path.write_text(text)
    return path


@pytest.fixture(scope="module")
def trials(tmp_path_factory) -> Path:
    root = tmp_path_factory.mktemp("trials")
    write_log(root / "trial-7" / "candump.log.gz", helm_deg=-2.0, noise=0.0005)
    return root


def test_identifies_k_t_and_the_weather_helm_from_a_gz_run_folder(trials, capsys):
    assert main(["identify", str(trials), "--json"]) == 0
    out = capsys.readouterr().out
    d = json.loads(out)
    assert list(d) == ["points"] and len(d["points"]) == 1
    p = d["points"][0]
    # the keys, then the model's name, the PRBS amplitude, the Cramer-Rao bound, K at the relay
    assert list(p)[:7] == ["speed", "K", "T", "K_ci", "T_ci", "offset_deg", "fit_rms_deg"]
    assert set(p) == {"speed", "K", "T", "K_ci", "T_ci", "offset_deg", "fit_rms_deg", "model",
                      "amplitude_deg", "crb_K_pct", "crb_T_pct", "K_turn"}
    assert p["amplitude_deg"] == pytest.approx(1.0, abs=0.05) and p["model"] in ("1st", "2nd")
    assert p["speed"] == pytest.approx(7.0, abs=0.01)
    assert p["K"] == pytest.approx(K_SHIP, rel=0.05)
    assert p["T"] == pytest.approx(T_SHIP, rel=0.10)
    assert p["K_ci"][0] < p["K"] < p["K_ci"][1] and p["T_ci"][0] < p["T"] < p["T_ci"][1]
    assert p["offset_deg"] == pytest.approx(2.0, abs=0.3)  # the rudder that keeps her straight
    assert 0 < p["fit_rms_deg"] < 0.5


def test_bank_toml_loads_as_a_bank_and_plots_are_written(trials, tmp_path, capsys):
    bank = tmp_path / "identified.toml"
    assert main(["identify", str(trials / "trial-7"), "--bank-toml", str(bank), "--plot",
                 str(tmp_path / "plots")]) == 0
    b = load_bank_toml(bank)
    assert len(b.points) == 1 and b.points[0].K == pytest.approx(K_SHIP, rel=0.05)
    assert list((tmp_path / "plots").glob("identify-*.png"))
    assert main(["gains", "--bank", str(bank)]) == 0
    assert main(["design", "--bank", str(bank), "--json"]) == 0
    assert main(["export-c", str(tmp_path / "c"), "--bank", str(bank)]) == 0
    assert (tmp_path / "c" / "ap_tables.h").is_file()
    assert "K_turn" in bank.read_text()
    capsys.readouterr()


@pytest.mark.parametrize("case,reason", [
    ("no_trial", "too little excitation"),
    ("speed", "speed not steady"),
    ("gap", "heading lost"),
    # a gusty yaw moment (0.5 deg of rudder, 20 s) in the PRBS's band: main printed K 41 % off
    ("gusts", "the yaw disturbance drowns the trial's excitation"),
])
def test_refuses_a_log_that_cannot_identify(tmp_path, capsys, case, reason):
    kw: dict = {"no_trial": {"trial": False}, "speed": {"speed_drift": 1.0},
                "gap": {"gap": (500.0, 505.0)},
                "gusts": {"gust_deg": 0.5, "seed": 2, "noise": 0.0009, "helm_deg": -2.0}}[case]
    log = write_log(tmp_path / "candump.log", **kw)
    assert main(["identify", str(log), "--json"]) == 2
    cap = capsys.readouterr()
    assert cap.out == ""  # no numbers
    assert reason in cap.err and len(cap.err.strip().splitlines()) == 1


def test_a_log_without_the_sensors_on_nmea2000_is_refused(tmp_path, capsys):
    log = tmp_path / "candump.log"
    log.write_text(candump_line(1.0, "vcan0", ids.compose(2, 127245, 11),
                                encode_raw(127245, {"instance": 0, "position": 10})) + "\n")
    assert main(["identify", str(log)]) == 2
    assert "no heading" in capsys.readouterr().err


def test_identify_imports_nothing_from_the_plant() -> None:
    import subprocess
    import sys

    code = ("import sys, firmware.identify, firmware.design.identify; "
            "print(sorted(m for m in sys.modules if m.startswith(('plant_emulator', 'stand'))))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]"


def test_a_noisy_calm_log_keeps_its_numbers_and_the_gusty_one_is_refused_only_by_the_spread(tmp_path):
    """The refits under the log's own residual run only when the residual is more than the heading
    sensor's noise: a calm log with noise identifies as before; without the spread check the gusty log
    gives numbers (the old behaviour, which the bench shows beside the new)."""
    from firmware import identify as logs
    from firmware.design import identify as ident

    calm = logs.read_series(write_log(tmp_path / "calm" / "candump.log", noise=0.0009, helm_deg=-2.0))
    a, b = ident.identify_series(calm), ident.identify_series(calm, spread_check=False)
    assert a.best.K == b.best.K and a.best.K == pytest.approx(K_SHIP, rel=0.05)
    gusty = logs.read_series(write_log(tmp_path / "gusty" / "candump.log", noise=0.0009, helm_deg=-2.0,
                                       gust_deg=0.5, seed=2))
    old = ident.identify_series(gusty, spread_check=False)
    assert abs(old.best.K / K_SHIP - 1.0) > 0.2  # the old identification's numbers, far off
    with pytest.raises(ident.IdentifyError, match="drowns") as exc:
        ident.identify_series(gusty)
    # item 2 of identsea2: the refusal says why with a number, the Cramer-Rao bound and the length needed
    assert "Cramer-Rao bound" in str(exc.value) and "need a PRBS of about" in str(exc.value)


def test_the_cramer_rao_bound_is_tight_in_calm_water_and_wide_under_gusts(tmp_path):
    """The bound from the log's own rudder and residual spectrum: a calm noisy log within the goal (and no
    wider than the Jacobian's interval); the gusty one beyond it, with a longer PRBS needed."""
    from firmware import identify as logs
    from firmware.design import identify as ident

    calm = ident.identify_series(logs.read_series(write_log(tmp_path / "calm" / "candump.log", noise=0.0009,
                                                            helm_deg=-2.0)))
    b = calm.bound
    assert b is not None and b.window_s == pytest.approx(480.0, abs=1.0)
    assert b.K_pct < 5.0 and b.T_pct < 10.0 and b.need_s < b.window_s
    assert b.K_pct / 100 <= 1.05 * (calm.best.K_ci[1] - calm.best.K) / calm.best.K
    gusty = ident.identify_series(logs.read_series(write_log(tmp_path / "gusty" / "candump.log", noise=0.0009,
                                                             helm_deg=-2.0, gust_deg=0.5, seed=2)),
                                  spread_check=False)
    g = gusty.bound
    assert g is not None and g.K_pct > 10 * b.K_pct and g.need_s > 100 * b.need_s


def test_the_wind_instrument_and_the_gnss_course_are_read_and_give_the_true_wind_regressors(tmp_path):
    """130306 (apparent) and 129026 in the log: the series holds them; the window's regressors come from the
    true wind (the apparent turned by the heading plus the ground velocity), so a ship whose own motion
    alone makes the apparent wind (no true wind) has zero regressors."""
    from firmware import identify as logs
    from firmware.design import identify as ident

    path = write_log(tmp_path / "w" / "candump.log", noise=0.0009)
    s0 = logs.read_series(path)
    lines = []
    for t, _hdg in s0.heading:
        # no true wind: the apparent wind is the ship's own 7 m/s from ahead (angle 0); 129026 at 1 Hz
        lines.append(candump_line(t, "vcan0", ids.compose(2, 130306, 14), encode_raw(
            130306, {"sid": 0, "windSpeed": 700, "windAngle": 0, "reference": 2})))
    for t, hdg in s0.heading[::10]:
        lines.append(candump_line(t, "vcan0", ids.compose(2, 129026, 13), encode_raw(
            129026, {"sid": 0, "cogReference": 0, "cog": round(hdg * 1e4), "sog": 700})))
    with path.open("a") as fh:
        fh.write("\n".join(lines) + "\n")
    s = logs.read_series(path)
    assert len(s.wind) == len(s0.heading) and s.wind[0][1:] == (7.0, 0.0)
    assert len(s.cogsog) == len(s0.heading[::10])
    (a, b), _ = ident.trial_windows(s)
    w = ident.window(s, a, b, "PRBS")
    assert w.wind_n is not None and w.wind_y is not None and len(w.wind_n) == len(w.t)
    assert float(np.max(np.abs(w.wind_n))) < 1.0 and float(np.max(np.abs(w.wind_y))) < 0.2
    w0 = ident.window(s0, a, b, "PRBS")
    assert w0.wind_n is None  # no instrument on the bus: no regressor


@pytest.fixture(scope="module")
def cubic_log(tmp_path_factory) -> Path:
    """A +-3 deg PRBS on the nonlinear second-order ship, the gyro's noise (0.05 deg)."""
    return write_log(tmp_path_factory.mktemp("cubic") / "trial-7" / "candump.log.gz", cubic=True, amp_deg=3.0,
                     noise=0.0009, helm_deg=-1.0)


def test_a_larger_prbs_on_a_nonlinear_ship_gives_the_small_signal_k_and_t(cubic_log, capsys):
    """issue 15 (identnl): a +-3 deg PRBS reaches the yaw's nonlinear range, where the linear second order
    reads K and T low (main printed them so); the nonlinear fit's K and T are the small-signal model
    (alpha -> 0) within the goal, and alpha is printed, in the JSON and in the bank."""
    from firmware import identify as logs
    from firmware.design import identify as ident

    pt = ident.identify_series(logs.read_series(cubic_log))
    lin = pt.linear
    assert lin is not None and not lin.nonlinear  # the linear second order, kept beside for the record
    assert lin.K < 0.95 * NL_K  # what the linear model makes of the larger PRBS: low
    b = pt.best
    assert b.nonlinear and b.alpha is not None and b.alpha > 0
    assert b.K == pytest.approx(NL_K, rel=0.05)
    assert b.T == pytest.approx(NL_T1 + NL_T2 - NL_T3, rel=0.10)
    assert b.alpha == pytest.approx(NL_ALPHA, rel=0.5)
    assert pt.amplitude_deg == pytest.approx(3.0, abs=0.1)
    # the steady turn rate the model gives at 10 deg: the spiral, under the linear K d
    r10 = ident.steady_rate(b, math.radians(10.0))
    assert 0.3 * NL_K * math.radians(10.0) < r10 < 0.8 * NL_K * math.radians(10.0)
    assert main(["identify", str(cubic_log.parent), "--json"]) == 0
    p = json.loads(capsys.readouterr().out)["points"][0]
    assert p["model"] == "2nd+cubic" and p["K"] == pytest.approx(b.K) and p["alpha"] == pytest.approx(b.alpha)
    assert p["alpha_ci"][0] < p["alpha"] < p["alpha_ci"][1]


def test_the_bank_of_a_nonlinear_fit_carries_alpha_and_the_turn_rate(cubic_log, tmp_path, capsys):
    bank = tmp_path / "nl.toml"
    assert main(["identify", str(cubic_log.parent), "--bank-toml", str(bank)]) == 0
    text = capsys.readouterr().out
    assert "2nd+cubic" in text and "alpha" in text
    b = load_bank_toml(bank)
    assert b.points[0].K == pytest.approx(NL_K, rel=0.05)
    body = bank.read_text()
    assert "alpha = " in body and "r_turn_10deg = " in body
    assert main(["design", "--bank", str(bank), "--json"]) == 0
    capsys.readouterr()


def test_a_gusty_log_with_a_larger_prbs_is_still_refused_clearly(tmp_path, capsys):
    """The nonlinear fit does not turn a log that cannot identify into numbers: gusts in the PRBS's band
    (1 deg of rudder, 20 s) under a +-3 deg PRBS are refused in one line, no numbers (the refits under the
    log's residual, or before them the PRBS the heading bound has turned into too few reversals)."""
    log = write_log(tmp_path / "candump.log", cubic=True, amp_deg=3.0, noise=0.0009, gust_deg=1.0, seed=2)
    assert main(["identify", str(log), "--json"]) == 2
    cap = capsys.readouterr()
    assert cap.out == ""
    assert ("drowns the trial's excitation" in cap.err or "too little excitation" in cap.err)
    assert len(cap.err.strip().splitlines()) == 1


def test_a_two_level_prbs_with_the_winds_stiffness_gives_k_t_alpha_and_the_stiffness(tmp_path, capsys):
    """issue 15 (identsea): the two-level PRBS (1 and 3 deg in one trial) on the nonlinear ship with a steady
    wind's weathervane stiffness (0.002 1/s: 0.1 deg/s at 3 deg off the trial's heading): the model without
    the stiffness (main's) reads K 11 % and T 22 % low; the weather model gives K, T, alpha and the stiffness
    back within the goal, its intervals holding the true values."""
    from firmware import identify as logs
    from firmware.design import identify as ident

    c = 0.002
    log = write_log(tmp_path / "trial-7" / "candump.log.gz", cubic=True, amp_deg=-1.0, noise=0.0009,
                    helm_deg=-1.0, stiffness=c)
    s = logs.read_series(log)
    t_true = NL_T1 + NL_T2 - NL_T3
    old = ident.identify_series(s).best  # the cubic model alone (the default), as main fits it
    assert old.stiffness is None and (old.K < 0.95 * NL_K or old.T < 0.9 * t_true)
    pt = ident.identify_series(s, weather=True)
    b = pt.best
    assert pt.amplitude_deg == pytest.approx(3.0, abs=0.1)  # the outer level of the two
    assert b.stiffness is not None and b.stiffness_ci is not None
    assert b.K == pytest.approx(NL_K, rel=0.05) and b.K_ci[0] < NL_K < b.K_ci[1]
    assert b.T == pytest.approx(t_true, rel=0.10) and b.T_ci[0] < t_true < b.T_ci[1]
    assert b.alpha == pytest.approx(NL_ALPHA, rel=0.5)
    assert b.stiffness == pytest.approx(c, rel=0.25) and b.stiffness_ci[0] < c < b.stiffness_ci[1]
    assert main(["identify", str(log.parent), "--json", "--weather"]) == 0
    p = json.loads(capsys.readouterr().out)["points"][0]
    assert p["model"] == "2nd+cubic+weather" and p["stiffness"] == pytest.approx(b.stiffness)


def test_a_calm_two_level_log_keeps_the_cubic_model_without_the_weather(tmp_path):
    """No wind, no disturbance: the stiffness is not significant and no disturbance is in the residual, so the
    cubic model is kept as it is (K and T within 1 %)."""
    from firmware import identify as logs
    from firmware.design import identify as ident

    log = write_log(tmp_path / "candump.log", cubic=True, amp_deg=-1.0, noise=0.0009, helm_deg=-1.0)
    b = ident.identify_series(logs.read_series(log), weather=True).best
    assert b.nonlinear and b.stiffness is None
    assert b.K == pytest.approx(NL_K, rel=0.01) and b.T == pytest.approx(NL_T1 + NL_T2 - NL_T3, rel=0.02)
