"""Attitude loop: adaptive NFTSM on the Euler angle error, giving the body torque tau_a = u2."""

from __future__ import annotations

import math
from dataclasses import dataclass

from vfc.choices import Kinematics
from vfc.config import Config
from vfc.control.nftsm import Axis, nftsm
from vfc.core.layout import A_AXES, A_EXACT, A_JR, A_JX, A_JY, A_JZ, AXIS_SIZE, Packed
from vfc.jit import jit
from vfc.numeric import wrap_pi

wrap_pi_c = jit(wrap_pi)  # the angle wrap, callable from compiled laws


@dataclass(frozen=True, slots=True)
class AttitudeGains(Packed):
    """Gains of Table 2 per axis (roll, pitch, yaw) and the inertias f2 and g = J^-1 need."""

    axes: tuple[Axis, Axis, Axis]
    inertia: tuple[float, float, float]  # J_x, J_y, J_z, kg m^2
    jr: float  # rotor inertia, kg m^2
    exact: bool  # exact Euler kinematics (PAPER-NOTES 6) instead of Phi' = Omega

    @classmethod
    def from_config(cls, cfg: Config) -> AttitudeGains:
        c, v = cfg.attitude, cfg.vehicle
        form = cfg.control.lambda_form
        axes = tuple(
            Axis.make(al, be, ga, xi, r, c.m, c.n, c.mu, c.es, form)
            for al, be, ga, xi, r in (
                (c.alpha_roll, c.beta_roll, c.gamma_roll, c.xi_roll, c.r_roll),
                (c.alpha_pitch, c.beta_pitch, c.gamma_pitch, c.xi_pitch, c.r_pitch),
                (c.alpha_yaw, c.beta_yaw, c.gamma_yaw, c.xi_yaw, c.r_yaw),
            )
        )
        return cls(axes, (v.jx, v.jy, v.jz), v.jr, c.kinematics == Kinematics.EULER)  # type: ignore[arg-type]


@jit
def attitude_law(euler, rate, rotor, ref, dref, ddref, d_hat, g, o: int):
    """u2 = J (v - f2), v_i = -gamma s - xi s^mu + Phi_d'' - d_hat - alpha e' - lambda-dot (paper, attitude
    loop 'designed similarly' to the position law), f2 = J^-1 (-Omega x J Omega + gyroscopic term).

    e_2 = Phi - Phi_d (yaw wrapped). Body form (as printed): Phi' = Omega, so Omega' = v. Euler form:
    Phi' = W Omega, Phi'' = W' Omega + W Omega', so Omega' = W^-1 (v - W' Omega).
    g[o:] is a packed AttitudeGains. Returns (tau_a body FLU N m, s2).
    """
    ph, th, ps = euler[0], euler[1], euler[2]
    p, q, r = rate[0], rate[1], rate[2]
    jx, jy, jz = g[o + A_JX], g[o + A_JY], g[o + A_JZ]
    a0 = o + A_AXES
    exact = g[o + A_EXACT] != 0.0
    sph = cph = sth = cth = icth = tth = a = 0.0
    if exact:
        sph, cph, sth, cth = math.sin(ph), math.cos(ph), math.sin(th), math.cos(th)
        icth = 1.0 / cth
        tth = sth * icth
        a = q * sph + r * cph
        dph, dth, dps = p + a * tth, q * cph - r * sph, a * icth
    else:
        dph, dth, dps = p, q, r
    s0, v0 = nftsm(ph - ref[0], dph - dref[0], g, a0)
    s1, v1 = nftsm(th - ref[1], dth - dref[1], g, a0 + AXIS_SIZE)
    s2, v2 = nftsm(wrap_pi_c(ps - ref[2]), dps - dref[2], g, a0 + 2 * AXIS_SIZE)
    v0 += ddref[0] - d_hat[0]
    v1 += ddref[1] - d_hat[1]
    v2 += ddref[2] - d_hat[2]
    if exact:
        sec2 = icth * icth
        # W' Omega, differentiating W(Phi) along Phi'.
        b0 = v0 - (q * (cph * tth * dph + sph * sec2 * dth) + r * (-sph * tth * dph + cph * sec2 * dth))
        b1 = v1 + a * dph
        b2 = v2 - (q * (cph * dph + sph * tth * dth) + r * (-sph * dph + cph * tth * dth)) * icth
        # Omega'_des = W^-1 b, W^-1 = [[1, 0, -s_th], [0, c_ph, s_ph c_th], [0, -s_ph, c_ph c_th]].
        w0, w1, w2 = b0 - sth * b2, cph * b1 + sph * cth * b2, -sph * b1 + cph * cth * b2
    else:
        w0, w1, w2 = v0, v1, v2
    wg = g[o + A_JR] * (rotor[1] + rotor[3] - rotor[0] - rotor[2])  # sum (-1)^i w_i j_r
    # tau_a = J Omega'_des - (-Omega x J Omega + wg Omega x e3)
    tau = (
        jx * w0 - ((jy - jz) * q * r + wg * q),
        jy * w1 - ((jz - jx) * p * r - wg * p),
        jz * w2 - (jx - jy) * p * q,
    )
    return tau, (s0, s1, s2)
