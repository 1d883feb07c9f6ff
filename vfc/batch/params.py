"""Per-vehicle constants of a batch: every Table 1 / Table 2 value as an array of shape (N,) or (k, N).

Derived quantities are computed with the same float operations, in the same order, as the single-vehicle
`from_config` classmethods (PlantParams, PositionGains, AttitudeGains, RotorGains, Allocation), so each
vehicle's constants are bit-for-bit those of the float path.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from vfc.choices import AllocationKind
from vfc.config import Config


def _col(cfgs: Sequence[Config], section: str, key: str, dtype: type = float) -> np.ndarray:
    """One parameter across the batch, shape (N,)."""
    return np.array([getattr(getattr(c, section), key) for c in cfgs], dtype=dtype)


def _rows(cfgs: Sequence[Config], section: str, keys: Sequence[str]) -> np.ndarray:
    """Several parameters stacked as rows, shape (len(keys), N)."""
    return np.stack([_col(cfgs, section, k) for k in keys])


@dataclass(frozen=True, slots=True)
class LambdaArrays:
    """lambda(e) of the NFTSM surface for three axes (nftsm.Lambda), k1 and k2 computed once."""

    beta: np.ndarray  # (3, N)
    p: np.ndarray  # m / n, (3, N)
    pm1: np.ndarray  # p - 1, (3, N)
    es: np.ndarray  # switch point e_s, (3, N)
    k1: np.ndarray  # (3, N)
    k2x2: np.ndarray  # 2 k2, (3, N) (the slope's coefficient)
    k2: np.ndarray  # (3, N)
    beta_p: np.ndarray  # beta p, (3, N)

    @classmethod
    def make(cls, cfgs: Sequence[Config], section: str, beta_keys: Sequence[str]) -> LambdaArrays:
        """As nftsm.Lambda.make: k1 = (2 - p) e_s^(p-1), k2 = (p - 1) e_s^(p-2), times beta if scaled."""
        beta = _rows(cfgs, section, beta_keys)
        m = _col(cfgs, section, "m")
        n = _col(cfgs, section, "n")
        es = _col(cfgs, section, "es")
        p = m / n
        k1 = (2.0 - p) * es ** (p - 1.0)
        k2 = (p - 1.0) * es ** (p - 2.0)
        scaled = np.array([c.control.lambda_form == "scaled" for c in cfgs])
        k1 = np.where(scaled, beta * k1, k1)
        k2 = np.where(scaled, beta * k2, k2)
        p3 = np.broadcast_to(p, beta.shape).copy()
        return cls(
            beta,
            p3,
            p3 - 1.0,
            np.broadcast_to(es, beta.shape).copy(),
            k1,
            2.0 * k2,
            k2,
            beta * p3,
        )


@dataclass(frozen=True, slots=True)
class BatchParams:
    """Everything the batch plant and cascade need, one column per vehicle."""

    n: int
    # Plant (PlantParams and the constants make_kernel pre-divides)
    mass: np.ndarray
    gravity: np.ndarray
    jx: np.ndarray
    jy: np.ndarray
    jz: np.ndarray
    jr: np.ndarray
    b: np.ndarray
    km: np.ndarray
    cv: np.ndarray
    cdm: np.ndarray  # C_d / m
    bm: np.ndarray  # b / m
    k_jyz: np.ndarray  # (J_y - J_z) / J_x
    k_jzx: np.ndarray  # (J_z - J_x) / J_y
    k_jxy: np.ndarray  # (J_x - J_y) / J_z
    k_gx: np.ndarray  # j_r / J_x
    k_gy: np.ndarray  # j_r / J_y
    k_lx: np.ndarray  # l b / J_x
    k_ly: np.ndarray  # l b / J_y
    k_kz: np.ndarray  # k_m / J_z
    k_kmj: np.ndarray  # k_m / j_r
    k_cvj: np.ndarray  # c_v / j_r
    inv_jr: np.ndarray  # 1 / j_r
    j3: np.ndarray  # (J_x, J_y, J_z), (3, N)
    # Attitude law's inertia differences (attitude_law computes them unscaled)
    jyz: np.ndarray
    jzx: np.ndarray
    jxy: np.ndarray
    tau_h: np.ndarray
    tau_b: np.ndarray
    ground: np.ndarray  # bool
    # Position loop (PositionGains)
    pos_alpha: np.ndarray  # (3, N)
    pos_gamma: np.ndarray
    pos_xi: np.ndarray
    pos_r: np.ndarray
    pos_lam: LambdaArrays
    pos_mu: np.ndarray  # (3, N)
    tan_tilt: np.ndarray  # tan(tilt_max)
    az_min: np.ndarray
    acc_max: np.ndarray
    antiwindup: np.ndarray  # bool
    # Attitude loop (AttitudeGains)
    att_alpha: np.ndarray
    att_gamma: np.ndarray
    att_xi: np.ndarray
    att_r: np.ndarray
    att_lam: LambdaArrays
    att_mu: np.ndarray
    exact: np.ndarray  # bool: exact Euler kinematics
    # Command filters
    wn2: np.ndarray  # wn * wn
    zwn2: np.ndarray  # 2 zeta wn
    rotor_tau: np.ndarray
    rotor_k: np.ndarray  # 1 - exp(-dt / tau)
    # Allocation
    inv_4b: np.ndarray
    inv_2lb: np.ndarray
    inv_4km: np.ndarray
    wsq_max: np.ndarray
    # Rotor loop (RotorGains)
    kappa: np.ndarray
    eps: np.ndarray
    k: np.ndarray
    c_gain: np.ndarray
    blayer: np.ndarray
    feedforward: np.ndarray  # bool: Phi_d', Phi_d'', w_d' feed-forward (gap 7)
    alloc_clip: np.ndarray  # bool: per-rotor clip instead of torque priority (gap 8)

    @classmethod
    def from_configs(cls, cfgs: Sequence[Config]) -> BatchParams:
        if not cfgs:
            raise ValueError("a batch needs at least one vehicle")
        dts = {c.sim.dt for c in cfgs}
        if len(dts) != 1:
            raise ValueError(f"every vehicle of a batch must share SIM_DT; got {sorted(dts)}")
        dt = cfgs[0].sim.dt
        v = {k: _col(cfgs, "vehicle", k) for k in ("mass", "gravity", "jx", "jy", "jz", "jr", "b", "km")}
        cv = _col(cfgs, "vehicle", "cv")
        arm = _col(cfgs, "vehicle", "arm")
        cd = _col(cfgs, "vehicle", "cd")
        m, b, km = v["mass"], v["b"], v["km"]
        jx, jy, jz, jr = v["jx"], v["jy"], v["jz"], v["jr"]
        tau_h = _col(cfgs, "scenario", "tau_h")
        ctl = "control"
        wn = _col(cfgs, ctl, "att_filter_wn")
        zeta = _col(cfgs, ctl, "att_filter_zeta")
        rtau = _col(cfgs, ctl, "rotor_filter_tau")
        # Allocation.from_config: the fastest speed tau_h can hold, times the margin, squared.
        w_max = (-cv + np.sqrt(cv * cv + 4.0 * km * np.maximum(tau_h, 0.0))) / (2.0 * km)
        w_max = w_max * _col(cfgs, ctl, "omega_margin")
        mu_p = _col(cfgs, "position", "mu")
        mu_a = _col(cfgs, "attitude", "mu")
        n = len(cfgs)
        return cls(
            n=n,
            mass=m,
            gravity=v["gravity"],
            jx=jx,
            jy=jy,
            jz=jz,
            jr=jr,
            b=b,
            km=km,
            cv=cv,
            cdm=cd / m,
            bm=b / m,
            k_jyz=(jy - jz) / jx,
            k_jzx=(jz - jx) / jy,
            k_jxy=(jx - jy) / jz,
            k_gx=jr / jx,
            k_gy=jr / jy,
            k_lx=(arm * b) / jx,
            k_ly=(arm * b) / jy,
            k_kz=km / jz,
            k_kmj=km / jr,
            k_cvj=cv / jr,
            inv_jr=1.0 / jr,
            j3=np.stack([jx, jy, jz]),
            jyz=jy - jz,
            jzx=jz - jx,
            jxy=jx - jy,
            tau_h=tau_h,
            tau_b=_col(cfgs, "scenario", "tau_b"),
            ground=_col(cfgs, "scenario", "ground", bool),
            pos_alpha=_rows(cfgs, "position", ("alpha_x", "alpha_y", "alpha_z")),
            pos_gamma=_rows(cfgs, "position", ("gamma_x", "gamma_y", "gamma_z")),
            pos_xi=_rows(cfgs, "position", ("xi_x", "xi_y", "xi_z")),
            pos_r=_rows(cfgs, "position", ("r_x", "r_y", "r_z")),
            pos_lam=LambdaArrays.make(cfgs, "position", ("beta_x", "beta_y", "beta_z")),
            pos_mu=np.broadcast_to(mu_p, (3, n)).copy(),
            tan_tilt=np.array([math.tan(c.position.tilt_max) for c in cfgs]),
            az_min=_col(cfgs, "position", "az_min"),
            acc_max=_col(cfgs, "position", "acc_max"),
            antiwindup=_col(cfgs, ctl, "antiwindup", bool),
            att_alpha=_rows(cfgs, "attitude", ("alpha_roll", "alpha_pitch", "alpha_yaw")),
            att_gamma=_rows(cfgs, "attitude", ("gamma_roll", "gamma_pitch", "gamma_yaw")),
            att_xi=_rows(cfgs, "attitude", ("xi_roll", "xi_pitch", "xi_yaw")),
            att_r=_rows(cfgs, "attitude", ("r_roll", "r_pitch", "r_yaw")),
            att_lam=LambdaArrays.make(cfgs, "attitude", ("beta_roll", "beta_pitch", "beta_yaw")),
            att_mu=np.broadcast_to(mu_a, (3, n)).copy(),
            exact=np.array([c.attitude.kinematics == "euler" for c in cfgs]),
            wn2=wn * wn,
            zwn2=2.0 * zeta * wn,
            rotor_tau=rtau,
            rotor_k=np.array([1.0 - math.exp(-dt / c.control.rotor_filter_tau) for c in cfgs]),
            inv_4b=1.0 / (4.0 * b),
            inv_2lb=1.0 / (2.0 * arm * b),
            inv_4km=1.0 / (4.0 * km),
            wsq_max=w_max * w_max,
            kappa=_col(cfgs, "rotor", "kappa"),
            eps=_col(cfgs, "rotor", "eps"),
            k=_col(cfgs, "rotor", "k"),
            c_gain=_col(cfgs, "rotor", "d_bound") + _col(cfgs, "rotor", "eta"),
            blayer=_col(cfgs, ctl, "boundary_layer"),
            feedforward=np.array([c.control.feedforward for c in cfgs]),
            alloc_clip=np.array([c.control.allocation is AllocationKind.CLIP for c in cfgs]),
        )
