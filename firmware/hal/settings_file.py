"""The settings-store adapter of the node: `firmware.settings.SettingsStore` on a `FileEeprom`.

At boot it loads the newest valid slot (a missing or corrupt file gives the defaults and
`corrupt = True`: the node raises the settings alarm; never an exception). When the core reports a changed
persistent setting (`Outputs.settings_dirty`, e.g. the operator set a new rudder limit), `save_from(out)`
writes the runtime values into the other slot (A/B, CRC32), so a kill at any moment leaves a valid copy.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from firmware.settings import DEFAULTS, FileEeprom, Settings, SettingsStore


class SettingsFile:
    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        self.store = SettingsStore(FileEeprom(self.path))
        res = self.store.load()
        self.settings: Settings = res.settings
        self.corrupt = res.corrupt
        self.slot = res.slot

    @staticmethod
    def defaults() -> Settings:
        return DEFAULTS

    def set_bank(self, bank: str) -> None:
        self.settings = self.settings.with_changes(bank=bank)
        self.store.save(self.settings)

    def save_from(self, out: Any) -> None:
        new = self.settings.with_changes(
            rudder_limit=int(out.rudder_limit),
            off_heading_limit=int(out.off_heading_limit),
            off_heading_delay=int(out.off_heading_delay),
            rot=int(out.rot_preset),
            turn_mode=int(out.turn_mode),
            radius=int(out.radius),
            xte_limit=int(out.xte_limit),
            lookahead=int(out.lookahead),
        )
        if new != self.settings:
            self.settings = new
            self.slot = self.store.save(new)
