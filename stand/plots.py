"""PNG plots of a run, like the paper's Figures 7-10 (matplotlib's Figure drawn by Agg, no pyplot).

yaw.png (heading with the heading to steer), rudder.png (rudder angle and order with the limits),
controller.png (the active controller over time, Figure 9), speed.png (speed through water and the order,
with the switching bands), track.png (latitude/longitude with the ports and a coastline from
global-land-mask's 1 km raster).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.figure import Figure

PLOTS = ("yaw", "rudder", "controller", "speed", "track")

#: each figure's fixed layout (Figure.subplots_adjust, fractions of the figure), what tight_layout found for
#: it with a margin for wider tick labels: tight_layout ran a text-extent pass per figure, about 30 % of the
#: plotting time of a short run (issue 17).
LAYOUT: dict[str, dict[str, float]] = {
    "yaw": {"left": 0.09, "right": 0.983, "bottom": 0.12, "top": 0.929, "hspace": 0.161},
    "rudder": {"left": 0.085, "right": 0.983, "bottom": 0.161, "top": 0.906},
    "controller": {"left": 0.065, "right": 0.983, "bottom": 0.207, "top": 0.879},
    "speed": {"left": 0.07, "right": 0.983, "bottom": 0.194, "top": 0.887},
    "track": {"left": 0.14, "right": 0.979, "bottom": 0.083, "top": 0.952},
}


def _figure(figsize: tuple[float, float], **subplots: Any) -> tuple[Figure, Any]:
    """A figure at 110 dpi and its axes, drawn by Agg through Figure.savefig: no pyplot (its import and
    its figure manager are most of a short run's plotting start-up)."""
    fig = Figure(figsize=figsize, dpi=110)
    return fig, fig.subplots(**subplots)


def _save(fig: Figure, path: Path, layout: str) -> None:
    fig.subplots_adjust(**LAYOUT[layout])
    fig.savefig(path)


def _columns(fig: Figure) -> int:
    """Pixel columns of the figure (an upper bound on any axes' width)."""
    return int(math.ceil(fig.get_figwidth() * fig.dpi))


def column_extremes(x: np.ndarray, y: np.ndarray, columns: int) -> np.ndarray:
    """Indices of the points of the line (x, y), x ascending, that draw the same picture on `columns` pixel
    columns across x's range: every point if there are no more than 4 a column; else, of each run of
    valid points inside one column, its first, last, lowest and highest point, and the first NaN of each
    gap (the line stays broken there), in order."""
    n = len(y)
    if n <= 4 * columns or n < 2:
        return np.arange(n)
    x0, x1 = float(np.nanmin(x)), float(np.nanmax(x))
    if not x1 > x0:
        return np.arange(n)
    col = np.clip(((x - x0) / (x1 - x0) * columns).astype(np.int64), 0, columns - 1)
    valid = ~np.isnan(y)
    start = np.ones(n, dtype=bool)
    start[1:] = (col[1:] != col[:-1]) | (valid[1:] != valid[:-1])
    end = np.ones(n, dtype=bool)
    end[:-1] = start[1:]
    keep = start | (end & valid)
    idx = np.arange(n)
    vi, gi = idx[valid], np.cumsum(start)[valid]
    order = np.lexsort((y[valid], gi))
    gs = gi[order]
    first = np.ones(len(gs), dtype=bool)
    first[1:] = gs[1:] != gs[:-1]
    last = np.ones(len(gs), dtype=bool)
    last[:-1] = first[1:]
    keep[vi[order[first]]] = True
    keep[vi[order[last]]] = True
    return idx[keep]


def _thin(x: np.ndarray, y: np.ndarray, columns: int) -> tuple[np.ndarray, np.ndarray]:
    """(x, y) with only the points column_extremes keeps."""
    k = column_extremes(x, y, columns)
    return x[k], y[k]


def _steps(x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """A step series (drawn where="post") with only its changes and its last point: the same stairs."""
    if len(y) < 3:
        return x, y
    same = (y[1:] == y[:-1]) | (np.isnan(y[1:]) & np.isnan(y[:-1]))
    keep = np.ones(len(y), dtype=bool)
    keep[1:-1] = ~same[:-1]
    return x[keep], y[keep]


def _time_axis(t: Sequence[float]) -> tuple[np.ndarray, str]:
    ta = np.asarray(t, dtype=float)
    span = float(ta[-1] - ta[0]) if len(ta) else 0.0
    if span > 4 * 3600:
        return ta / 3600.0, "time [h]"
    if span > 600:
        return ta / 60.0, "time [min]"
    return ta, "time [s]"


def _unwrap_deg(x: Sequence[float]) -> np.ndarray:
    a = np.asarray(x, dtype=float)
    good = ~np.isnan(a)
    out = np.full_like(a, np.nan)
    if good.any():
        out[good] = np.degrees(np.unwrap(np.radians(a[good])))
        # bring the first value into 0..360 so the axis reads like a compass
        out -= 360.0 * math.floor(out[good][0] / 360.0)
    return out


def _break_wraps(x: np.ndarray) -> np.ndarray:
    """A heading series 0..360 with NaN where it wraps, so lines do not cross the plot."""
    y = x.copy()
    jumps = np.where(np.abs(np.diff(y)) > 180.0)[0]
    y[jumps + 1] = np.nan
    return y


def _near(ref: np.ndarray, x: np.ndarray) -> np.ndarray:
    """A heading series moved by whole turns to the branch of ``ref`` (an unwrapped heading), sample by
    sample: a heading to steer of 000 next to a heading of 359 is drawn at 360, beside it."""
    return ref + (x - ref + 180.0) % 360.0 - 180.0


def plot_yaw(cols: dict[str, list[Any]], path: Path, title: str = "") -> None:
    """Heading with the heading to steer and the setpoint, unwrapped (no jump at 000/360; ticks read as a
    compass, mod 360) on an axis that fits them, and below it the heading error against the setpoint (what
    the off-heading alarm watches) on its own scale, so that a 10 deg error shows whatever the course."""
    from matplotlib.ticker import FuncFormatter, MaxNLocator

    x, xl = _time_axis(cols["t"])
    fig, (ax, ax_e) = _figure(
        (9, 4.8), nrows=2, ncols=1, sharex=True, gridspec_kw={"height_ratios": [2.2, 1]}
    )
    w = _columns(fig)
    hd = _unwrap_deg(cols["heading_deg"])
    hts = np.asarray(cols["heading_to_steer_deg"], dtype=float)
    sp = np.asarray(cols["setpoint_deg"], dtype=float)
    ref = _fill_gaps(hd)
    hts_u, sp_u = _near(ref, hts), _near(ref, sp)
    ax.plot(*_thin(x, hd, w), lw=1.0, label="heading (gyro, true)")
    if not np.all(np.isnan(sp)):
        ax.plot(*_thin(x, sp_u, w), lw=0.8, ls=":", color="tab:green", label="setpoint (reference model)")
    ax.plot(*_thin(x, hts_u, w), lw=1.0, ls="--", color="tab:red", label="heading to steer")
    allv = np.concatenate([v[~np.isnan(v)] for v in (hd, hts_u, sp_u)])
    if len(allv):
        lo, hi = float(allv.min()), float(allv.max())
        # at least +-10 deg around the middle: a 10 deg error shows
        mid, half = (lo + hi) / 2.0, max((hi - lo) / 2.0 * 1.08, 10.0)
        ax.set_ylim(mid - half, mid + half)
    ax.yaxis.set_major_locator(MaxNLocator(nbins=8, steps=[1, 2, 5, 10], integer=True))
    ax.yaxis.set_major_formatter(FuncFormatter(lambda v, _pos: f"{v % 360:.0f}"))
    ax.set_ylabel("heading [deg true]")
    ax.grid(alpha=0.3)
    ax.legend(loc="best", fontsize=8)
    ax.set_title(title or "Yaw angle and heading to steer (cf. the paper's Figure 7)", fontsize=10)
    target = sp if not np.all(np.isnan(sp)) else hts
    err = (hd - target + 180.0) % 360.0 - 180.0
    ax_e.plot(*_thin(x, err, w), lw=0.8, color="tab:purple")
    ax_e.axhline(0.0, color="grey", lw=0.6)
    if not np.all(np.isnan(err)):
        m = max(float(np.nanmax(np.abs(err))) * 1.1, 2.0)
        ax_e.set_ylim(-m, m)
    which = "setpoint" if target is sp else "heading to steer"
    ax_e.set_ylabel(f"heading - {which}\n[deg]", fontsize=8)
    ax_e.set_xlabel(xl)
    ax_e.grid(alpha=0.3)
    _save(fig, path, "yaw")


def _fill_gaps(a: np.ndarray) -> np.ndarray:
    """NaN gaps filled with the last valid value before them (the first valid one at the start)."""
    out = a.copy()
    good = ~np.isnan(out)
    if not good.any():
        return out
    idx = np.where(good, np.arange(len(out)), 0)
    np.maximum.accumulate(idx, out=idx)
    out = out[idx]
    first = int(np.argmax(good))
    out[:first] = out[first]
    return out


def plot_rudder(cols: dict[str, list[Any]], path: Path, limit_deg: float | None, title: str = "") -> None:
    x, xl = _time_axis(cols["t"])
    fig, ax = _figure((9, 3.6))
    w = _columns(fig)
    ax.plot(
        *_thin(x, np.asarray(cols["rudder_order_deg"], dtype=float), w),
        lw=0.6,
        color="tab:orange",
        alpha=0.8,
        label="rudder order",
    )
    ax.plot(
        *_thin(x, np.asarray(cols["rudder_angle_deg"], dtype=float), w),
        lw=0.8,
        color="tab:blue",
        label="rudder angle",
    )
    if limit_deg:
        for s in (1, -1):
            ax.axhline(
                s * limit_deg, color="tab:red", ls="--", lw=0.8, label="rudder limit" if s == 1 else None
            )
        ax.set_ylim(-1.25 * limit_deg, 1.25 * limit_deg)
    ax.set_ylabel("rudder [deg, + = starboard]")
    ax.set_xlabel(xl)
    ax.grid(alpha=0.3)
    ax.legend(loc="upper right", fontsize=8)
    ax.set_title(title or "Rudder angle and its limits (cf. the paper's Figure 8)", fontsize=10)
    _save(fig, path, "rudder")


def plot_controller(cols: dict[str, list[Any]], path: Path, title: str = "") -> None:
    x, xl = _time_axis(cols["t"])
    c = np.asarray(cols["controller"], dtype=float)
    c[c < 1] = np.nan  # controllers are numbered 1..n as in the paper (stand.metrics.CONTROLLER_BASE)
    base = 0
    fig, ax = _figure((9, 2.8))
    ax.step(*_steps(x, c + base), where="post", lw=1.2)
    top = int(np.nanmax(c, initial=4)) if not np.all(np.isnan(c)) else 4
    ax.set_yticks(range(1, max(top, 4) + 1))
    ax.set_ylim(0.5, max(top, 4) + 0.5)
    ax.set_ylabel("active controller")
    ax.set_xlabel(xl)
    ax.grid(alpha=0.3)
    ax.set_title(title or "Switching between the controllers (cf. the paper's Figure 9)", fontsize=10)
    _save(fig, path, "controller")


def plot_speed(cols: dict[str, list[Any]], path: Path, u_nom: float | None, title: str = "") -> None:
    x, xl = _time_axis(cols["t"])
    fig, ax = _figure((9, 3.0))
    stw = np.asarray(cols["stw_m_s"], dtype=float)
    ax.plot(*_thin(x, stw, _columns(fig)), lw=1.0, label="speed through water")
    so = np.asarray(cols["speed_order_m_s"], dtype=float)
    if not np.all(np.isnan(so)):
        ax.step(*_steps(x, so), where="post", lw=0.8, ls="--", color="tab:red", label="speed order")
    if u_nom:
        for f in (0.5, 0.8, 1.2):
            ax.axhline(f * u_nom, color="grey", lw=0.6, ls=":")
            ax.text(x[0] if len(x) else 0, f * u_nom, f" {f:g} U_nom", fontsize=7, va="bottom", color="grey")
    ax.set_ylabel("speed [m/s]")
    ax.set_xlabel(xl)
    ax.grid(alpha=0.3)
    ax.legend(loc="best", fontsize=8)
    ax.set_title(title or "Speed and the switching bands", fontsize=10)
    _save(fig, path, "speed")


#: which 0.25 deg cells of the globe hold any land in global-land-mask's 1 km raster (1 bit a cell, rows
#: from 90 N, columns from 180 W): a chart over open sea skips the raster, whose load (about 1 GB
#: decompressed) is most of a short run's plotting time. Made by `python -m stand.plots --land-index`.
LAND_INDEX = Path(__file__).with_name("land_index.npz")
LAND_CELL_DEG = 0.25


def build_land_index(path: Path = LAND_INDEX) -> None:
    """Write the land index from global-land-mask's raster (21600 x 43200, 1/120 deg)."""
    from global_land_mask import globe

    ocean = globe._mask  # True at sea; rows from 90 N down, columns from 180 W east (its _lat, _lon)
    k = int(round(LAND_CELL_DEG * 120))
    rows, cols = ocean.shape[0] // k, ocean.shape[1] // k
    cells = ~ocean.reshape(rows, k, cols, k).all(axis=(1, 3))
    np.savez_compressed(path, bits=np.packbits(cells), shape=np.asarray(cells.shape))


def land_near(lat0: float, lat1: float, lon0: float, lon1: float) -> bool:
    """True if any land may lie in the box (the index's cells that touch it; True without the index)."""
    try:
        with np.load(LAND_INDEX) as f:
            rows, cols = (int(x) for x in f["shape"])
            cells = np.unpackbits(f["bits"])[: rows * cols].reshape(rows, cols)
    except (OSError, KeyError, ValueError):
        return True
    c = LAND_CELL_DEG

    def clip(x: float, hi: int) -> int:
        return max(0, min(hi - 1, int(math.floor(x))))

    i0, i1 = clip((90.0 - max(lat0, lat1)) / c, rows), clip((90.0 - min(lat0, lat1)) / c, rows)
    j0, j1 = clip((min(lon0, lon1) + 180.0) / c, cols), clip((max(lon0, lon1) + 180.0) / c, cols)
    return bool(cells[i0:i1 + 1, j0:j1 + 1].any())


def _coastline(ax: Any, lat0: float, lat1: float, lon0: float, lon1: float) -> bool:
    """The land and its coastline in the box; False (nothing drawn, the raster not loaded) over open sea."""
    if not land_near(lat0, lat1, lon0, lon1):
        return False
    from global_land_mask import globe

    n = 500
    lats = np.linspace(lat0, lat1, n)
    lons = np.linspace(lon0, lon1, int(n * max((lon1 - lon0) / max(lat1 - lat0, 1e-6), 0.2)))
    glon, glat = np.meshgrid(lons, lats)
    land = globe.is_land(glat, glon).astype(float)
    ax.contourf(lons, lats, land, levels=[0.5, 1.5], colors=["#d9cfb8"], zorder=0)
    ax.contour(lons, lats, land, levels=[0.5], colors=["#8a7f66"], linewidths=0.5, zorder=1)
    return True


def _local_km(lat: np.ndarray, lon: np.ndarray, lat0: float, lon0: float) -> tuple[np.ndarray, np.ndarray]:
    """(east, north) in km of a point from (lat0, lon0), on the local tangent plane (a sketch's axes)."""
    k = 6371.0088 * math.pi / 180.0
    return (lon - lon0) * k * math.cos(math.radians(lat0)), (lat - lat0) * k


def _label_ports(
    ax: Any, ports: list[tuple[str, float, float]], tx: np.ndarray, ty: np.ndarray, span: float
) -> None:
    """Each port's name beside its marker, on the side farthest from the track (never across it)."""
    good = ~(np.isnan(tx) | np.isnan(ty))
    tx, ty = tx[good], ty[good]
    d = 0.05 * span
    for name, x, y in ports:
        best, where = -1.0, (1.0, 1.0)
        for ang in range(0, 360, 45):
            ux, uy = math.cos(math.radians(ang)), math.sin(math.radians(ang))
            # the label's reach: from beside the marker out to a label's length in that direction
            cx = x + ux * d + (0.5 * span * 0.12 if ux >= 0 else -0.5 * span * 0.12)
            cy = y + uy * d
            clear = float(np.min(np.hypot(tx - cx, ty - cy))) if len(tx) else math.inf
            if clear > best:
                best, where = clear, (ux, uy)
        ux, uy = where
        ax.annotate(
            name,
            (x, y),
            xytext=(x + ux * d, y + uy * d),
            textcoords="data",
            fontsize=9,
            ha="left" if ux > 0.3 else "right" if ux < -0.3 else "center",
            va="bottom" if uy > 0.3 else "top" if uy < -0.3 else "center",
            zorder=6,
        )


def plot_track(
    cols: dict[str, list[Any]],
    path: Path,
    waypoints: Sequence[Any] = (),
    title: str = "",
    chart: bool = True,
) -> None:
    """The track on a chart (latitude/longitude, the coastline), or, with ``chart=False`` (a shortened
    route, whose waypoints lie nowhere near the real ports), as a sketch in km east and north of the
    departure with the ports where the shortened route has them and no coastline."""
    lat = np.asarray(cols["lat"], dtype=float)
    lon = np.asarray(cols["lon"], dtype=float)
    wlat = np.asarray([w.lat for w in waypoints], dtype=float)
    wlon = np.asarray([w.lon for w in waypoints], dtype=float)
    if not chart:
        lat0 = float(wlat[0]) if len(wlat) else float(np.nanmin(lat))
        lon0 = float(wlon[0]) if len(wlon) else float(np.nanmin(lon))
        tx, ty = _local_km(lat, lon, lat0, lon0)
        wx, wy = _local_km(wlat, wlon, lat0, lon0)
    else:
        tx, ty, wx, wy = lon, lat, wlon, wlat
    pts_x = list(wx) + [v for v in tx if v == v]
    pts_y = list(wy) + [v for v in ty if v == v]
    fig, ax = _figure((7, 7))
    span = 1.0
    if pts_x:
        y0, y1 = min(pts_y), max(pts_y)
        x0, x1 = min(pts_x), max(pts_x)
        span = max(y1 - y0, x1 - x0, 0.02)
        pad = span * 0.12
        y0, y1, x0, x1 = y0 - pad, y1 + pad, x0 - pad, x1 + pad
        if chart:
            _coastline(ax, y0, y1, x0, x1)
            ax.set_aspect(1.0 / math.cos(math.radians((y0 + y1) / 2)))
        else:
            ax.set_aspect(1.0)
        ax.set_xlim(x0, x1)
        ax.set_ylim(y0, y1)
    if len(waypoints):
        ax.plot(wx, wy, ls=":", lw=0.8, color="grey", marker=".", ms=4, label="planned route")
        ports = [
            (w.name, float(x), float(y))
            for w, x, y in zip(waypoints, wx, wy, strict=True)
            if getattr(w, "port", False)
        ]
        for _, x, y in ports:
            ax.plot(x, y, "s", color="tab:red", ms=6, zorder=5)
        _label_ports(ax, ports, tx, ty, span)
    ax.plot(tx, ty, lw=1.2, color="tab:blue", label="track (GNSS)", zorder=4)
    if chart:
        ax.set_xlabel("longitude [deg E]")
        ax.set_ylabel("latitude [deg N]")
    else:
        ax.set_xlabel("east of the departure [km]")
        ax.set_ylabel("north of the departure [km]")
    ax.grid(alpha=0.3)
    ax.legend(loc="best", fontsize=8)
    default = (
        "The crossing (cf. the paper's Figure 10)"
        if chart
        else "The shortened route: a sketch, not a chart (no coastline; ports where the route has them)"
    )
    ax.set_title(title or default, fontsize=10 if chart else 9)
    _save(fig, path, "track")


def plot_all(
    cols: dict[str, list[Any]],
    folder: Path,
    *,
    waypoints: Sequence[Any] = (),
    rudder_limit_deg: float | None = None,
    u_nom: float | None = None,
    chart: bool = True,
) -> list[Path]:
    folder.mkdir(parents=True, exist_ok=True)
    if not cols["t"]:
        return []
    out = []
    for name in PLOTS:
        p = folder / f"{name}.png"
        if name == "yaw":
            plot_yaw(cols, p)
        elif name == "rudder":
            plot_rudder(cols, p, rudder_limit_deg)
        elif name == "controller":
            plot_controller(cols, p)
        elif name == "speed":
            plot_speed(cols, p, u_nom)
        elif name == "track":
            if all(v != v for v in cols["lat"]):
                continue
            plot_track(cols, p, waypoints, chart=chart)
        out.append(p)
    return out


if __name__ == "__main__":  # python -m stand.plots --land-index: make stand/land_index.npz again
    import sys

    if sys.argv[1:] != ["--land-index"]:
        raise SystemExit("usage: python -m stand.plots --land-index")
    build_land_index()
    print(LAND_INDEX)
