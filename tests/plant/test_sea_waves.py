"""Issue 12's sea model: the first-order wave yaw as a narrow-band process at the encounter frequency (the
default `resonator`), the old broadband Gauss-Markov moment still reachable (`gauss-markov`)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.signal import welch

from plant_emulator.plant import Plant, PlantConfig
from plant_emulator.sea import SEA_STATES, Sea, peak_frequency

H = 0.1


def _moment(sea: Sea, n: int, u: float, psi: float) -> np.ndarray:
    x = np.empty(n)
    for k in range(n):
        sea.loads(H, u, 0.0, psi)
        x[k] = sea.wave_moment
    return x


def _peak_and_share(x: np.ndarray) -> tuple[float, float]:
    f, p = welch(x, fs=1.0 / H, nperseg=4096)
    w = 2.0 * math.pi * f
    return float(w[int(np.argmax(p))]), float(p[w >= 0.3].sum() / p.sum())


def test_the_default_wave_yaw_has_its_power_at_the_wave_frequency() -> None:
    """Sea state 6, beam seas: the spectrum peaks at the sea's peak (Pierson-Moskowitz, 0.56 rad/s) and nearly
    all of it lies above 0.3 rad/s, out of the ship's yaw band (the old model: 0.21, no peak)."""
    x = _moment(Sea(6, seed=2), 36_000, 7.0, math.pi / 2)
    peak, share = _peak_and_share(x)
    assert peak == pytest.approx(peak_frequency(SEA_STATES[6].wave_height), rel=0.1)
    assert share > 0.9
    old_peak, old_share = _peak_and_share(_moment(Sea(6, seed=2, wave_model="gauss-markov"), 36_000, 7.0,
                                                  math.pi / 2))
    assert old_share < 0.35 and old_peak < 0.2


def test_the_encounter_frequency_moves_with_heading_and_speed() -> None:
    """Waves from the north (the wind's direction): heading north is head seas, south following."""
    w = {}
    for name, psi in (("head", 0.0), ("beam", math.pi / 2), ("following", math.pi)):
        sea = Sea(4, seed=1)
        _moment(sea, 10, 5.6, psi)
        w[name] = sea.encounter
    w0 = peak_frequency(SEA_STATES[4].wave_height)
    k = w0 * w0 / 9.81
    assert w["head"] == pytest.approx(w0 + k * 5.6)
    assert w["beam"] == pytest.approx(w0)
    assert w["following"] == pytest.approx(w0 - k * 5.6)
    slow = Sea(4, seed=1)
    _moment(slow, 10, 3.5, 0.0)
    assert w0 < slow.encounter < w["head"]


def _wave_frequency_heading_std(sea: int, heading_deg: float) -> float:
    from scipy.signal import butter, sosfiltfilt

    p = Plant(PlantConfig(model="container", sea=sea, seed=3, heading=math.radians(heading_deg), speed=7.0))
    psi = np.empty(6000)
    for k in range(psi.size):
        p.step(0.0 if k == 0 else None)
        psi[k] = p.ship.state[5]
    hp = sosfiltfilt(butter(4, 0.2 / (math.pi / H), "highpass", output="sos"), np.unwrap(psi))
    return math.degrees(float(hp[600:].std()))


@pytest.mark.parametrize(("sea", "lo", "hi"), [(4, 0.1, 0.35), (6, 0.3, 0.8)])
def test_the_ship_yaws_at_the_wave_frequency_by_a_plausible_amount(sea: int, lo: float, hi: float) -> None:
    """The container ship's heading above 0.2 rad/s: about 0.1 deg per metre of significant wave height."""
    assert lo < _wave_frequency_heading_std(sea, 45.0) < hi


def test_the_old_wave_model_is_the_old_gauss_markov_stream() -> None:
    """`gauss-markov` draws what the sea drew before issue 12: gust, wave moment, one normal each per step."""
    s = SEA_STATES[5]
    sea = Sea(5, seed=4, wave_model="gauss-markov")
    rng = np.random.default_rng(4)
    normals = rng.standard_normal(4096)
    x = 0.0
    a = math.exp(-H / s.wave_time)
    for k in range(500):
        sea.loads(H, 7.0, 0.0, 1.0)
        x = a * x + s.wave_yaw_std * math.sqrt(1.0 - a * a) * float(normals[2 * k + 1])
        assert sea.wave_moment == x


def test_calm_water_and_unknown_models() -> None:
    assert Sea(0).quiet and Sea(0, wave_model="gauss-markov").quiet
    with pytest.raises(ValueError, match="wave model"):
        Sea(4, wave_model="jonswap")


@pytest.mark.parametrize("kernel", ["python", "compiled"])
def test_the_low_frequency_heading_leaves_the_wave_yaw_out(kernel: str) -> None:
    """`Plant.wave_yaw` (the resonator's wave-frequency heading, -sigma_psi z2): the heading without it keeps
    little of the heading's power in the wave band (0.4-1.5 rad/s), with the kernel or without; none in calm
    water or on the old broadband sea (no wave-frequency part to split off)."""
    from scipy.signal import butter, sosfiltfilt

    p = Plant(PlantConfig(model="container", sea=6, seed=3, heading=math.radians(45.0), speed=7.0,
                          kernel=kernel))
    raw = np.empty(6000)
    wf = np.empty(6000)
    for k in range(raw.size):
        p.step(0.0 if k == 0 else None)
        raw[k] = p.state.heading
        w = p.wave_yaw
        assert w is not None
        wf[k] = w
    sos = butter(4, [0.4 / (math.pi / H), 1.5 / (math.pi / H)], "bandpass", output="sos")
    band_raw = sosfiltfilt(sos, np.unwrap(raw))[600:]
    band_lf = sosfiltfilt(sos, np.unwrap(raw) - wf)[600:]
    band_wf = sosfiltfilt(sos, wf)[600:]
    assert math.degrees(float(wf.std())) == pytest.approx(0.5, rel=0.15)  # sigma_psi in sea state 6
    # most of the band's power goes with it (the rest: the wave drift's and the gusts' broadband moments, and
    # the yaw damping's lag at w_e), and what stays is hardly the resonator's
    assert band_lf.std() < 0.5 * band_raw.std()
    assert abs(np.corrcoef(band_lf, band_wf)[0, 1]) < 0.3
    assert Plant(PlantConfig(model="container", sea=0)).wave_yaw is None
    assert Plant(PlantConfig(model="container", sea=6, wave_model="gauss-markov")).wave_yaw is None
