"""Position loop: adaptive NFTSM law for u1 and its inversion into thrust and attitude setpoints."""

from __future__ import annotations

import math
from dataclasses import dataclass

from vfc.config import Config
from vfc.control.nftsm import Axis, nftsm
from vfc.core.layout import (
    AX_R,
    AXIS_SIZE,
    P_ACC_MAX,
    P_AXES,
    P_AZ_MIN,
    P_CD_OVER_M,
    P_GRAVITY,
    P_MASS,
    P_TAN_TILT,
    Packed,
)
from vfc.jit import jit


@dataclass(frozen=True, slots=True)
class PositionGains(Packed):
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


@jit
def position_law(pos, vel, pos_d, vel_d, acc_d, d_hat, g, o: int):
    """u_{1,i} = -gamma s - xi s^mu + P_d'' - f_1 - d_hat - alpha e' - lambda-dot  (paper, position law).

    e_1 = P - P_d; f1 = -g e_z - C_d/m |V| V is the known part of V' (paper, translational dynamics).
    g[o:] is a packed PositionGains. Returns (u1, s1): the desired T/m R e_z in world ENU, m/s^2, and
    the sliding variables.
    """
    vx, vy, vz = vel[0], vel[1], vel[2]
    kd = g[o + P_CD_OVER_M] * math.sqrt(vx * vx + vy * vy + vz * vz)
    a = o + P_AXES
    sx, wx = nftsm(pos[0] - pos_d[0], vx - vel_d[0], g, a)
    sy, wy = nftsm(pos[1] - pos_d[1], vy - vel_d[1], g, a + AXIS_SIZE)
    sz, wz = nftsm(pos[2] - pos_d[2], vz - vel_d[2], g, a + 2 * AXIS_SIZE)
    u1 = (
        wx + acc_d[0] + kd * vx - d_hat[0],
        wy + acc_d[1] + kd * vy - d_hat[1],
        wz + acc_d[2] + kd * vz + g[o + P_GRAVITY] - d_hat[2],
    )
    return u1, (sx, sy, sz)


@jit
def adapt(d_hat, s, g, a: int, dt: float) -> tuple[float, float, float]:
    """d_hat' = r s (paper, adaptation law), one Euler step; g[a:] are the three packed Axis blocks."""
    return (
        d_hat[0] + g[a + AX_R] * s[0] * dt,
        d_hat[1] + g[a + AXIS_SIZE + AX_R] * s[1] * dt,
        d_hat[2] + g[a + 2 * AXIS_SIZE + AX_R] * s[2] * dt,
    )


@jit
def invert_thrust(u1, yaw_d: float, g, o: int) -> tuple[float, float, float, bool]:
    """u1 = T/m R(phi, theta, psi_d) e_z solved for (T, phi_d, theta_d) (PAPER-NOTES 5).

    The vertical component is floored at az_min, the tilt limited to tilt_max and |u1| to acc_max,
    none of which the paper states. g[o:] is a packed PositionGains. Returns (T in N, phi_d, theta_d in
    rad, limited?).
    """
    ux, uy, uz = u1[0], u1[1], u1[2]
    limited = False
    az_min, acc_max = g[o + P_AZ_MIN], g[o + P_ACC_MAX]
    if uz < az_min:
        uz, limited = az_min, True
    h = math.sqrt(ux * ux + uy * uy)
    hmax = uz * g[o + P_TAN_TILT]
    if h > hmax:
        k = hmax / h
        ux, uy, h, limited = ux * k, uy * k, hmax, True
    norm = math.sqrt(h * h + uz * uz)
    if norm > acc_max:
        k = acc_max / norm
        ux, uy, uz, norm, limited = ux * k, uy * k, uz * k, acc_max, True
    sps, cps = math.sin(yaw_d), math.cos(yaw_d)
    sr = (ux * sps - uy * cps) / norm
    roll_d = math.asin(1.0 if sr > 1.0 else -1.0 if sr < -1.0 else sr)
    pitch_d = math.atan2(ux * cps + uy * sps, uz)
    return g[o + P_MASS] * norm, roll_d, pitch_d, limited
