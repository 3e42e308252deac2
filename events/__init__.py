"""The event language of a run: one vocabulary of timeline actions (`events.vocabulary`) and one reader
(`events.parse`) for a stand scenario's `[[event]]` tables and `ship-plant run --event / --timeline`.

It lives apart from `stand/` and `plant_emulator/` because both read it and `plant_emulator` may not import
`stand` (docs/architecture.md, import rules); it is not a wire format, so not in `bus/`. It imports only
`bus` (the `UsageError` of every console script, the knot).
"""
