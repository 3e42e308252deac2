"""Issue 17: the run's plots are drawn without pyplot, on a fixed layout, with no more points a line than its
picture needs (stand/plots.py)."""

from __future__ import annotations

import subprocess
import sys

import numpy as np

from stand import plots


def test_plotting_a_run_never_imports_pyplot(tmp_path):
    """pyplot's import and figure manager are most of a short run's plotting start-up: plot_all draws
    through matplotlib.figure.Figure alone (the old module imported matplotlib.pyplot at its top)."""
    code = f"""
import sys
from pathlib import Path
from stand import plots
n = 40
t = [0.1 * i for i in range(n)]
cols = {{"t": t, "heading_deg": [90.0] * n, "heading_to_steer_deg": [91.0] * n, "setpoint_deg": [90.5] * n,
        "rudder_order_deg": [1.0] * n, "rudder_angle_deg": [0.5] * n, "controller": [3] * n,
        "stw_m_s": [5.0] * n, "speed_order_m_s": [5.0] * n, "lat": [38.0 + 1e-5 * i for i in range(n)],
        "lon": [5.0] * n}}
out = plots.plot_all(cols, Path({str(tmp_path)!r}), rudder_limit_deg=35.0, u_nom=8.0, chart=False)
assert [p.name for p in out] == ["yaw.png", "rudder.png", "controller.png", "speed.png", "track.png"], out
assert all(p.stat().st_size > 1000 for p in out)
print("matplotlib.pyplot" in sys.modules)
"""
    got = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert got.stdout.strip() == "False"


def test_a_long_line_keeps_each_pixel_columns_first_last_lowest_and_highest_point():
    rng = np.random.default_rng(17)
    n, columns = 20_000, 100
    x = np.arange(n) * 0.1
    y = np.cumsum(rng.normal(size=n))
    y[5000:5100] = np.nan  # a gap stays a gap
    k = plots.column_extremes(x, y, columns)
    assert len(k) < n // 10 and np.all(np.diff(k) > 0)
    col = np.clip(((x - x[0]) / (x[-1] - x[0]) * columns).astype(int), 0, columns - 1)
    kept = set(k.tolist())
    for c in range(columns):
        for part in np.split(np.where(col == c)[0], np.where(np.diff(np.where(col == c)[0]) > 1)[0] + 1):
            good = part[~np.isnan(y[part])]
            runs = np.split(good, np.where(np.diff(good) > 1)[0] + 1) if len(good) else []
            for r in runs:
                assert {int(r[0]), int(r[-1])} <= kept
                assert y[r].min() in y[k] and y[r].max() in y[k]
    assert np.isnan(y[k]).any()  # the gap's first NaN is kept: the line is broken there
    assert len(plots.column_extremes(x[:400], y[:400], columns)) == 400  # short lines are drawn whole


def test_a_step_series_keeps_only_its_changes_and_draws_the_same_stairs():
    x = np.arange(10.0)
    y = np.array([1, 1, 1, 2, 2, 3, 3, 3, np.nan, np.nan])
    sx, sy = plots._steps(x, y)
    assert list(sx) == [0, 3, 5, 8, 9]
    # where="post": the value at any x is the last kept point's at or before it
    for xi, yi in zip(x, y, strict=True):
        j = np.searchsorted(sx, xi, side="right") - 1
        assert (np.isnan(yi) and np.isnan(sy[j])) or sy[j] == yi
