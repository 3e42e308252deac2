"""`[sea] wave_model` (issue 12's sea model): parsed, checked, written back, passed to the plant."""

from __future__ import annotations

import pytest

from bus.cli_common import UsageError
from stand import scenario
from stand.drive import stand_config_values

BASE = """
name = "waves"
duration = "00:01:00"
[sea]
state = 6
"""


def test_the_default_is_the_resonator_and_the_old_model_is_reachable(tmp_path) -> None:
    sc = scenario.loads(BASE)
    assert sc.wave_model == "resonator"
    assert "wave_model" not in scenario.dumps(sc)
    old = scenario.loads(BASE + 'wave_model = "gauss-markov"\n')
    assert old.wave_model == "gauss-markov"
    again = scenario.loads(scenario.dumps(old))
    assert again.wave_model == "gauss-markov"
    assert stand_config_values(old, tmp_path, {})["wave_model"] == "gauss-markov"


def test_an_unknown_wave_model_is_a_user_error() -> None:
    with pytest.raises((UsageError, scenario.ScenarioError), match="wave_model"):
        scenario.loads(BASE + 'wave_model = "jonswap"\n')


def test_the_stand_builds_the_plant_with_the_wave_model() -> None:
    from stand.rig import StandConfig

    assert StandConfig().wave_model == "resonator"
    from plant_emulator.plant import Plant, PlantConfig

    assert Plant(PlantConfig(sea=6, wave_model="gauss-markov")).sea.wave_model == "gauss-markov"
