"""The autopilot core: integer-only, a pure step function at a fixed rate (ported line by line to C)."""

from __future__ import annotations

from .autopilot import reset, step
from .io import Config, Inputs, Outputs, State

__all__ = ("Config", "Inputs", "Outputs", "State", "reset", "step")
