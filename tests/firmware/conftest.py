"""Fixtures the firmware tests share."""

from __future__ import annotations

from pathlib import Path

import pytest

from firmware.hal import c_node


@pytest.fixture(scope="module")
def lib() -> Path:
    """The C node's host library (firmware/c/app on the host test board), built once; skipped without a C
    compiler."""
    try:
        return c_node.build()
    except (OSError, RuntimeError) as exc:  # no C compiler
        pytest.skip(f"C node does not build: {exc}")
