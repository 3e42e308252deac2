"""Standard manoeuvres on the plant alone (open loop), as IMO MSC.137(76) defines them.

* Turning circle: steady approach with zero yaw rate, then the rudder order (35 deg, or the largest angle the
  steering gear allows: the gear's limiter applies) is held. Advance = distance along the original course
  from the rudder order until the heading has changed 90 deg; transfer = transverse distance at 90 deg;
  tactical diameter = transverse distance at 180 deg; steady radius = U/|r| once the turn has settled
  (after 540 deg); speed loss from the approach speed. Criteria: advance <= 4.5 L, tactical diameter <= 5 L.
* Zig-zag a/a: rudder a to starboard (1st execute); at a heading change of a, rudder a to port (2nd
  execute); at a to port of the original course, rudder a to starboard again (3rd execute). Overshoots
  are the extra heading change after the 2nd and the 3rd execute. Criteria (L/V in s, V the approach speed):
  10/10 first overshoot 10 deg (L/V < 10), 5 + (L/V)/2 (10 <= L/V < 30), 20 deg (L/V >= 30); second overshoot
  25, 17.5 + 0.75 L/V, 40 deg; 20/20 first overshoot 25 deg. With a 10/10 zig-zag the initial turning
  ability is also checked: distance travelled until the heading has changed 10 deg <= 2.5 L.

The ship starts in steady straight running at the approach rpm, heading North (x north, y east).
"""

from __future__ import annotations

import math
from typing import Any

from .container import ContainerShip
from .nomoto import NomotoShip
from .steering_gear import check_finite

Ship = ContainerShip | NomotoShip


def make_ship(model: str, rpm: float, steering: str) -> Ship:
    rpm = check_finite("rpm", rpm)
    if not 0 < rpm <= 160:
        raise ValueError(f"rpm {rpm!r} outside (0, 160]")
    if model == "container":
        return ContainerShip(rpm=rpm, gear=steering)
    if model == "paper":
        return NomotoShip(rpm=rpm, gear=steering)
    raise ValueError(f"unknown model {model!r} (container, paper)")


def _check_h(h: float) -> float:
    h = check_finite("h", h)
    if h <= 0:
        raise ValueError(f"h must be > 0, got {h!r}")
    return h


def zigzag_limits(angle_deg: float, length: float, speed: float) -> tuple[float | None, float | None]:
    """IMO MSC.137(76) overshoot limits (deg) for an a/a zig-zag; None where the resolution sets none."""
    lv = length / speed
    if round(angle_deg, 6) == 10.0:
        if lv < 10:
            return 10.0, 25.0
        if lv < 30:
            return 5.0 + 0.5 * lv, 17.5 + 0.75 * lv
        return 20.0, 40.0
    if round(angle_deg, 6) == 20.0:
        return 25.0, None
    return None, None


def zigzag(
    angle_deg: float = 10.0,
    rpm: float = 70.0,
    steering: str = "mss",
    model: str = "container",
    heading_change_deg: float | None = None,
    h: float = 0.1,
    max_time: float = 3600.0,
) -> dict[str, Any]:
    h = _check_h(h)
    angle_deg = check_finite("angle", angle_deg)
    if not 0 < angle_deg <= 35:
        raise ValueError(f"angle {angle_deg!r} deg outside (0, 35]")
    change_deg = (
        angle_deg if heading_change_deg is None else check_finite("heading change", heading_change_deg)
    )
    if not 0 < change_deg <= 90:
        raise ValueError(f"heading change {change_deg!r} deg outside (0, 90]")
    ship = make_ship(model, rpm, steering)
    gear_max = math.degrees(ship.gear.profile.max_angle)
    if angle_deg > gear_max + 1e-9:
        raise ValueError(
            f"angle {angle_deg:g} deg exceeds the {ship.gear.profile.name} steering gear's "
            f"limit of {gear_max:g} deg"
        )
    a = math.radians(angle_deg)
    chg = math.radians(change_deg)
    v0 = ship.speed
    psi0 = float(ship.state[5])
    order = a
    execute = 1
    t = 0.0
    dist = 0.0
    t_exec2 = t_exec3 = None
    dist_10 = None
    max_dev = -math.inf
    min_dev = math.inf
    over1 = over2 = None
    prev = 0.0
    while t < max_time:
        ship.step(h, order)
        t += h
        dist += ship.speed * h
        dev = float(ship.state[5]) - psi0
        if dist_10 is None and dev >= math.radians(10.0):
            dist_10 = dist
        if execute == 1 and dev >= chg:
            execute, order, t_exec2 = 2, -a, t
        elif execute == 2:
            max_dev = max(max_dev, dev)
            if dev <= -chg:
                execute, order, t_exec3 = 3, a, t
                over1 = math.degrees(max_dev - chg)
        elif execute == 3:
            min_dev = min(min_dev, dev)
            if dev > prev:  # heading has turned back: the second overshoot is complete
                over2 = math.degrees(-min_dev - chg)
                break
        prev = dev
    if over1 is None or over2 is None:
        raise ValueError(f"zig-zag did not complete within {max_time:g} s")
    lim1, lim2 = zigzag_limits(angle_deg, ship.length, v0)
    checks = [over1 <= lim1] if lim1 is not None else []
    if lim2 is not None:
        checks.append(over2 <= lim2)
    initial_L = None if dist_10 is None else dist_10 / ship.length
    if round(angle_deg, 6) == 10.0 and initial_L is not None:
        checks.append(initial_L <= 2.5)
    return {
        "maneuver": "zigzag",
        "model": model,
        "steering": ship.gear.profile.name,
        "angle_deg": angle_deg,
        "heading_change_deg": change_deg,
        "rpm": float(rpm),
        "approach_speed": v0,
        "L": ship.length,
        "L_over_V": ship.length / v0,
        "overshoot1_deg": over1,
        "overshoot2_deg": over2,
        "imo_limit1_deg": lim1,
        "imo_limit2_deg": lim2,
        "time_to_second_execute_s": t_exec2,
        "time_to_third_execute_s": t_exec3,
        "initial_turning_L": initial_L,
        "imo_initial_turning_limit_L": 2.5 if round(angle_deg, 6) == 10.0 else None,
        "pass": bool(checks) and all(checks),
    }


def turning_circle(
    rudder_deg: float = 35.0,
    rpm: float = 80.0,
    steering: str = "mss",
    model: str = "container",
    h: float = 0.1,
    max_time: float = 7200.0,
) -> dict[str, Any]:
    """Turning circle; negative rudder turns to port. Distances are positive for either side."""
    h = _check_h(h)
    rudder_deg = check_finite("rudder", rudder_deg)
    if not 0 < abs(rudder_deg) <= 35:
        raise ValueError(f"rudder {rudder_deg!r} deg outside 0 < |rudder| <= 35")
    ship = make_ship(model, rpm, steering)
    side = 1.0 if rudder_deg > 0 else -1.0
    v0 = ship.speed
    s = ship.state
    psi0, x0, y0 = float(s[5]), float(s[3]), float(s[4])
    c0, s0 = math.cos(psi0), math.sin(psi0)
    t = 0.0
    advance = transfer = tactical = None
    t90 = t180 = None
    order = math.radians(rudder_deg)
    while t < max_time:
        ship.step(h, order)
        t += h
        dev = side * (float(s[5]) - psi0)
        dx, dy = float(s[3]) - x0, float(s[4]) - y0
        along = dx * c0 + dy * s0
        across = side * (-dx * s0 + dy * c0)
        if advance is None and dev >= math.pi / 2:
            advance, transfer, t90 = along, across, t
        if tactical is None and dev >= math.pi:
            tactical, t180 = across, t
        if dev >= 3 * math.pi:
            break
    if advance is None or tactical is None or dev < 3 * math.pi:
        raise ValueError(f"turn did not reach 540 deg of heading change within {max_time:g} s")
    r = abs(float(s[2]))
    final_speed = ship.speed
    L = ship.length
    applied = math.degrees(ship.gear.angle)
    return {
        "maneuver": "turn",
        "model": model,
        "steering": ship.gear.profile.name,
        "rudder_order_deg": rudder_deg,
        "rudder_applied_deg": applied,
        "rpm": float(rpm),
        "approach_speed": v0,
        "L": L,
        "advance_m": advance,
        "transfer_m": transfer,
        "tactical_diameter_m": tactical,
        "advance_L": advance / L,
        "transfer_L": (transfer or 0.0) / L,
        "tactical_diameter_L": tactical / L,
        "time_to_90_s": t90,
        "time_to_180_s": t180,
        "steady_radius_m": final_speed / r,
        "steady_radius_L": final_speed / r / L,
        "steady_yaw_rate_deg_s": math.degrees(r),
        "final_speed": final_speed,
        "speed_loss_pct": 100.0 * (1.0 - final_speed / v0),
        "imo_advance_limit_L": 4.5,
        "imo_tactical_diameter_limit_L": 5.0,
        "pass": advance / L <= 4.5 and tactical / L <= 5.0,
    }
