"""Numba's `njit` when numba is installed, else a no-op decorator (the kernels are plain Python on floats)."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

try:  # pragma: no cover - depends on the environment
    from numba import njit as _numba_njit

    HAVE_NUMBA = True
except ImportError:  # pragma: no cover
    _numba_njit = None  # type: ignore[assignment]
    HAVE_NUMBA = False


def njit(func: Callable[..., Any]) -> Callable[..., Any]:
    """Compile `func` in nopython mode with an on-disk cache, or return it unchanged without numba."""
    if _numba_njit is None:
        return func
    return _numba_njit(cache=True, fastmath=False, nogil=True)(func)  # type: ignore[no-any-return]
