"""Body-rate loop: the paper has none, so body-rate setpoints (SET_ATTITUDE_TARGET with the attitude
ignored) are flown by PX4's multicopter rate controller (mc_rate_control, RateControl::update), per
axis in SI: the angular acceleration asked is

    alpha = K_P e + I - K_D Omega',   e = Omega_sp - Omega,   I' = K_I e (|I| <= I_max),

D on the measured angular acceleration (no derivative kick on a setpoint step), then tau_a = J alpha
into the allocation and rotor loop both controllers share. Chosen over the paper's NFTSM attitude
surface driven by an integrated rate reference because it is what PX4 runs for these setpoints (a
client tuned against PX4 sees the same structure) and because the PID baseline already flies this law
inside its attitude loop (vfc.control.pid calls rate_axis). PX4's feed-forward gain (MC_*RATE_FF, 0 by
default), its error-dependent integral factor and its saturation-aware integrator are left out, as in
the PID baseline. Gains: the [pid] section's rate_* (MC_ROLLRATE_P and friends as angular acceleration).
Measured response: docs/px4-behaviour.md (benchmarks/rate_step.py).
"""

from __future__ import annotations

from dataclasses import dataclass

from vfc.config import Config
from vfc.core.layout import C_RATE_I, C_RATE_PREV, RG_I_MAX, RG_INERTIA, RG_KD, RG_KI, RG_KP, SP_RATE, Packed
from vfc.jit import jit
from vfc.plant.state import P


@dataclass(frozen=True, slots=True)
class RateGains(Packed):
    """K_P, K_I, K_D per body axis (roll, pitch, yaw), the integral limit and J."""

    kp: tuple[float, float, float]  # 1/s (angular acceleration per rate error)
    ki: tuple[float, float, float]  # 1/s^2
    kd: tuple[float, float, float]  # s^0 (angular acceleration per measured angular acceleration)
    i_max: float  # rad/s^2
    inertia: tuple[float, float, float]  # J_x, J_y, J_z, kg m^2

    @classmethod
    def from_config(cls, cfg: Config) -> RateGains:
        c, v = cfg.pid, cfg.vehicle
        return cls(
            (c.rate_p_rp, c.rate_p_rp, c.rate_p_yaw),
            (c.rate_i_rp, c.rate_i_rp, c.rate_i_yaw),
            (c.rate_d_rp, c.rate_d_rp, 0.0),
            c.rate_i_max,
            (v.jx, v.jy, v.jz),
        )


@jit
def rate_axis(
    e: float, d_rate: float, integ: float, kp: float, ki: float, kd: float, i_max: float, dt: float
) -> tuple[float, float]:
    """One axis: (alpha rad/s^2, new integral) from the rate error e and the measured angular
    acceleration d_rate (rad/s^2)."""
    alpha = kp * e + integ - kd * d_rate
    integ += ki * e * dt
    integ = i_max if integ > i_max else -i_max if integ < -i_max else integ
    return alpha, integ


@jit
def rate_law(x, sp, c, g, o: int, dt: float) -> tuple[float, float, float]:
    """tau_a (body FLU, N m) = J alpha toward the body rates sp[SP_RATE:] from state x; g[o:] is a packed
    RateGains; the integrals and the previous tick's rates (Omega' is their difference) live in c at
    C_RATE_I, C_RATE_PREV and are updated."""
    lim = g[o + RG_I_MAX]
    a0 = a1 = a2 = 0.0
    for i in range(3):
        r = x[P + i]
        e = sp[SP_RATE + i] - r
        d = (r - c[C_RATE_PREV + i]) / dt
        alpha, c[C_RATE_I + i] = rate_axis(
            e, d, c[C_RATE_I + i], g[o + RG_KP + i], g[o + RG_KI + i], g[o + RG_KD + i], lim, dt
        )
        c[C_RATE_PREV + i] = r
        if i == 0:
            a0 = alpha
        elif i == 1:
            a1 = alpha
        else:
            a2 = alpha
    return g[o + RG_INERTIA] * a0, g[o + RG_INERTIA + 1] * a1, g[o + RG_INERTIA + 2] * a2
