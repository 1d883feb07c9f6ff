"""Rotor speed loop: sliding mode control with a sliding-mode disturbance observer (paper, rotor loop).

e = w - w_d,  s = e + kappa int e,  Gamma = -(k_m w^2 + c_v w)/j_r - w_d' + kappa e
observer: sigma = s - z,  c = (D + eta) sgn(sigma),  z' = tau_bar + Gamma + c
law:      tau = j_r (-Gamma - c - eps sgn(s) - k s)
Anti-windup (option, PAPER-NOTES 9 and `consistent`): the observer is driven by the applied torque
sat(tau)/j_r instead of tau/j_r, and int e stops while the torque is saturated in the direction e asks.
"""

from __future__ import annotations

from dataclasses import dataclass

from vfc.config import Config
from vfc.core.layout import (
    R_ANTIWINDUP,
    R_BLAYER,
    R_C_GAIN,
    R_CV,
    R_EPS,
    R_JR,
    R_K,
    R_KAPPA,
    R_KM,
    R_TAU_B,
    R_TAU_H,
    Packed,
)
from vfc.jit import jit


@dataclass(frozen=True, slots=True)
class RotorGains(Packed):
    kappa: float  # 1/s
    eps: float  # rad/s^2
    k: float  # 1/s
    c_gain: float  # D + eta, rad/s^2
    jr: float  # kg m^2
    km: float  # N m/(rad/s)^2
    cv: float  # N m/(rad/s)
    tau_h: float  # N m
    tau_b: float  # N m
    blayer: float  # boundary layer width (0: pure sgn)
    antiwindup: bool

    @classmethod
    def from_config(cls, cfg: Config) -> RotorGains:
        r, v, s = cfg.rotor, cfg.vehicle, cfg.scenario
        return cls(
            r.kappa,
            r.eps,
            r.k,
            r.d_bound + r.eta,
            v.jr,
            v.km,
            v.cv,
            s.tau_h,
            s.tau_b,
            cfg.control.boundary_layer,
            cfg.control.antiwindup,
        )


@jit
def rotor_law(
    w: float, w_d: float, dw_d: float, integ: float, z: float, g, o: int, dt: float
) -> tuple[float, float, float]:
    """One rotor: returns (commanded torque tau_i N m, new int e, new observer state z); g[o:] is a
    packed RotorGains."""
    e = w - w_d
    kappa, jr, bl = g[o + R_KAPPA], g[o + R_JR], g[o + R_BLAYER]
    s = e + kappa * integ
    gam = -(g[o + R_KM] * w + g[o + R_CV]) * w / jr - dw_d + kappa * e
    sigma = s - z
    if bl > 0.0:  # boundary layer sat(x / phi) in place of sgn(x) (PAPER-NOTES 13); as nftsm.sat_unit
        us = s / bl
        us = 1.0 if us > 1.0 else -1.0 if us < -1.0 else us
        uo = sigma / bl
        uo = 1.0 if uo > 1.0 else -1.0 if uo < -1.0 else uo
    else:
        us = 1.0 if s > 0.0 else -1.0 if s < 0.0 else 0.0
        uo = 1.0 if sigma > 0.0 else -1.0 if sigma < 0.0 else 0.0
    c = g[o + R_C_GAIN] * uo
    tau = jr * (-gam - c - g[o + R_EPS] * us - g[o + R_K] * s)
    if g[o + R_ANTIWINDUP] != 0.0:
        hi, lo = g[o + R_TAU_H], g[o + R_TAU_B]
        if tau > hi:
            z += (hi / jr + gam + c) * dt
            if e >= 0.0:
                integ += e * dt
        elif tau < lo:
            z += (lo / jr + gam + c) * dt
            if e <= 0.0:
                integ += e * dt
        else:
            z += (tau / jr + gam + c) * dt
            integ += e * dt
    else:
        z += (tau / jr + gam + c) * dt
        integ += e * dt
    return tau, integ, z
