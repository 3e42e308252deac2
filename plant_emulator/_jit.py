"""Numba's `njit` as the plant's kernels use it (numba is a dependency: the kernels are always compiled; the
plain-Python reference they are tested against is `plant_emulator.reference`).

The kernels are cached on disk (``cache=True``): a new process (a campaign worker, a `stand crossing --legs
parallel` leg) loads them instead of compiling them again (docs/plant.md, "Compiled kernels and their
cache"). Numba looks for a writable cache directory in this order: ``NUMBA_CACHE_DIR`` if set, the
package's ``__pycache__``, the user's cache directory (``~/.cache/numba``). When none is writable (a
read-only install and home), numba refuses ``cache=True`` at decoration, which would make the plant
unimportable: then the kernel compiles without a cache, as it did before, with the same machine code.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from numba import njit as _numba_njit

_OPTIONS: dict[str, Any] = {"fastmath": False, "nogil": True}


def njit(func: Callable[..., Any]) -> Callable[..., Any]:
    """Compile `func` in nopython mode, with an on-disk cache when a cache directory is writable."""
    try:
        return _numba_njit(cache=True, **_OPTIONS)(func)  # type: ignore[no-any-return]
    except RuntimeError as exc:  # "cannot cache function ...: no locator available for file ..."
        if "cannot cache" not in str(exc):
            raise
        return _numba_njit(cache=False, **_OPTIONS)(func)  # type: ignore[no-any-return]
