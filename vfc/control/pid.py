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
from vfc.control.allocation import Allocation, allocate, allocate_clip
from vfc.control.filters import first_order
from vfc.control.position import PositionGains, invert_thrust
from vfc.control.rate import RateGains, rate_axis, rate_law
from vfc.control.rotor import RotorGains, rotor_law
from vfc.control.setpoint import AttitudeSetpoint, RateSetpoint, Setpoint
from vfc.numeric import wrap_pi
from vfc.plant.state import EULER, PITCH, RATE, ROLL, ROTORS, VEL, VX, W1, YAW, P, X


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
    rate: RateGains  # the same rate gains, as update_rates' rate law takes them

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


def _clip(v: float, lim: float) -> float:
    return lim if v > lim else -lim if v < -lim else v


class PIDCascade:
    """Controller state (integrators, previous velocity and rates, rotor filters) and `update`."""

    def __init__(self, gains: PIDGains, x: tuple[float, ...]) -> None:
        self.gains = gains
        self.reset(x)

    @classmethod
    def from_config(cls, cfg: Config, x: tuple[float, ...]) -> PIDCascade:
        return cls(PIDGains.from_config(cfg), x)

    def reset(self, x: tuple[float, ...]) -> None:
        self.vel_i = [0.0, 0.0, 0.0]  # velocity integrators, m/s^2
        self.rate_i = [0.0, 0.0, 0.0]  # rate integrators, rad/s^2
        self.vel_prev = x[VEL]  # for D on the measured acceleration
        self.rate_prev = x[RATE]
        self.w_f = x[ROTORS]  # filtered w_d, rad/s
        self.integ = (0.0, 0.0, 0.0, 0.0)
        self.z = (0.0, 0.0, 0.0, 0.0)
        self.thrust = 0.0
        self.euler_d = x[EULER]  # (phi_d, theta_d, psi_d) asked of the attitude loop, rad
        self.torque_d = (0.0, 0.0, 0.0)
        self.w_d = x[ROTORS]
        self.tau_cmd = (0.0, 0.0, 0.0, 0.0)

    def update(self, x: tuple[float, ...], sp: Setpoint, dt: float) -> tuple[float, float, float, float]:
        g = self.gains
        # Position P -> velocity setpoint, horizontal norm and vertical limited (PX4 PositionControl).
        vs = [g.pos_p[i] * (sp.pos_enu_m[i] - x[X + i]) + sp.vel_enu_mps[i] for i in range(3)]
        h = math.sqrt(vs[0] * vs[0] + vs[1] * vs[1])
        if h > g.vel_max_xy:
            k = g.vel_max_xy / h
            vs[0], vs[1] = vs[0] * k, vs[1] * k
        vs[2] = _clip(vs[2], g.vel_max_z)
        # Velocity PID -> acceleration setpoint; D acts on the measured acceleration.
        acc = [0.0, 0.0, 0.0]
        ev = [0.0, 0.0, 0.0]
        for i in range(3):
            v = x[VX + i]
            ev[i] = vs[i] - v
            dv = (v - self.vel_prev[i]) / dt
            acc[i] = g.vel_p[i] * ev[i] + self.vel_i[i] - g.vel_d[i] * dv + sp.acc_enu_mps2[i]
        self.vel_prev = x[VEL]
        u1 = (acc[0], acc[1], acc[2] + g.gravity)
        thrust, roll_d, pitch_d, limited = invert_thrust(u1, sp.yaw_rad, g.pos)
        if not limited:
            for i in range(3):
                self.vel_i[i] = _clip(self.vel_i[i] + g.vel_i[i] * ev[i] * dt, g.vel_i_max)
        return self.inner(x, thrust, roll_d, pitch_d, sp.yaw_rad, dt)

    def update_attitude(
        self, x: tuple[float, ...], att: AttitudeSetpoint, dt: float
    ) -> tuple[float, float, float, float]:
        """One tick without the position loop: the attitude and collective thrust asked directly."""
        roll_d, pitch_d, yaw_d = att.euler_rad
        return self.inner(x, att.thrust_n, roll_d, pitch_d, yaw_d, dt)

    def inner(
        self, x: tuple[float, ...], thrust: float, roll_d: float, pitch_d: float, yaw_d: float, dt: float
    ) -> tuple[float, float, float, float]:
        """Attitude P -> rate PID, the allocation and the rotor-speed loop, toward (T, phi_d, theta_d,
        psi_d)."""
        g = self.gains
        # Attitude P -> body-rate setpoint (PX4 AttitudeControl), then rate PID (RateControl).
        err = (roll_d - x[ROLL], pitch_d - x[PITCH], wrap_pi(yaw_d - x[YAW]))
        alpha = [0.0, 0.0, 0.0]
        for i in range(3):
            rs = _clip(g.att_p[i] * err[i], g.rate_max)
            r = x[P + i]
            ri, rp, rd = g.rate_i[i], g.rate_p[i], g.rate_d[i]
            alpha[i], self.rate_i[i] = rate_axis(
                rs - r, (r - self.rate_prev[i]) / dt, self.rate_i[i], rp, ri, rd, g.rate_i_max, dt
            )
        jx, jy, jz = g.inertia
        tau_a = (jx * alpha[0], jy * alpha[1], jz * alpha[2])
        return self.drive(x, thrust, tau_a, (roll_d, pitch_d, yaw_d), dt)

    def update_rates(
        self, x: tuple[float, ...], rsp: RateSetpoint, dt: float
    ) -> tuple[float, float, float, float]:
        """One tick of the body-rate law (vfc.control.rate, the rate PID of inner without the attitude P)
        toward body rates and a collective thrust, then the allocation and rotor loop."""
        tau_a, integ = rate_law(rsp.rate_body_rads, x[RATE], self.rate_prev, self.rate_i, self.gains.rate, dt)
        self.rate_i = list(integ)
        e = x[EULER]
        return self.drive(x, rsp.thrust_n, tau_a, (e[0], e[1], e[2]), dt)

    def drive(
        self,
        x: tuple[float, ...],
        thrust: float,
        tau_a: tuple[float, float, float],
        euler_d: tuple[float, float, float],
        dt: float,
    ) -> tuple[float, float, float, float]:
        """The same allocation and rotor-speed loop as the NFTSM cascade, toward (T, tau_a); euler_d is
        reported as the attitude asked."""
        g = self.gains
        self.rate_prev = x[RATE]
        alloc = allocate_clip if g.clip else allocate
        w_d = alloc(thrust, tau_a[0], tau_a[1], tau_a[2], g.alloc)
        k = g.rotor_k if dt == g.dt else 1.0 - math.exp(-dt / g.rotor_tau)
        wf, integ, z = list(self.w_f), list(self.integ), list(self.z)
        tau = [0.0, 0.0, 0.0, 0.0]
        for i in range(4):
            wf[i], d = first_order(wf[i], w_d[i], g.rotor_tau, k)
            if not g.feedforward:
                d = 0.0
            tau[i], integ[i], z[i] = rotor_law(x[W1 + i], wf[i], d, integ[i], z[i], g.rot, dt)
        self.w_f, self.integ, self.z = tuple(wf), tuple(integ), tuple(z)
        self.thrust = thrust
        self.euler_d = euler_d
        self.torque_d = tau_a
        self.w_d = w_d
        self.tau_cmd = (tau[0], tau[1], tau[2], tau[3])
        return self.tau_cmd
