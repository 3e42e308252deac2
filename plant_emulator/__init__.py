"""plant_emulator."""

import bus as _bus  # noqa: F401  (the compiled frame path's selection, bus/native.py, before any module here)
