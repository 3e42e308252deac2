"""The stand's step-function hook (`StandConfig.core_hook`): what a recorder of the core's inputs uses
instead of swapping a module global of firmware.node (issue 13 item 8)."""

from __future__ import annotations

import math

import pytest

from firmware.c import equivalence as eq
from firmware.core import autopilot
from stand.c_vectors import CoreRecorder
from stand.rig import Stand, StandConfig


def _short(**kw: object) -> Stand:
    s = Stand(StandConfig(plant="paper", seed=5, **kw))  # type: ignore[arg-type]
    s.run(1.0)
    s.panel.engage()
    s.panel.set_heading(math.radians(5))
    s.run(3.0)
    return s


def test_the_hook_sees_every_tick_and_changes_nothing() -> None:
    rec = CoreRecorder()
    hooked, plain = _short(core_hook=rec), _short()
    try:
        assert hooked.snapshot() == plain.snapshot()
        assert rec.config is hooked.core_config and rec.boot_alarms == 0
        assert len(rec.inputs) == hooked.autopilot.ticks == plain.autopilot.ticks > 30
        assert all(len(row) == len(eq.INPUT_NAMES) for row in rec.inputs)
        heading = eq.INPUT_NAMES.index("heading")
        assert rec.inputs[-1][heading] == hooked.autopilot.inp.heading
    finally:
        hooked.close()
        plain.close()


def test_the_hook_is_given_the_nodes_step_and_is_called_again_on_restart() -> None:
    given: list[object] = []

    def hook(step, config, boot):  # type: ignore[no-untyped-def]
        given.append(step)
        return step

    s = _short(core_hook=hook, core="python")
    try:
        assert given == [autopilot.step]
        s.restart()
        assert given == [autopilot.step, autopilot.step]
    finally:
        s.close()
    given.clear()
    s = _short(core_hook=hook, core="c")  # the C core's step (a new one, reset, on restart)
    try:
        s.restart()
        assert [type(getattr(g, "__self__", None)).__name__ for g in given] == ["CCoreStep", "CCoreStep"]
        assert given[0].__self__ is not given[1].__self__  # type: ignore[attr-defined]
    finally:
        s.close()


def test_the_hook_needs_the_in_process_autopilot() -> None:
    with pytest.raises(ValueError, match="core_hook"):
        Stand(StandConfig(plant="paper", can="zenoh", core_hook=CoreRecorder()))
