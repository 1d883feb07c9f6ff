"""Baseline: a cascaded PID of the kind PX4 flies, for comparison with the paper's NFTSM cascade.

position P -> velocity PID (D on the measured acceleration) -> acceleration setpoint + g e_z ->
the same thrust inversion as the NFTSM loop (position.invert_thrust: tilt, az and |u1| limits) ->
attitude P on the Euler error (yaw wrapped) -> body-rate PID -> tau_a = J alpha -> the same
allocation and the same DOB-SMC rotor-speed loop (rotor.rotor_law). PX4's structure
(mc_pos_control PositionControl, mc_att_control AttitudeControl, mc_rate_control RateControl) with SI
gains instead of its normalised thrust. Integrators stop while the inversion limits (PX4's anti-windup).
Same interface as cascade.Cascade: `update(x, sp, dt)` returns the commanded motor torques.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from vfc.choices import AllocationKind
from vfc.config import Config
from vfc.control.allocation import Allocation
from vfc.control.attitude import wrap_pi_c
from vfc.control.cascade import rates_tick, rotor_loops
from vfc.control.controller import CompiledController
from vfc.control.position import PositionGains, invert_thrust
from vfc.control.rate import RateGains
from vfc.control.rotor import RotorGains
from vfc.core.layout import (
    C_EULER_D,
    C_RATE_I,
    C_RATE_PREV,
    C_VEL_I,
    C_VEL_PREV,
    G_PID,
    G_POS,
    KIND_PID,
    PID_ATT_P,
    PID_GRAVITY,
    PID_INERTIA,
    PID_POS_P,
    PID_RATE_D,
    PID_RATE_I,
    PID_RATE_I_MAX,
    PID_RATE_MAX,
    PID_RATE_P,
    PID_SIZE,
    PID_VEL_D,
    PID_VEL_I,
    PID_VEL_I_MAX,
    PID_VEL_MAX_XY,
    PID_VEL_MAX_Z,
    PID_VEL_P,
    SP_ACC,
    SP_PITCH,
    SP_POS,
    SP_ROLL,
    SP_THRUST,
    SP_VEL,
    SP_YAW,
    flat,
    gains_vector,
)  # fmt: skip
from vfc.jit import jit
from vfc.plant.state import PITCH, RATE, ROLL, VEL, VX, YAW, P, X


@dataclass(frozen=True, slots=True)
class PIDGains:
    """The [pid] section plus what the shared stages need (inversion, allocation, rotor loop)."""

    pos_p: tuple[float, float, float]  # 1/s
    vel_max_xy: float  # m/s
    vel_max_z: float  # m/s
    vel_p: tuple[float, float, float]  # 1/s
    vel_i: tuple[float, float, float]  # 1/s^2
    vel_d: tuple[float, float, float]  # s^0 (acceleration per acceleration)
    vel_i_max: float  # m/s^2
    att_p: tuple[float, float, float]  # 1/s
    rate_max: float  # rad/s
    rate_p: tuple[float, float, float]  # 1/s
    rate_i: tuple[float, float, float]  # 1/s^2
    rate_d: tuple[float, float, float]
    rate_i_max: float  # rad/s^2
    inertia: tuple[float, float, float]  # J_x, J_y, J_z, kg m^2
    gravity: float  # m/s^2
    pos: PositionGains  # for the thrust inversion's limits and mass
    rot: RotorGains
    alloc: Allocation
    clip: bool  # CTL_ALLOC = clip
    feedforward: bool  # CTL_FF: w_d' feed-forward in the rotor loop
    rotor_tau: float
    rotor_k: float  # 1 - exp(-dt / rotor_tau) at the configured tick
    dt: float
    rate: RateGains  # update_rates' body-rate law (vfc.control.rate: the same rate_* gains as above)

    def packed(self):
        """The gains vector pid_tick reads (vfc.core.layout): its own gains are its first fields."""
        header = (self.dt, self.rotor_tau, self.rotor_k, self.feedforward, self.clip, 0.0, 0.0)
        own = tuple(flat(self)[:PID_SIZE])
        return gains_vector(KIND_PID, header, self.pos, None, self.rot, self.alloc, own, self.rate)

    @classmethod
    def from_config(cls, cfg: Config) -> PIDGains:
        c, v, ctl = cfg.pid, cfg.vehicle, cfg.control
        return cls(
            (c.pos_p_xy, c.pos_p_xy, c.pos_p_z),
            c.vel_max_xy,
            c.vel_max_z,
            (c.vel_p_xy, c.vel_p_xy, c.vel_p_z),
            (c.vel_i_xy, c.vel_i_xy, c.vel_i_z),
            (c.vel_d_xy, c.vel_d_xy, c.vel_d_z),
            c.vel_i_max,
            (c.att_p_rp, c.att_p_rp, c.att_p_yaw),
            c.rate_max,
            (c.rate_p_rp, c.rate_p_rp, c.rate_p_yaw),
            (c.rate_i_rp, c.rate_i_rp, c.rate_i_yaw),
            (c.rate_d_rp, c.rate_d_rp, 0.0),
            c.rate_i_max,
            (v.jx, v.jy, v.jz),
            v.gravity,
            PositionGains.from_config(cfg),
            RotorGains.from_config(cfg),
            Allocation.from_config(cfg),
            ctl.allocation == AllocationKind.CLIP,
            ctl.feedforward,
            ctl.rotor_filter_tau,
            1.0 - math.exp(-cfg.sim.dt / ctl.rotor_filter_tau),
            cfg.sim.dt,
            RateGains.from_config(cfg),
        )


@jit
def _clip(v: float, lim: float) -> float:
    return lim if v > lim else -lim if v < -lim else v


@jit
def pid_tick(x, sp, c, g, dt: float) -> None:
    """One tick of the PID cascade at state x toward sp (layout SP_*), updating c (layout C_*)."""
    o = G_PID
    # Position P -> velocity setpoint, horizontal norm and vertical limited (PX4 PositionControl).
    pp = o + PID_POS_P
    vs0 = g[pp] * (sp[SP_POS] - x[X]) + sp[SP_VEL]
    vs1 = g[pp + 1] * (sp[SP_POS + 1] - x[X + 1]) + sp[SP_VEL + 1]
    vs2 = g[pp + 2] * (sp[SP_POS + 2] - x[X + 2]) + sp[SP_VEL + 2]
    h = math.sqrt(vs0 * vs0 + vs1 * vs1)
    vmax = g[o + PID_VEL_MAX_XY]
    if h > vmax:
        k = vmax / h
        vs0, vs1 = vs0 * k, vs1 * k
    vs2 = _clip(vs2, g[o + PID_VEL_MAX_Z])
    # Velocity PID -> acceleration setpoint; D acts on the measured acceleration.
    ev0, ev1, ev2 = vs0 - x[VX], vs1 - x[VX + 1], vs2 - x[VX + 2]
    acc0 = _vel_pid(0, ev0, x[VX], sp, c, g, dt)
    acc1 = _vel_pid(1, ev1, x[VX + 1], sp, c, g, dt)
    acc2 = _vel_pid(2, ev2, x[VX + 2], sp, c, g, dt)
    c[C_VEL_PREV], c[C_VEL_PREV + 1], c[C_VEL_PREV + 2] = x[VX], x[VX + 1], x[VX + 2]
    yaw = sp[SP_YAW]
    thrust, roll_d, pitch_d, limited = invert_thrust((acc0, acc1, acc2 + g[o + PID_GRAVITY]), yaw, g, G_POS)
    if not limited:
        vi, vmi = o + PID_VEL_I, g[o + PID_VEL_I_MAX]
        c[C_VEL_I] = _clip(c[C_VEL_I] + g[vi] * ev0 * dt, vmi)
        c[C_VEL_I + 1] = _clip(c[C_VEL_I + 1] + g[vi + 1] * ev1 * dt, vmi)
        c[C_VEL_I + 2] = _clip(c[C_VEL_I + 2] + g[vi + 2] * ev2 * dt, vmi)
    pid_inner(x, thrust, roll_d, pitch_d, yaw, c, g, dt)


@jit
def pid_attitude_tick(x, sp, c, g, dt: float) -> None:
    """One tick without the position and velocity loops toward the attitude and collective thrust of sp
    (SP_ROLL, SP_PITCH, SP_YAW, SP_THRUST); the velocity integrators are held."""
    pid_inner(x, sp[SP_THRUST], sp[SP_ROLL], sp[SP_PITCH], sp[SP_YAW], c, g, dt)


@jit
def pid_inner(x, thrust: float, roll_d: float, pitch_d: float, yaw: float, c, g, dt: float) -> None:
    """Attitude P -> rate PID -> tau_a = J alpha, the allocation and the rotor-speed loop."""
    o = G_PID
    # Attitude P -> body-rate setpoint (PX4 AttitudeControl), then rate PID (RateControl).
    al0 = _rate_pid(0, roll_d - x[ROLL], x[P], c, g, dt)
    al1 = _rate_pid(1, pitch_d - x[PITCH], x[P + 1], c, g, dt)
    al2 = _rate_pid(2, wrap_pi_c(yaw - x[YAW]), x[P + 2], c, g, dt)
    c[C_RATE_PREV], c[C_RATE_PREV + 1], c[C_RATE_PREV + 2] = x[P], x[P + 1], x[P + 2]
    j = o + PID_INERTIA
    # The same allocation and rotor-speed loop as the NFTSM cascade.
    rotor_loops(x, thrust, g[j] * al0, g[j + 1] * al1, g[j + 2] * al2, c, g, dt)
    c[C_EULER_D], c[C_EULER_D + 1], c[C_EULER_D + 2] = roll_d, pitch_d, yaw


@jit
def _vel_pid(i: int, ev: float, v: float, sp, c, g, dt: float) -> float:
    """Axis i of the velocity PID: P on the error, the integrator, D on the measured acceleration."""
    dv = (v - c[C_VEL_PREV + i]) / dt
    o = G_PID
    return g[o + PID_VEL_P + i] * ev + c[C_VEL_I + i] - g[o + PID_VEL_D + i] * dv + sp[SP_ACC + i]


@jit
def _rate_pid(i: int, err: float, r: float, c, g, dt: float) -> float:
    """Axis i: attitude P -> rate setpoint (clipped), rate PID -> angular acceleration; integrates."""
    o = G_PID
    rs = _clip(g[o + PID_ATT_P + i] * err, g[o + PID_RATE_MAX])
    er = rs - r
    dr = (r - c[C_RATE_PREV + i]) / dt
    alpha = g[o + PID_RATE_P + i] * er + c[C_RATE_I + i] - g[o + PID_RATE_D + i] * dr
    c[C_RATE_I + i] = _clip(c[C_RATE_I + i] + g[o + PID_RATE_I + i] * er * dt, g[o + PID_RATE_I_MAX])
    return alpha


class PIDCascade(CompiledController):
    """The PID baseline's state (integrators, previous velocity and rates, rotor filters) and `update`."""

    _tick = staticmethod(pid_tick)
    _att_tick = staticmethod(pid_attitude_tick)
    _rate_tick = staticmethod(rates_tick)

    @classmethod
    def from_config(cls, cfg: Config, x: tuple[float, ...]) -> PIDCascade:
        return cls(PIDGains.from_config(cfg), x)

    def _reset_own(self, x) -> None:
        """Integrators zero; D starts from the measured velocity and rates."""
        c = self.c
        c[C_VEL_PREV : C_VEL_PREV + 3] = x[VEL]
        c[C_RATE_PREV : C_RATE_PREV + 3] = x[RATE]
