"""The sea trial started from the bridge panel over the bus (65301 command 3), shown in 65300, handed back."""

from __future__ import annotations

from bus.n2k import pgns, proprietary
from firmware.core import io as core_io
from firmware.core import trial
from stand.rig import Stand, StandConfig


def test_the_trial_command_round_trips_and_is_named():
    assert proprietary.decode_command(proprietary.encode_command(proprietary.CMD_TRIAL, 350)) == (3, 350)
    assert pgns.LOOKUPS["STEERING_STAND_COMMAND"][proprietary.CMD_TRIAL] == "Trial"


def test_panel_starts_the_trial_the_status_shows_it_standby_aborts_it(tmp_path):
    s = Stand(StandConfig(plant="paper", run_dir=tmp_path, seed=5))
    try:
        s.run(1.0)
        s.panel.trial()  # in STANDBY: refused, the panel gives it up
        s.run(8.0)
        assert s.snapshot()["mode"] == core_io.MODE_STANDBY
        assert s.panel.counters()["unconfirmed"] == 1
        s.panel.engage()
        s.run(30.0)
        s.panel.trial(0.0035)
        s.run(2.0)
        snap = s.snapshot()
        assert snap["mode"] == core_io.MODE_TRIAL
        assert s.panel.ext["mode"] == core_io.MODE_TRIAL
        assert s.panel.counters()["pending"] == 0  # confirmed by the status
        assert abs(abs(snap["rudder_order"] - s.autopilot.state.tbias * 1e-4) - 0.0035) < 2e-4
        s.panel.standby()
        s.run(1.0)
        assert s.snapshot()["mode"] == core_io.MODE_TRIAL and s.snapshot()["rudder_order"] == 0.0  # midships
        s.run(trial.TRIAL_END_S + 1.0)
        assert s.snapshot()["mode"] == core_io.MODE_STANDBY
    finally:
        s.close()


def test_the_panel_starts_the_two_level_prbs_with_a_negative_argument(tmp_path):
    """issue 15 (identsea): `trial(amplitude, levels=2)` sends -amplitude (65301 command 3): the core's
    two-level PRBS, each bit at the amplitude or three times it; levels other than 1 and 2 are refused."""
    import pytest

    s = Stand(StandConfig(plant="paper", run_dir=tmp_path, seed=5))
    try:
        with pytest.raises(ValueError):
            s.panel.trial(0.0035, levels=3)
        s.run(1.0)
        s.panel.engage()
        s.run(30.0)
        s.panel.trial(0.0035, levels=2)
        s.run(2.0)
        assert s.snapshot()["mode"] == core_io.MODE_TRIAL
        assert s.autopilot.state.tamp == -35  # the two-level flag: the amplitude kept negative
        seen = set()
        s.run(13.0)  # mid-bit: 15 s into each 30 s bit
        for _ in range(trial.TRIAL_BITS):
            seen.add(round(abs(s.snapshot()["rudder_order"] - s.autopilot.state.tbias * 1e-4), 4))
            s.run(float(trial.TRIAL_HOLD_S))
        assert seen <= {0.0035, 0.0105} and len(seen) == 2
    finally:
        s.close()
