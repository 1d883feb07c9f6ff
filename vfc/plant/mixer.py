"""The paper's mixing matrix: [T, tau_1a, tau_2a, tau_3a] = M [w1^2 .. w4^2] ('+' layout, PAPER-NOTES 12).

Rotor 1 sits on +x, 2 on -y... as the matrix implies: roll torque l b (w4^2 - w2^2), pitch torque
l b (w3^2 - w1^2), yaw torque k_m (w2^2 + w4^2 - w1^2 - w3^2); rotors 1 and 3 spin the same way.
"""

from __future__ import annotations


def mix(
    w_sq: tuple[float, float, float, float], b: float, arm: float, km: float
) -> tuple[float, float, float, float]:
    """Forward mixer (paper, thrust/torque relation): squared rotor speeds -> (T, tau_1a, tau_2a, tau_3a)."""
    w1, w2, w3, w4 = w_sq
    lb = arm * b
    return (b * (w1 + w2 + w3 + w4), lb * (w4 - w2), lb * (w3 - w1), km * (w2 + w4 - w1 - w3))


def unmix(
    thrust: float, t1: float, t2: float, t3: float, b: float, arm: float, km: float
) -> tuple[float, float, float, float]:
    """Exact inverse of `mix` (no clipping): (T, tau) -> squared rotor speeds, possibly negative."""
    c = thrust / (4.0 * b)
    r = t1 / (2.0 * arm * b)
    p = t2 / (2.0 * arm * b)
    y = t3 / (4.0 * km)
    return (c - p - y, c - r + y, c + p - y, c + r + y)
