"""Position loop: adaptive NFTSM law for u1 and its inversion into thrust and attitude setpoints."""

from __future__ import annotations

import math
from dataclasses import dataclass

from vfc.config import Config
from vfc.control.nftsm import Axis, nftsm

_sqrt = math.sqrt


@dataclass(frozen=True, slots=True)
class PositionGains:
    """Gains of Table 2 per axis (x, y, z), the inversion limits, and the model terms f1 needs."""

    axes: tuple[Axis, Axis, Axis]
    mass: float  # kg
    gravity: float  # m/s^2
    cd_over_m: float  # C_d / m, 1/m
    tilt_max: float  # rad
    tan_tilt: float  # tan(tilt_max)
    az_min: float  # m/s^2
    acc_max: float  # m/s^2
    antiwindup: bool

    @classmethod
    def from_config(cls, cfg: Config) -> PositionGains:
        c, v = cfg.position, cfg.vehicle
        form = cfg.control.lambda_form
        axes = tuple(
            Axis.make(al, be, ga, xi, r, c.m, c.n, c.mu, c.es, form)
            for al, be, ga, xi, r in (
                (c.alpha_x, c.beta_x, c.gamma_x, c.xi_x, c.r_x),
                (c.alpha_y, c.beta_y, c.gamma_y, c.xi_y, c.r_y),
                (c.alpha_z, c.beta_z, c.gamma_z, c.xi_z, c.r_z),
            )
        )
        return cls(
            axes,
            v.mass,
            v.gravity,
            v.cd / v.mass,
            c.tilt_max,
            math.tan(c.tilt_max),
            c.az_min,
            c.acc_max,
            cfg.control.antiwindup,
        )  # type: ignore[arg-type]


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

    e_1 = P - P_d; f1 = -g e_z - C_d/m |V| V is the known part of V' (paper, translational dynamics).
    Returns (u1, s1): the desired T/m R e_z in world ENU, m/s^2, and the sliding variables.
    """
    ax, ay, az = g.axes
    vx, vy, vz = vel
    kd = g.cd_over_m * _sqrt(vx * vx + vy * vy + vz * vz)
    sx, wx = nftsm(pos[0] - pos_d[0], vx - vel_d[0], ax)
    sy, wy = nftsm(pos[1] - pos_d[1], vy - vel_d[1], ay)
    sz, wz = nftsm(pos[2] - pos_d[2], vz - vel_d[2], az)
    u1 = (
        wx + acc_d[0] + kd * vx - d_hat[0],
        wy + acc_d[1] + kd * vy - d_hat[1],
        wz + acc_d[2] + kd * vz + g.gravity - d_hat[2],
    )
    return u1, (sx, sy, sz)


def adapt(
    d_hat: tuple[float, ...], s: tuple[float, ...], axes: tuple[Axis, ...], dt: float
) -> tuple[float, float, float]:
    """d_hat' = r s (paper, adaptation law), one Euler step."""
    return (
        d_hat[0] + axes[0].r * s[0] * dt,
        d_hat[1] + axes[1].r * s[1] * dt,
        d_hat[2] + axes[2].r * s[2] * dt,
    )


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
    hmax = uz * g.tan_tilt
    if h > hmax:
        k = hmax / h
        ux, uy, h, limited = ux * k, uy * k, hmax, True
    norm = _sqrt(h * h + uz * uz)
    if norm > g.acc_max:
        k = g.acc_max / norm
        ux, uy, uz, norm, limited = ux * k, uy * k, uz * k, g.acc_max, True
    sps, cps = math.sin(yaw_d), math.cos(yaw_d)
    sr = (ux * sps - uy * cps) / norm
    roll_d = math.asin(1.0 if sr > 1.0 else -1.0 if sr < -1.0 else sr)
    pitch_d = math.atan2(ux * cps + uy * sps, uz)
    return g.mass * norm, roll_d, pitch_d, limited
