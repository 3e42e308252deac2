"""Speed scheduling of the PID bank: the paper's thresholds, plus hysteresis and a dwell time.

Paper rule (Table 1 points at 0.5, 0.8, 1.2, 1.5 U_nom): controller i is chosen for the smallest i with
stw <= thr[i]; the last controller above the last threshold. Beyond the paper: from the active controller,
moving up needs stw > thr + hyst and moving down needs stw <= thr - hyst; the indicated controller must
persist for ``dwell_ticks`` consecutive ticks before the switch. In STANDBY the paper's rule applies as is
(no hysteresis, no dwell): no rudder order is sent, so nothing can chatter, and engaging starts with the
controller the paper would pick. A lost speed log keeps the current controller.
"""

from __future__ import annotations

from .io import MAX_POINTS, Config


def indicated_point(cfg: Config, cur: int, stw: int, hyst: int) -> int:
    """The controller ``stw`` (0.01 m/s) indicates, with hysteresis around the active one ``cur``."""
    i = cur
    n = 0
    while n < MAX_POINTS and i < cfg.n_points - 1 and stw > cfg.thr[i] + hyst:
        i = i + 1
        n = n + 1
    n = 0
    while n < MAX_POINTS and i > 0 and stw <= cfg.thr[i - 1] - hyst:
        i = i - 1
        n = n + 1
    return i
