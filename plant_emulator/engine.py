"""Engine and propulsion: shaft speed orders, and speed orders mapped to rpm through the model's own table.

The shaft dynamics are the model's (MSS ``container.m``): with n and n_c in revolutions per second,
dn/dt = (n_c - n)/T_m, T_m = 5.65/n s for n > 0.3 rps (18 rpm), else 18.83 s; the order is limited to
160 rpm. The container kernel integrates them with the hull (RK4); this module holds the order side.

A speed order (m/s) becomes an rpm order through a steady-state table that each ship computes from its own
model (``SpeedTable.from_model``): for each rpm on a grid, the steady straight-line speed in calm water.
That is the engine telegraph: in a seaway (added resistance of wind, waves and steering) the ship makes less
than the order.

A speed-through-water order (`Engine.set_stw_order`) is the other engine control: a speed governor (as a
ship's speed pilot does from its log) sets the rpm order each plant step to the table's rpm of the order plus
a PI correction on the speed through water, so the ship holds that speed in a seaway. Gains for the slow
surge dynamics (speed time constant of minutes): `STW_KP` rpm per m/s, integral time `STW_TI`; the rpm order
stays within the engine's range and the integral stops winding up at its limits. A telegraph or rpm order
ends it.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from .steering_gear import check_finite

N_MAX_RPM = 160.0
N_MIN_RPM = 1.0  #: the governor's lowest order (ahead only)
STW_KP = 20.0  #: rpm per m/s of speed-through-water error
STW_TI = 60.0  #: s, integral time of the speed governor


def shaft_time_constant(n_rps: float) -> float:
    """MSS engine time constant (s) at shaft speed n (rps)."""
    return 5.65 / n_rps if n_rps > 0.3 else 18.83


class SpeedTable:
    """Steady straight-line speed against shaft speed, monotone, with its inverse."""

    def __init__(self, rpm: np.ndarray, speed: np.ndarray) -> None:
        rpm = np.asarray(rpm, dtype=float)
        speed = np.asarray(speed, dtype=float)
        if rpm.shape != speed.shape or rpm.size < 2:
            raise ValueError("speed table needs matching rpm and speed arrays of at least 2 points")
        if np.any(np.diff(rpm) <= 0) or np.any(np.diff(speed) <= 0):
            raise ValueError("speed table must be strictly increasing in rpm and in speed")
        self.rpm_points = rpm
        self.speed_points = speed

    @classmethod
    def from_model(cls, steady_speed: Callable[[float], float], rpms: np.ndarray) -> SpeedTable:
        rpms = np.asarray(rpms, dtype=float)
        return cls(rpms, np.array([steady_speed(float(n)) for n in rpms]))

    @property
    def speed_range(self) -> tuple[float, float]:
        return float(self.speed_points[0]), float(self.speed_points[-1])

    def speed(self, rpm: float) -> float:
        return float(np.interp(rpm, self.rpm_points, self.speed_points))

    def rpm(self, speed: float) -> float:
        lo, hi = self.speed_range
        if not lo <= speed <= hi:
            raise ValueError(f"speed_order {speed!r} m/s outside the ship's range {lo:.2f}..{hi:.2f} m/s")
        return float(np.interp(speed, self.speed_points, self.rpm_points))


class Engine:
    """The engine telegraph: holds the shaft speed order (rpm), set directly or from a speed order."""

    def __init__(self, table: SpeedTable, rpm_order: float, n_max: float = N_MAX_RPM) -> None:
        self.table = table
        self.n_max = n_max
        self.rpm_order = 0.0
        self._stw_ff = 0.0
        self._stw_i = 0.0
        self.set_rpm_order(rpm_order)

    def check_rpm_order(self, rpm_order: float) -> float:
        """The order as a float; ValueError naming `rpm_order` if NaN, infinite or outside (0, n_max]."""
        rpm = check_finite("rpm_order", rpm_order)
        if not 0.0 < rpm <= self.n_max:
            raise ValueError(f"rpm_order {rpm!r} outside (0, {self.n_max:g}] rpm (ahead only)")
        return rpm

    def rpm_for_speed_order(self, speed_order: float) -> float:
        """The rpm of a speed order through the table; ValueError naming `speed_order` if not possible."""
        rpm = self.table.rpm(check_finite("speed_order", speed_order))
        if rpm > self.n_max:
            raise ValueError(f"speed_order {speed_order!r} m/s needs {rpm:.1f} rpm, above {self.n_max:g}")
        return rpm

    def set_rpm_order(self, rpm_order: float) -> None:
        self.rpm_order = self.check_rpm_order(rpm_order)
        self.stw_order = None

    def set_speed_order(self, speed_order: float) -> None:
        self.set_rpm_order(self.rpm_for_speed_order(speed_order))

    # ---- the speed governor: speed-through-water order ------------------------------------------------
    stw_order: float | None = None  #: m/s while the governor holds a speed through water, else None

    def set_stw_order(self, stw_order: float) -> None:
        """Hold `stw_order` m/s through the water from now on (ValueError as `rpm_for_speed_order`)."""
        rpm = self.rpm_for_speed_order(stw_order)
        self.stw_order = float(stw_order)
        self._stw_ff = rpm
        self._stw_i = 0.0
        self.rpm_order = rpm

    def govern(self, stw: float, h: float) -> None:
        """One plant step of the governor at the speed through water `stw` (no-op without an order)."""
        if self.stw_order is None or stw != stw:
            return
        e = self.stw_order - stw
        i = self._stw_i + STW_KP * e * h / STW_TI
        rpm = self._stw_ff + STW_KP * e + i
        if rpm > self.n_max:
            rpm = self.n_max
            i = min(i, self._stw_i)  # no wind-up at the limit
        elif rpm < N_MIN_RPM:
            rpm = N_MIN_RPM
            i = max(i, self._stw_i)
        self._stw_i = i
        self.rpm_order = rpm
