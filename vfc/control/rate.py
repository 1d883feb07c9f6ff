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


@dataclass(frozen=True, slots=True)
class RateGains:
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


def rate_axis(
    e: float, d_rate: float, integ: float, kp: float, ki: float, kd: float, i_max: float, dt: float
) -> tuple[float, float]:
    """One axis: (alpha rad/s^2, new integral) from the rate error e and the measured angular
    acceleration d_rate (rad/s^2)."""
    alpha = kp * e + integ - kd * d_rate
    integ += ki * e * dt
    integ = i_max if integ > i_max else -i_max if integ < -i_max else integ
    return alpha, integ


def rate_law(
    rate_sp: tuple[float, float, float],
    rate: tuple[float, ...],
    rate_prev: tuple[float, ...],
    integ: tuple[float, ...],
    g: RateGains,
    dt: float,
) -> tuple[tuple[float, float, float], tuple[float, float, float]]:
    """tau_a (body FLU, N m) = J alpha toward rate_sp, and the new integrals; rate_prev is the measured
    rate one tick ago (its difference is Omega')."""
    kp, ki, kd, lim = g.kp, g.ki, g.kd, g.i_max
    e0, e1, e2 = rate_sp[0] - rate[0], rate_sp[1] - rate[1], rate_sp[2] - rate[2]
    d0, d1, d2 = (rate[0] - rate_prev[0]) / dt, (rate[1] - rate_prev[1]) / dt, (rate[2] - rate_prev[2]) / dt
    a0, i0 = rate_axis(e0, d0, integ[0], kp[0], ki[0], kd[0], lim, dt)
    a1, i1 = rate_axis(e1, d1, integ[1], kp[1], ki[1], kd[1], lim, dt)
    a2, i2 = rate_axis(e2, d2, integ[2], kp[2], ki[2], kd[2], lim, dt)
    jx, jy, jz = g.inertia
    return (jx * a0, jy * a1, jz * a2), (i0, i1, i2)
