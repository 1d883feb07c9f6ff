"""Inverse mixer with torque-priority desaturation (PAPER-NOTES 8): (T, tau_a) -> rotor speed setpoints."""

from __future__ import annotations

import math
from dataclasses import dataclass

from vfc.config import Config
from vfc.core.layout import AL_INV_2LB, AL_INV_4B, AL_INV_4KM, AL_WSQ_MAX, Packed
from vfc.jit import jit


@dataclass(frozen=True, slots=True)
class Allocation(Packed):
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


@jit
def _min(a: float, b: float) -> float:
    """Python's min(a, b): a unless b < a (so NaN and signed zeros behave as in the float path)."""
    return b if b < a else a


@jit
def _max(a: float, b: float) -> float:
    """Python's max(a, b): a unless b > a."""
    return b if b > a else a


@jit
def _yaw_room(ky: float, base: float, yw: float, top: float) -> float:
    """The largest yaw share ky that keeps one rotor's base + ky yw within [0, top]."""
    if yw > 0.0 and base + yw > top:
        return _min(ky, (top - base) / yw)
    if yw < 0.0 and base + yw < 0.0:
        return _min(ky, -base / yw)
    return ky


@jit
def allocate(thrust: float, t1: float, t2: float, t3: float, g, o: int) -> tuple[float, float, float, float]:
    """Squared speeds w_i^2 = M^-1 [T, tau]; if any leaves [0, w_max^2], keep roll/pitch first, then
    move the collective, then scale yaw down; returns the rotor speed setpoints w_d,i in rad/s.
    g[o:] is a packed Allocation."""
    top = g[o + AL_WSQ_MAX]
    c = thrust * g[o + AL_INV_4B]
    r = t1 * g[o + AL_INV_2LB]
    p = t2 * g[o + AL_INV_2LB]
    y = t3 * g[o + AL_INV_4KM]
    q1, q2, q3, q4 = c - p - y, c - r + y, c + p - y, c + r + y
    if 0.0 <= q1 <= top and 0.0 <= q2 <= top and 0.0 <= q3 <= top and 0.0 <= q4 <= top:
        return (math.sqrt(q1), math.sqrt(q2), math.sqrt(q3), math.sqrt(q4))
    r1, r2, r3, r4 = -p, -r, p, r  # roll/pitch share of each rotor
    y1, y2, y3, y4 = -y, y, -y, y  # yaw share
    lo = _min(_min(_min(r1, r2), r3), r4)
    hi = _max(_max(_max(r1, r2), r3), r4)
    if hi - lo > top:  # roll/pitch alone do not fit: scale them, no yaw
        k = top / (hi - lo)
        r1, r2, r3, r4 = r1 * k, r2 * k, r3 * k, r4 * k
        lo, hi = lo * k, hi * k
        y1 = y2 = y3 = y4 = 0.0
    c = _min(_max(c, -lo), top - hi)  # collective moved as little as keeps roll/pitch whole
    ky = 1.0  # largest yaw share that still fits every rotor
    ky = _yaw_room(ky, c + r1, y1, top)
    ky = _yaw_room(ky, c + r2, y2, top)
    ky = _yaw_room(ky, c + r3, y3, top)
    ky = _yaw_room(ky, c + r4, y4, top)
    ky = _max(ky, 0.0)
    return (
        math.sqrt(_min(_max(c + r1 + ky * y1, 0.0), top)),
        math.sqrt(_min(_max(c + r2 + ky * y2, 0.0), top)),
        math.sqrt(_min(_max(c + r3 + ky * y3, 0.0), top)),
        math.sqrt(_min(_max(c + r4 + ky * y4, 0.0), top)),
    )


@jit
def allocate_clip(
    thrust: float, t1: float, t2: float, t3: float, g, o: int
) -> tuple[float, float, float, float]:
    """The naive alternative (PAPER-NOTES 8): the exact inverse mixer, each w_i^2 clipped to [0, w_max^2]."""
    top = g[o + AL_WSQ_MAX]
    c = thrust * g[o + AL_INV_4B]
    r = t1 * g[o + AL_INV_2LB]
    p = t2 * g[o + AL_INV_2LB]
    y = t3 * g[o + AL_INV_4KM]
    return (
        math.sqrt(_min(_max(c - p - y, 0.0), top)),
        math.sqrt(_min(_max(c - r + y, 0.0), top)),
        math.sqrt(_min(_max(c + p - y, 0.0), top)),
        math.sqrt(_min(_max(c + r + y, 0.0), top)),
    )
