"""bus."""

import os as _os

# the compiled frame path (bus/native.py, issue 17): used when built and current, unless STAND_PURE_PYTHON
if _os.environ.get("STAND_PURE_PYTHON", "") not in ("", "0") or _os.path.exists(
    _os.path.join(_os.path.dirname(__file__), "_native.json")
):
    from bus import native as _native

    _native.select()
