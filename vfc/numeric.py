"""Two small numeric helpers every layer uses: the angle wrap and the finite-number gate."""

from __future__ import annotations

import math

_TWO_PI = 2.0 * math.pi


def wrap_pi(a: float) -> float:
    """Angle wrapped to [-pi, pi)."""
    return (a + math.pi) % _TWO_PI - math.pi


def finite(*values: float) -> bool:
    """True when every value is a finite number (the gate before a number acts on anything)."""
    return all(math.isfinite(v) for v in values)
