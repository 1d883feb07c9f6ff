"""Attitude loop: adaptive NFTSM on the Euler angle error, giving the body torque tau_a = u2."""

from __future__ import annotations

import math
from dataclasses import dataclass

from vfc.config import Config
from vfc.control.filters import wrap_pi
from vfc.control.nftsm import Lambda, reaching_law, surface


@dataclass(frozen=True, slots=True)
class AttitudeGains:
    """Gains of Table 2 per axis (roll, pitch, yaw) and the inertias f2 and g = J^-1 need."""

    alpha: tuple[float, float, float]
    gamma: tuple[float, float, float]
    xi: tuple[float, float, float]
    r: tuple[float, float, float]  # adaptation gains r_{2,i}
    lam: tuple[Lambda, Lambda, Lambda]
    mu: float
    inertia: tuple[float, float, float]  # J_x, J_y, J_z, kg m^2
    jr: float  # rotor inertia, kg m^2
    exact: bool  # exact Euler kinematics (PAPER-NOTES 6) instead of Phi' = Omega

    @classmethod
    def from_config(cls, cfg: Config) -> AttitudeGains:
        c, v = cfg.attitude, cfg.vehicle
        form = cfg.control.lambda_form
        lam = tuple(Lambda.make(b, c.m, c.n, c.es, form) for b in (c.beta_roll, c.beta_pitch, c.beta_yaw))
        return cls(
            (c.alpha_roll, c.alpha_pitch, c.alpha_yaw),
            (c.gamma_roll, c.gamma_pitch, c.gamma_yaw),
            (c.xi_roll, c.xi_pitch, c.xi_yaw),
            (c.r_roll, c.r_pitch, c.r_yaw),
            lam,
            c.mu,
            (v.jx, v.jy, v.jz),
            v.jr,
            c.kinematics == "euler",
        )


def attitude_law(
    euler: tuple[float, ...],
    rate: tuple[float, ...],
    rotor: tuple[float, ...],
    ref: tuple[float, ...],
    dref: tuple[float, ...],
    ddref: tuple[float, ...],
    d_hat: tuple[float, ...],
    g: AttitudeGains,
) -> tuple[tuple[float, float, float], tuple[float, float, float]]:
    """u2 = J (v - f2), v_i = -gamma s - xi s^mu + Phi_d'' - d_hat - alpha e' - lambda-dot (paper, attitude
    loop 'designed similarly' to the position law), f2 = J^-1 (-Omega x J Omega + gyroscopic term).

    Body form (as printed): Phi' = Omega, so Omega' = v. Euler form: Phi' = W Omega, Phi'' = W' Omega +
    W Omega', so Omega' = W^-1 (v - W' Omega). Returns (tau_a body FLU N m, s2).
    """
    ph, th, _ = euler
    p, q, r = rate
    jx, jy, jz = g.inertia
    if g.exact:
        sph, cph, sth, cth = math.sin(ph), math.cos(ph), math.sin(th), math.cos(th)
        tth, icth = sth / cth, 1.0 / cth
        a = q * sph + r * cph
        dphi = (p + a * tth, q * cph - r * sph, a * icth)
    else:
        dphi = (p, q, r)
    v = [0.0, 0.0, 0.0]
    s_out = [0.0, 0.0, 0.0]
    for i in range(3):
        e = euler[i] - ref[i]
        if i == 2:
            e = wrap_pi(e)
        de = dphi[i] - dref[i]
        lam = g.lam[i]
        s = surface(e, de, g.alpha[i], lam)
        v[i] = reaching_law(e, de, s, g.alpha[i], g.gamma[i], g.xi[i], g.mu, lam) + ddref[i] - d_hat[i]
        s_out[i] = s
    if g.exact:
        dph, dth, _ = dphi
        sec2 = icth * icth
        # W' Omega, differentiating W(Phi) along Phi'.
        wd0 = q * (cph * tth * dph + sph * sec2 * dth) + r * (-sph * tth * dph + cph * sec2 * dth)
        wd1 = -(q * sph + r * cph) * dph
        wd2 = q * (cph * icth * dph + sph * sth * sec2 * dth) + r * (
            -sph * icth * dph + cph * sth * sec2 * dth
        )
        b0, b1, b2 = v[0] - wd0, v[1] - wd1, v[2] - wd2
        # W^-1 = [[1, 0, -s_th], [0, c_ph, s_ph c_th], [0, -s_ph, c_ph c_th]].
        dw = (b0 - sth * b2, cph * b1 + sph * cth * b2, -sph * b1 + cph * cth * b2)
    else:
        dw = (v[0], v[1], v[2])
    wg = g.jr * (rotor[1] + rotor[3] - rotor[0] - rotor[2])  # sum (-1)^i w_i j_r
    # tau_a = J Omega'_des - (-Omega x J Omega + wg Omega x e3)
    t1 = jx * dw[0] - ((jy - jz) * q * r + wg * q)
    t2 = jy * dw[1] - ((jz - jx) * p * r - wg * p)
    t3 = jz * dw[2] - (jx - jy) * p * q
    return (t1, t2, t3), (s_out[0], s_out[1], s_out[2])
