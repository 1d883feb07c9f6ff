"""The three-loop cascade of the paper: position -> thrust/attitude inversion -> attitude -> allocation
-> rotor speed loop. Holds only the controllers' own states (adaptive estimates, filters, observers);
the laws themselves are the pure functions of the sibling modules.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

from vfc.choices import AllocationKind
from vfc.config import Config
from vfc.control.allocation import Allocation, allocate, allocate_clip
from vfc.control.attitude import AttitudeGains, attitude_law
from vfc.control.filters import first_order, second_order
from vfc.control.position import PositionGains, adapt, invert_thrust, position_law
from vfc.control.rate import RateGains, rate_law
from vfc.control.rotor import RotorGains, rotor_law
from vfc.control.setpoint import AttitudeSetpoint, RateSetpoint, Setpoint
from vfc.numeric import wrap_pi
from vfc.plant.state import EULER, POS, RATE, ROTORS, VEL


@dataclass(frozen=True, slots=True)
class Gains:
    """Everything the cascade needs, derived once from a Config (rebuilt on a parameter change)."""

    pos: PositionGains
    att: AttitudeGains
    rot: RotorGains
    alloc: Allocation
    att_wn: float
    att_zeta: float
    rotor_tau: float
    dt: float  # the base tick these gains were built for, s
    rotor_k: float  # 1 - exp(-dt / rotor_tau), the omega_d filter's discrete gain at dt
    feedforward: bool  # pass the filters' derivatives on (False: zero, for the study of gap 7)
    allocate: Callable[..., tuple[float, float, float, float]]  # allocate or allocate_clip (gap 8)
    rate: RateGains  # the body-rate loop of update_rates (vfc.control.rate; not the paper's)

    def filter_gain(self, dt: float) -> float:
        """The omega_d filter's discrete gain for this dt (precomputed for the configured tick)."""
        return self.rotor_k if dt == self.dt else 1.0 - math.exp(-dt / self.rotor_tau)

    @classmethod
    def from_config(cls, cfg: Config) -> Gains:
        c = cfg.control
        return cls(
            PositionGains.from_config(cfg),
            AttitudeGains.from_config(cfg),
            RotorGains.from_config(cfg),
            Allocation.from_config(cfg),
            c.att_filter_wn,
            c.att_filter_zeta,
            c.rotor_filter_tau,
            cfg.sim.dt,
            1.0 - math.exp(-cfg.sim.dt / c.rotor_filter_tau),
            c.feedforward,
            allocate if c.allocation == AllocationKind.PRIORITY else allocate_clip,
            RateGains.from_config(cfg),
        )


_ZERO3 = (0.0, 0.0, 0.0)


class Cascade:
    """Controller state plus one `update` per base tick; all three loops run every tick."""

    def __init__(self, gains: Gains, x: tuple[float, ...]) -> None:
        self.gains = gains
        self.reset(x)

    def reset(self, x: tuple[float, ...]) -> None:
        """Zero the estimates and start the filters at the current attitude and rotor speeds."""
        self.d1 = (0.0, 0.0, 0.0)  # d_hat_1, m/s^2
        self.d2 = (0.0, 0.0, 0.0)  # d_hat_2, rad/s^2
        self.att_x = x[EULER]  # filtered Phi_d
        self.att_v = (0.0, 0.0, 0.0)  # filtered Phi_d'
        self.att_a = (0.0, 0.0, 0.0)  # filtered Phi_d''
        self.w_f = x[ROTORS]  # filtered w_d, rad/s
        self.integ = (0.0, 0.0, 0.0, 0.0)  # int e of each rotor loop, rad
        self.z = (0.0, 0.0, 0.0, 0.0)  # observer states z_i, rad/s
        self.thrust = 0.0  # T, N
        self.euler_d = x[EULER]  # unfiltered (phi_d, theta_d, psi_d), rad
        self.torque_d = (0.0, 0.0, 0.0)  # tau_a asked of the allocation, N m
        self.w_d = x[ROTORS]  # rotor speed setpoints, rad/s
        self.tau_cmd = (0.0, 0.0, 0.0, 0.0)  # commanded motor torques, N m
        self.rate_i = (0.0, 0.0, 0.0)  # the rate law's integrals (update_rates only), rad/s^2
        self.rate_prev = x[RATE]  # body rates one tick ago, rad/s

    def update(self, x: tuple[float, ...], sp: Setpoint, dt: float) -> tuple[float, float, float, float]:
        """One tick of all three loops; returns the commanded motor torques tau_i (before sat)."""
        g = self.gains
        gp = g.pos
        # Position loop (paper: u_1 law, d_hat_1' = r_1 s_1), then u1 -> (T, phi_d, theta_d).
        u1, s1 = position_law(x[POS], x[VEL], sp.pos_enu_m, sp.vel_enu_mps, sp.acc_enu_mps2, self.d1, gp)
        thrust, roll_d, pitch_d, limited = invert_thrust(u1, sp.yaw_rad, gp)
        if not (limited and gp.antiwindup):
            self.d1 = adapt(self.d1, s1, gp.axes, dt)
        return self.inner(x, thrust, roll_d, pitch_d, sp.yaw_rad, dt)

    def update_attitude(
        self, x: tuple[float, ...], att: AttitudeSetpoint, dt: float
    ) -> tuple[float, float, float, float]:
        """One tick without the position loop: the attitude and collective thrust asked directly (manual
        modes, SET_ATTITUDE_TARGET); d_hat_1 is held."""
        roll_d, pitch_d, yaw_d = att.euler_rad
        return self.inner(x, att.thrust_n, roll_d, pitch_d, yaw_d, dt)

    def update_rates(
        self, x: tuple[float, ...], rsp: RateSetpoint, dt: float
    ) -> tuple[float, float, float, float]:
        """One tick of the body-rate law (vfc.control.rate; the paper has none) toward body rates and a
        collective thrust, then the allocation and rotor loop; the attitude command filter restarts at
        the measured attitude (a later attitude or position command starts from there), d_hat held."""
        tau_a, integ = rate_law(rsp.rate_body_rads, x[RATE], self.rate_prev, self.rate_i, self.gains.rate, dt)
        e = x[EULER]
        self.att_x, self.att_v, self.att_a = e, _ZERO3, _ZERO3
        return self.drive(x, rsp.thrust_n, tau_a, (e[0], e[1], e[2]), dt, integ)

    def inner(
        self, x: tuple[float, ...], thrust: float, roll_d: float, pitch_d: float, yaw_d: float, dt: float
    ) -> tuple[float, float, float, float]:
        """The attitude loop (command filter, NFTSM attitude law, d_hat_2' = r_2 s_2), the allocation
        and the rotor-speed loop, toward (T, phi_d, theta_d, psi_d)."""
        g = self.gains
        # Command filter: Phi_d, Phi_d', Phi_d'' for the attitude feed-forward (PAPER-NOTES 7).
        wn, zeta = g.att_wn, g.att_zeta
        af, av = self.att_x, self.att_v  # filtered Phi_d, Phi_d'
        yaw_t = af[2] + wrap_pi(yaw_d - af[2])
        ax0, av0, aa0 = second_order(af[0], av[0], roll_d, wn, zeta, dt)
        ax1, av1, aa1 = second_order(af[1], av[1], pitch_d, wn, zeta, dt)
        ax2, av2, aa2 = second_order(af[2], av[2], yaw_t, wn, zeta, dt)
        self.att_x, self.att_v, self.att_a = (ax0, ax1, ax2), (av0, av1, av2), (aa0, aa1, aa2)
        rotor = x[ROTORS]
        ff = g.feedforward
        dref, ddref = (self.att_v, self.att_a) if ff else (_ZERO3, _ZERO3)
        tau_a, s2 = attitude_law(x[EULER], x[RATE], rotor, self.att_x, dref, ddref, self.d2, g.att)
        self.d2 = adapt(self.d2, s2, g.att.axes, dt)
        return self.drive(x, thrust, tau_a, (roll_d, pitch_d, yaw_d), dt)

    def drive(
        self,
        x: tuple[float, ...],
        thrust: float,
        tau_a: tuple[float, float, float],
        euler_d: tuple[float, float, float],
        dt: float,
        rate_i: tuple[float, float, float] = _ZERO3,
    ) -> tuple[float, float, float, float]:
        """Allocation (inverse mixer) and the rotor speed loop with its observer, toward (T, tau_a);
        euler_d is reported as the attitude asked, rate_i kept as the rate law's integrals."""
        g = self.gains
        ff = g.feedforward
        w_d = g.allocate(thrust, tau_a[0], tau_a[1], tau_a[2], g.alloc)
        wf, integ, z = self.w_f, self.integ, self.z
        k = g.rotor_k if dt == g.dt else g.filter_gain(dt)
        tf, rg = g.rotor_tau, g.rot
        w1, w2, w3, w4 = x[ROTORS]
        f1, d1 = first_order(wf[0], w_d[0], tf, k)
        f2, d2 = first_order(wf[1], w_d[1], tf, k)
        f3, d3 = first_order(wf[2], w_d[2], tf, k)
        f4, d4 = first_order(wf[3], w_d[3], tf, k)
        if not ff:
            d1 = d2 = d3 = d4 = 0.0
        c1, i1, z1 = rotor_law(w1, f1, d1, integ[0], z[0], rg, dt)
        c2, i2, z2 = rotor_law(w2, f2, d2, integ[1], z[1], rg, dt)
        c3, i3, z3 = rotor_law(w3, f3, d3, integ[2], z[2], rg, dt)
        c4, i4, z4 = rotor_law(w4, f4, d4, integ[3], z[3], rg, dt)
        self.w_f, self.integ, self.z = (f1, f2, f3, f4), (i1, i2, i3, i4), (z1, z2, z3, z4)
        tau = (c1, c2, c3, c4)
        self.thrust = thrust
        self.euler_d = euler_d
        self.rate_i, self.rate_prev = rate_i, x[RATE]
        self.torque_d = tau_a
        self.w_d = w_d
        self.tau_cmd = tau
        return self.tau_cmd
