"""PNG plots of a run, like the paper's Figures 7-10 (matplotlib, Agg backend, no display needed).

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

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

PLOTS = ("yaw", "rudder", "controller", "speed", "track")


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


def plot_yaw(cols: dict[str, list[Any]], path: Path, title: str = "") -> None:
    x, xl = _time_axis(cols["t"])
    fig, ax = plt.subplots(figsize=(9, 3.6), dpi=110)
    hd = np.asarray(cols["heading_deg"], dtype=float)
    hts = np.asarray(cols["heading_to_steer_deg"], dtype=float)
    sp = np.asarray(cols["setpoint_deg"], dtype=float)
    ax.plot(x, _break_wraps(hd), lw=1.0, label="heading (gyro, true)")
    if not np.all(np.isnan(sp)):
        ax.plot(x, _break_wraps(sp), lw=0.8, ls=":", color="tab:green", label="setpoint (reference model)")
    ax.plot(x, _break_wraps(hts), lw=1.0, ls="--", color="tab:red", label="heading to steer")
    ax.set_ylim(0, 360)
    ax.set_yticks(range(0, 361, 45))
    ax.set_ylabel("heading [deg true]")
    ax.set_xlabel(xl)
    ax.grid(alpha=0.3)
    ax.legend(loc="best", fontsize=8)
    ax.set_title(title or "Yaw angle and heading to steer (cf. the paper's Figure 7)", fontsize=10)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def plot_rudder(cols: dict[str, list[Any]], path: Path, limit_deg: float | None, title: str = "") -> None:
    x, xl = _time_axis(cols["t"])
    fig, ax = plt.subplots(figsize=(9, 3.6), dpi=110)
    ax.plot(
        x,
        np.asarray(cols["rudder_order_deg"], dtype=float),
        lw=0.6,
        color="tab:orange",
        alpha=0.8,
        label="rudder order",
    )
    ax.plot(
        x, np.asarray(cols["rudder_angle_deg"], dtype=float), lw=0.8, color="tab:blue", label="rudder angle"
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
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def plot_controller(cols: dict[str, list[Any]], path: Path, title: str = "") -> None:
    x, xl = _time_axis(cols["t"])
    c = np.asarray(cols["controller"], dtype=float)
    c[c < 1] = np.nan  # controllers are numbered 1..n as in the paper (stand.metrics.CONTROLLER_BASE)
    base = 0
    fig, ax = plt.subplots(figsize=(9, 2.8), dpi=110)
    ax.step(x, c + base, where="post", lw=1.2)
    top = int(np.nanmax(c, initial=4)) if not np.all(np.isnan(c)) else 4
    ax.set_yticks(range(1, max(top, 4) + 1))
    ax.set_ylim(0.5, max(top, 4) + 0.5)
    ax.set_ylabel("active controller")
    ax.set_xlabel(xl)
    ax.grid(alpha=0.3)
    ax.set_title(title or "Switching between the controllers (cf. the paper's Figure 9)", fontsize=10)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def plot_speed(cols: dict[str, list[Any]], path: Path, u_nom: float | None, title: str = "") -> None:
    x, xl = _time_axis(cols["t"])
    fig, ax = plt.subplots(figsize=(9, 3.0), dpi=110)
    ax.plot(x, np.asarray(cols["stw_m_s"], dtype=float), lw=1.0, label="speed through water")
    so = np.asarray(cols["speed_order_m_s"], dtype=float)
    if not np.all(np.isnan(so)):
        ax.step(x, so, where="post", lw=0.8, ls="--", color="tab:red", label="speed order")
    if u_nom:
        for f in (0.5, 0.8, 1.2):
            ax.axhline(f * u_nom, color="grey", lw=0.6, ls=":")
            ax.text(x[0] if len(x) else 0, f * u_nom, f" {f:g} U_nom", fontsize=7, va="bottom", color="grey")
    ax.set_ylabel("speed [m/s]")
    ax.set_xlabel(xl)
    ax.grid(alpha=0.3)
    ax.legend(loc="best", fontsize=8)
    ax.set_title(title or "Speed and the switching bands", fontsize=10)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def _coastline(ax: Any, lat0: float, lat1: float, lon0: float, lon1: float) -> bool:
    from global_land_mask import globe

    n = 500
    lats = np.linspace(lat0, lat1, n)
    lons = np.linspace(lon0, lon1, int(n * max((lon1 - lon0) / max(lat1 - lat0, 1e-6), 0.2)))
    glon, glat = np.meshgrid(lons, lats)
    land = globe.is_land(glat, glon).astype(float)
    ax.contourf(lons, lats, land, levels=[0.5, 1.5], colors=["#d9cfb8"], zorder=0)
    ax.contour(lons, lats, land, levels=[0.5], colors=["#8a7f66"], linewidths=0.5, zorder=1)
    return True


def plot_track(
    cols: dict[str, list[Any]], path: Path, waypoints: Sequence[Any] = (), title: str = ""
) -> None:
    lat = np.asarray(cols["lat"], dtype=float)
    lon = np.asarray(cols["lon"], dtype=float)
    pts_lat = [w.lat for w in waypoints] + [v for v in lat if v == v]
    pts_lon = [w.lon for w in waypoints] + [v for v in lon if v == v]
    fig, ax = plt.subplots(figsize=(7, 7), dpi=110)
    if pts_lat:
        la0, la1 = min(pts_lat), max(pts_lat)
        lo0, lo1 = min(pts_lon), max(pts_lon)
        pad = max(la1 - la0, lo1 - lo0, 0.02) * 0.12
        la0, la1, lo0, lo1 = la0 - pad, la1 + pad, lo0 - pad, lo1 + pad
        _coastline(ax, la0, la1, lo0, lo1)
        ax.set_xlim(lo0, lo1)
        ax.set_ylim(la0, la1)
        ax.set_aspect(1.0 / math.cos(math.radians((la0 + la1) / 2)))
    if waypoints:
        ax.plot(
            [w.lon for w in waypoints],
            [w.lat for w in waypoints],
            ls=":",
            lw=0.8,
            color="grey",
            marker=".",
            ms=4,
            label="planned route",
        )
        for w in waypoints:
            if getattr(w, "port", False):
                ax.plot(w.lon, w.lat, "s", color="tab:red", ms=6, zorder=5)
                ax.annotate(w.name, (w.lon, w.lat), xytext=(5, 5), textcoords="offset points", fontsize=9)
    ax.plot(lon, lat, lw=1.2, color="tab:blue", label="track (GNSS)", zorder=4)
    ax.set_xlabel("longitude [deg E]")
    ax.set_ylabel("latitude [deg N]")
    ax.grid(alpha=0.3)
    ax.legend(loc="best", fontsize=8)
    ax.set_title(title or "The crossing (cf. the paper's Figure 10)", fontsize=10)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def plot_all(
    cols: dict[str, list[Any]],
    folder: Path,
    *,
    waypoints: Sequence[Any] = (),
    rudder_limit_deg: float | None = None,
    u_nom: float | None = None,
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
            plot_track(cols, p, waypoints)
        out.append(p)
    return out
