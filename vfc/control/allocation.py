"""Inverse mixer with torque-priority desaturation (PAPER-NOTES 8): (T, tau_a) -> rotor speed setpoints."""

from __future__ import annotations

import math
from dataclasses import dataclass

from vfc.config import Config

_sqrt = math.sqrt


@dataclass(frozen=True, slots=True)
class Allocation:
    """Inverse of the paper's mixing matrix, and the largest squared speed the torque bound can hold."""

    inv_4b: float
    inv_2lb: float
    inv_4km: float
    wsq_max: float  # (rad/s)^2

    @classmethod
    def from_config(cls, cfg: Config) -> Allocation:
        v = cfg.vehicle
        w_max = rotor_speed_cap(v.km, v.cv, cfg.scenario.tau_h, cfg.control.omega_margin)
        return cls(1.0 / (4.0 * v.b), 1.0 / (2.0 * v.arm * v.b), 1.0 / (4.0 * v.km), w_max * w_max)


def max_rotor_speed(km: float, cv: float, tau_h: float) -> float:
    """The fastest rotor speed the torque bound tau_h holds, rad/s: steady state of
    j_r w' = tau_h - k_m w^2 - c_v w."""
    return (-cv + math.sqrt(cv * cv + 4.0 * km * max(tau_h, 0.0))) / (2.0 * km)


def rotor_speed_cap(km: float, cv: float, tau_h: float, omega_margin: float) -> float:
    """The highest rotor speed the allocation asks for, rad/s (CTL_W_MARGIN of max_rotor_speed)."""
    return max_rotor_speed(km, cv, tau_h) * omega_margin


def allocate(
    thrust: float, t1: float, t2: float, t3: float, a: Allocation
) -> tuple[float, float, float, float]:
    """Squared speeds w_i^2 = M^-1 [T, tau]; if any leaves [0, w_max^2], keep roll/pitch first, then
    move the collective, then scale yaw down; returns the rotor speed setpoints w_d,i in rad/s."""
    top = a.wsq_max
    c = thrust * a.inv_4b
    r = t1 * a.inv_2lb
    p = t2 * a.inv_2lb
    y = t3 * a.inv_4km
    q1, q2, q3, q4 = c - p - y, c - r + y, c + p - y, c + r + y
    if 0.0 <= q1 <= top and 0.0 <= q2 <= top and 0.0 <= q3 <= top and 0.0 <= q4 <= top:
        return (_sqrt(q1), _sqrt(q2), _sqrt(q3), _sqrt(q4))
    rp: tuple[float, ...] = (-p, -r, p, r)  # roll/pitch share of each rotor
    yw: tuple[float, ...] = (-y, y, -y, y)  # yaw share
    lo, hi = min(rp), max(rp)
    if hi - lo > top:  # roll/pitch alone do not fit: scale them, no yaw
        k = top / (hi - lo)
        rp = tuple(v * k for v in rp)
        lo, hi = lo * k, hi * k
        yw = (0.0, 0.0, 0.0, 0.0)
    c = min(max(c, -lo), top - hi)  # collective moved as little as keeps roll/pitch whole
    ky = 1.0
    for i in range(4):  # largest yaw share that still fits every rotor
        base = c + rp[i]
        if yw[i] > 0.0 and base + yw[i] > top:
            ky = min(ky, (top - base) / yw[i])
        elif yw[i] < 0.0 and base + yw[i] < 0.0:
            ky = min(ky, -base / yw[i])
    ky = max(ky, 0.0)
    out = [min(max(c + rp[i] + ky * yw[i], 0.0), top) for i in range(4)]
    return (_sqrt(out[0]), _sqrt(out[1]), _sqrt(out[2]), _sqrt(out[3]))


def allocate_clip(
    thrust: float, t1: float, t2: float, t3: float, a: Allocation
) -> tuple[float, float, float, float]:
    """The naive alternative (PAPER-NOTES 8): the exact inverse mixer, each w_i^2 clipped to [0, w_max^2]."""
    top = a.wsq_max
    c = thrust * a.inv_4b
    r = t1 * a.inv_2lb
    p = t2 * a.inv_2lb
    y = t3 * a.inv_4km
    q = (c - p - y, c - r + y, c + p - y, c + r + y)
    return tuple(_sqrt(min(max(v, 0.0), top)) for v in q)  # type: ignore[return-value]
