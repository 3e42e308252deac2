"""Shared fixtures for the plant emulator's tests."""

from __future__ import annotations

import importlib.util
import pathlib

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]


@pytest.fixture(scope="session")
def bench():  # type: ignore[no-untyped-def]
    """The benchmark script as a module (its baseline transcription doubles as a reference model)."""
    spec = importlib.util.spec_from_file_location("bench_plant", ROOT / "bench" / "bench_plant.py")
    assert spec and spec.loader
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod
