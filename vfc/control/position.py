"""Position loop: adaptive NFTSM law for u1 and its inversion into thrust and attitude setpoints."""

from __future__ import annotations

import math
from dataclasses import dataclass

from vfc.config import Config
from vfc.control.nftsm import Lambda, reaching_law, surface

_sqrt = math.sqrt


@dataclass(frozen=True, slots=True)
class PositionGains:
    """Gains of Table 2 per axis (x, y, z), the inversion limits, and the model terms f1 needs."""

    alpha: tuple[float, float, float]
    gamma: tuple[float, float, float]
    xi: tuple[float, float, float]
    r: tuple[float, float, float]  # adaptation gains r_{1,i}
    lam: tuple[Lambda, Lambda, Lambda]
    mu: float
    mass: float  # kg
    gravity: float  # m/s^2
    cd_over_m: float  # C_d / m, 1/m
    tilt_max: float  # rad
    az_min: float  # m/s^2
    acc_max: float  # m/s^2
    antiwindup: bool

    @classmethod
    def from_config(cls, cfg: Config) -> PositionGains:
        c, v = cfg.position, cfg.vehicle
        form = cfg.control.lambda_form
        lam = tuple(Lambda.make(b, c.m, c.n, c.es, form) for b in (c.beta_x, c.beta_y, c.beta_z))
        return cls(
            (c.alpha_x, c.alpha_y, c.alpha_z),
            (c.gamma_x, c.gamma_y, c.gamma_z),
            (c.xi_x, c.xi_y, c.xi_z),
            (c.r_x, c.r_y, c.r_z),
            lam,
            c.mu,
            v.mass,
            v.gravity,
            v.cd / v.mass,
            c.tilt_max,
            c.az_min,
            c.acc_max,
            cfg.control.antiwindup,
        )


def position_law(
    pos: tuple[float, ...],
    vel: tuple[float, ...],
    pos_d: tuple[float, ...],
    vel_d: tuple[float, ...],
    acc_d: tuple[float, ...],
    d_hat: tuple[float, ...],
    g: PositionGains,
) -> tuple[tuple[float, float, float], tuple[float, float, float]]:
    """u_{1,i} = -gamma s - xi s^mu + P_d'' - f_1 - d_hat - alpha e' - lambda-dot  (paper, position law).

    f1 = -g e_z - C_d/m |V| V is the known part of V' (paper, translational dynamics).
    Returns (u1, s1): the desired T/m R e_z in world ENU, m/s^2, and the sliding variables.
    """
    kd = g.cd_over_m * _sqrt(vel[0] * vel[0] + vel[1] * vel[1] + vel[2] * vel[2])
    u = [0.0, 0.0, 0.0]
    s_out = [0.0, 0.0, 0.0]
    for i in range(3):
        e = pos[i] - pos_d[i]  # e_1 = P - P_d
        de = vel[i] - vel_d[i]
        lam = g.lam[i]
        s = surface(e, de, g.alpha[i], lam)
        f1 = -kd * vel[i] - (g.gravity if i == 2 else 0.0)
        u[i] = reaching_law(e, de, s, g.alpha[i], g.gamma[i], g.xi[i], g.mu, lam) + acc_d[i] - f1 - d_hat[i]
        s_out[i] = s
    return (u[0], u[1], u[2]), (s_out[0], s_out[1], s_out[2])


def adapt(
    d_hat: tuple[float, ...], s: tuple[float, ...], r: tuple[float, ...], dt: float
) -> tuple[float, float, float]:
    """d_hat' = r s (paper, adaptation law), one Euler step."""
    return (d_hat[0] + r[0] * s[0] * dt, d_hat[1] + r[1] * s[1] * dt, d_hat[2] + r[2] * s[2] * dt)


def invert_thrust(
    u1: tuple[float, float, float], yaw_d: float, g: PositionGains
) -> tuple[float, float, float, bool]:
    """u1 = T/m R(phi, theta, psi_d) e_z solved for (T, phi_d, theta_d) (PAPER-NOTES 5).

    The vertical component is floored at az_min, the tilt limited to tilt_max and |u1| to acc_max,
    none of which the paper states. Returns (T in N, phi_d, theta_d in rad, limited?).
    """
    ux, uy, uz = u1
    limited = False
    if uz < g.az_min:
        uz, limited = g.az_min, True
    h = _sqrt(ux * ux + uy * uy)
    hmax = uz * math.tan(g.tilt_max)
    if h > hmax:
        k = hmax / h
        ux, uy, h, limited = ux * k, uy * k, hmax, True
    norm = _sqrt(h * h + uz * uz)
    if norm > g.acc_max:
        k = g.acc_max / norm
        ux, uy, uz, norm, limited = ux * k, uy * k, uz * k, g.acc_max, True
    sps, cps = math.sin(yaw_d), math.cos(yaw_d)
    roll_d = math.asin(max(-1.0, min(1.0, (ux * sps - uy * cps) / norm)))
    pitch_d = math.atan2(ux * cps + uy * sps, uz)
    return g.mass * norm, roll_d, pitch_d, limited
