"""`autopilot identify`: Nomoto K, T from trial logs (synthetic candump logs of a known ship), refusals, the
bank file, --json."""

from __future__ import annotations

import gzip
import json
import math
import random
from pathlib import Path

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


def write_log(path: Path, *, trial: bool = True, speed: float = 7.0, speed_drift: float = 0.0,
              gap: tuple[float, float] | None = None, seconds: float = 1000.0, noise: float = 0.0,
              helm_deg: float = 0.0, seed: int = 1, gust_deg: float = 0.0) -> Path:
    """The core steering a first-order Nomoto ship (K_SHIP, T_SHIP), its bus as a candump log: 127250,
    127251, 128259 from the sensors, 127245 Position from the gear, 65300 from the autopilot. `gust_deg`: a
    yaw disturbance in rudder degrees (standard deviation) with the 20 s correlation of the wind's gusts
    (a first-order Gauss-Markov process), on top of the constant `helm_deg`."""
    rng = random.Random(seed)
    gust, a = 0.0, math.exp(-0.1 / 20.0)
    d = Driver(law=1)
    d.follow = False
    ship = NomotoShip(K=K_SHIP, T=T_SHIP, psi=1.0)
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
        out = d.tick(cmd, 0)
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
    assert set(p) == {"speed", "K", "T", "K_ci", "T_ci", "offset_deg", "fit_rms_deg"}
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
    with pytest.raises(ident.IdentifyError, match="drowns"):
        ident.identify_series(gusty)
