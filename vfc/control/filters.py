"""Command filters that supply the feed-forward derivatives the paper leaves unspecified (PAPER-NOTES 7)."""

from __future__ import annotations

from vfc.jit import jit


@jit
def second_order(
    x: float, v: float, target: float, wn: float, zeta: float, dt: float
) -> tuple[float, float, float]:
    """x'' = wn^2 (target - x) - 2 zeta wn x', semi-implicit Euler step: returns (x, x', x'')."""
    a = wn * wn * (target - x) - 2.0 * zeta * wn * v
    v = v + a * dt
    return x + v * dt, v, a


@jit
def first_order(x: float, target: float, tau: float, k: float) -> tuple[float, float]:
    """x' = (target - x) / tau, exact for a held target with k = 1 - exp(-dt / tau): returns (x, x')."""
    err = target - x
    return x + err * k, err / tau
