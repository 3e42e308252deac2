"""Numba's `njit` as the plant's kernels use it (numba is a dependency: the kernels are always compiled; the
plain-Python reference they are tested against is `plant_emulator.reference`)."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from numba import njit as _numba_njit


def njit(func: Callable[..., Any]) -> Callable[..., Any]:
    """Compile `func` in nopython mode with an on-disk cache."""
    return _numba_njit(cache=True, fastmath=False, nogil=True)(func)  # type: ignore[no-any-return]
