"""Heading arithmetic in wire units (0.0001 rad, one turn = HEADING_FULL) and fine units (wire << FINE_SHIFT).

No modulo: values are kept in range by one conditional add or subtract (inputs are at most one turn out).
The seam: a turn is 62831.85 wire units but HEADING_FULL is 62832, so a difference across North is off by
at most 0.15 wire units (1.5e-5 rad); documented in docs/firmware.md.
"""

from __future__ import annotations

from .fixed import mul_shift32, rshift_round
from .io import FINE_SHIFT, FULL_FINE, HALF_FINE, HEADING_FULL

# sin over a quarter turn in 64 steps, Q14 (round(16384 sin(i pi / 128)), i = 0..64); C: ap_core.c AP_SIN_Q14
SIN_Q14 = (
    0, 402, 804, 1205, 1606, 2006, 2404, 2801, 3196, 3590, 3981, 4370, 4756, 5139, 5520, 5897,
    6270, 6639, 7005, 7366, 7723, 8076, 8423, 8765, 9102, 9434, 9760, 10080, 10394, 10702, 11003, 11297,
    11585, 11866, 12140, 12406, 12665, 12916, 13160, 13395, 13623, 13842, 14053, 14256, 14449, 14635, 14811,
    14978, 15137, 15286, 15426, 15557, 15679, 15791, 15893, 15986, 16069, 16143, 16207, 16261, 16305, 16340,
    16364, 16379, 16384,
)
PHASE_M = 68356  # wire heading -> phase (2**16 per turn): h * 68356 / 2**16 (65535 at 62831)
PHASE_S = 16


def norm_wire(h: int) -> int:
    """Heading in wire units, at most one turn out of range, into 0..HEADING_FULL-1."""
    if h >= HEADING_FULL:
        return h - HEADING_FULL
    if h < 0:
        return h + HEADING_FULL
    return h


def norm_fine(x: int) -> int:
    """Fine heading, at most one turn out of range, into 0..FULL_FINE-1."""
    if x >= FULL_FINE:
        return x - FULL_FINE
    if x < 0:
        return x + FULL_FINE
    return x


def diff_fine(a: int, b: int) -> int:
    """Shortest signed difference ``a - b`` of two fine headings (each 0..FULL_FINE-1), in (-HALF, HALF]."""
    d = a - b
    if d > HALF_FINE:
        return d - FULL_FINE
    if d <= -HALF_FINE:
        return d + FULL_FINE
    return d


def fine_to_wire(x: int) -> int:
    """Fine heading (0..FULL_FINE-1) to wire units, rounded half up, 0..HEADING_FULL-1."""
    return norm_wire(rshift_round(x, FINE_SHIFT))


def _quarter_sin(y: int) -> int:
    """sin of ``y`` (0..16384 = a quarter turn), Q14, linear between the table's 65 points."""
    i = y >> 8
    f = y & 255
    t = SIN_Q14[i]
    if f == 0:
        return t
    return t + rshift_round((SIN_Q14[i + 1] - t) * f, 8)


def sin_q14(ph: int) -> int:
    """sin of the phase ``ph`` (0..65535 = one turn), Q14."""
    q = (ph >> 14) & 3
    x = ph & 16383
    if q == 0:
        return _quarter_sin(x)
    if q == 1:
        return _quarter_sin(16384 - x)
    if q == 2:
        return -_quarter_sin(x)
    return -_quarter_sin(16384 - x)


def heading_phase(h: int) -> int:
    """A wire heading (0..HEADING_FULL-1) as a phase, 2**16 per turn (0..65535)."""
    return mul_shift32(h, PHASE_M, PHASE_S) & 65535
