"""Heading arithmetic in wire units (0.0001 rad, one turn = HEADING_FULL) and fine units (wire << FINE_SHIFT).

No modulo: values are kept in range by one conditional add or subtract (inputs are at most one turn out).
The seam: a turn is 62831.85 wire units but HEADING_FULL is 62832, so a difference across North is off by
at most 0.15 wire units (1.5e-5 rad); documented in docs/firmware.md.
"""

from __future__ import annotations

from .fixed import rshift_round
from .io import FINE_SHIFT, FULL_FINE, HALF_FINE, HEADING_FULL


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
