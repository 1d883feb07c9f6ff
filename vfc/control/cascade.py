"""The three-loop cascade of the paper: position -> thrust/attitude inversion -> attitude -> allocation
-> rotor speed loop. Holds only the controllers' own states (adaptive estimates, filters, observers);
the laws themselves are the pure functions of the sibling modules.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from vfc.config import Config
from vfc.control.allocation import Allocation, allocate
from vfc.control.attitude import AttitudeGains, attitude_law
from vfc.control.filters import first_order, second_order, wrap_pi
from vfc.control.position import PositionGains, adapt, invert_thrust, position_law
from vfc.control.rotor import RotorGains, rotor_law
from vfc.control.setpoint import Setpoint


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
        )


class Cascade:
    """Controller state plus one `update` per base tick; all three loops run every tick."""

    def __init__(self, gains: Gains, x: tuple[float, ...]) -> None:
        self.gains = gains
        self.reset(x)

    def reset(self, x: tuple[float, ...]) -> None:
        """Zero the estimates and start the filters at the current attitude and rotor speeds."""
        self.d1 = (0.0, 0.0, 0.0)  # d_hat_1, m/s^2
        self.d2 = (0.0, 0.0, 0.0)  # d_hat_2, rad/s^2
        self.att_x = [x[6], x[7], x[8]]  # filtered Phi_d
        self.att_v = [0.0, 0.0, 0.0]  # filtered Phi_d'
        self.att_a = [0.0, 0.0, 0.0]  # filtered Phi_d''
        self.w_f = [x[12], x[13], x[14], x[15]]  # filtered w_d
        self.integ = [0.0, 0.0, 0.0, 0.0]
        self.z = [0.0, 0.0, 0.0, 0.0]
        self.thrust = 0.0  # T, N
        self.euler_d = (x[6], x[7], x[8])  # unfiltered (phi_d, theta_d, psi_d), rad
        self.torque_d = (0.0, 0.0, 0.0)  # tau_a asked of the allocation, N m
        self.w_d = (x[12], x[13], x[14], x[15])  # rotor speed setpoints, rad/s
        self.tau_cmd = (0.0, 0.0, 0.0, 0.0)  # commanded motor torques, N m

    def update(self, x: tuple[float, ...], sp: Setpoint, dt: float) -> tuple[float, float, float, float]:
        """One tick of all three loops; returns the commanded motor torques tau_i (before sat)."""
        g = self.gains
        pos, vel = (x[0], x[1], x[2]), (x[3], x[4], x[5])
        euler, rate, rotor = (x[6], x[7], x[8]), (x[9], x[10], x[11]), (x[12], x[13], x[14], x[15])
        # Position loop (paper: u_1 law, d_hat_1' = r_1 s_1), then u1 -> (T, phi_d, theta_d).
        u1, s1 = position_law(pos, vel, sp.pos_enu_m, sp.vel_enu_mps, sp.acc_enu_mps2, self.d1, g.pos)
        thrust, roll_d, pitch_d, limited = invert_thrust(u1, sp.yaw_rad, g.pos)
        if not (limited and g.pos.antiwindup):
            self.d1 = adapt(self.d1, s1, g.pos.r, dt)
        # Command filter: Phi_d, Phi_d', Phi_d'' for the attitude feed-forward (PAPER-NOTES 7).
        target = (roll_d, pitch_d, self.att_x[2] + wrap_pi(sp.yaw_rad - self.att_x[2]))
        ax, av, aa = self.att_x, self.att_v, self.att_a
        for i in range(3):
            ax[i], av[i], aa[i] = second_order(ax[i], av[i], target[i], g.att_wn, g.att_zeta, dt)
        tau_a, s2 = attitude_law(euler, rate, rotor, ax, av, aa, self.d2, g.att)
        self.d2 = adapt(self.d2, s2, g.att.r, dt)
        # Allocation (inverse mixer) and the rotor speed loop with its observer.
        w_d = allocate(thrust, tau_a[0], tau_a[1], tau_a[2], g.alloc)
        wf, integ, z = self.w_f, self.integ, self.z
        tau = [0.0, 0.0, 0.0, 0.0]
        for i in range(4):
            wf[i], dw = first_order(wf[i], w_d[i], g.rotor_tau, dt)
            tau[i], integ[i], z[i] = rotor_law(rotor[i], wf[i], dw, integ[i], z[i], g.rot, dt)
        self.thrust = thrust
        self.euler_d = (roll_d, pitch_d, sp.yaw_rad)
        self.torque_d = tau_a
        self.w_d = w_d
        self.tau_cmd = (tau[0], tau[1], tau[2], tau[3])
        return self.tau_cmd


def finite(values: tuple[float, ...]) -> bool:
    """True when every value is a finite float (the shell's gate before anything reaches the plant)."""
    return all(math.isfinite(v) for v in values)
