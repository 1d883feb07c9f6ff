"""The three-loop cascade of the paper: position -> thrust/attitude inversion -> attitude -> allocation
-> rotor speed loop. `nftsm_tick` is one compiled tick of all three loops over the packed gains and the
controller state vector (vfc.core.layout); the laws themselves are the sibling modules' functions.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from vfc.choices import AllocationKind
from vfc.config import Config
from vfc.control.allocation import Allocation, allocate, allocate_clip
from vfc.control.attitude import AttitudeGains, attitude_law, wrap_pi_c
from vfc.control.controller import CompiledController
from vfc.control.filters import first_order, second_order
from vfc.control.position import PositionGains, adapt, invert_thrust, position_law
from vfc.control.rate import RateGains, rate_law
from vfc.control.rotor import RotorGains, rotor_law
from vfc.core.layout import (
    A_AXES,
    C_ATT_A,
    C_ATT_V,
    C_ATT_X,
    C_D1,
    C_D2,
    C_EULER_D,
    C_INTEG,
    C_RATE_I,
    C_RATE_PREV,
    C_TAU,
    C_THRUST,
    C_TORQUE_D,
    C_WD,
    C_WF,
    C_Z,
    G_ALLOC,
    G_ATT,
    G_ATT_WN,
    G_ATT_ZETA,
    G_CLIP,
    G_DT,
    G_FF,
    G_POS,
    G_RATE,
    G_ROT,
    G_ROTOR_K,
    G_ROTOR_TAU,
    KIND_NFTSM,
    P_ANTIWINDUP,
    P_AXES,
    SP_ACC,
    SP_PITCH,
    SP_POS,
    SP_ROLL,
    SP_THRUST,
    SP_VEL,
    SP_YAW,
    gains_vector,
)  # fmt: skip
from vfc.jit import jit
from vfc.plant.state import PITCH, ROLL, VX, VY, VZ, W1, W2, W3, W4, YAW, P, Q, R, X, Y, Z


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
    clip: bool  # allocate_clip instead of allocate (torque priority) (gap 8)
    rate: RateGains  # the body-rate law of update_rates (vfc.control.rate; not the paper's)

    def packed(self):
        """The gains vector nftsm_tick reads (vfc.core.layout)."""
        header = (
            self.dt,
            self.rotor_tau,
            self.rotor_k,
            self.feedforward,
            self.clip,
            self.att_wn,
            self.att_zeta,
        )
        return gains_vector(KIND_NFTSM, header, self.pos, self.att, self.rot, self.alloc, rate=self.rate)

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
            c.allocation == AllocationKind.CLIP,
            RateGains.from_config(cfg),
        )


@jit
def rotor_loops(x, thrust: float, t1: float, t2: float, t3: float, c, g, dt: float) -> None:
    """Allocation (inverse mixer) and the four rotor speed loops with their observers, both controllers'
    last stage: w_d from (T, tau_a), filtered (w_d' fed forward unless CTL_FF is off), tau_i into c."""
    if g[G_CLIP] != 0.0:
        w1d, w2d, w3d, w4d = allocate_clip(thrust, t1, t2, t3, g, G_ALLOC)
    else:
        w1d, w2d, w3d, w4d = allocate(thrust, t1, t2, t3, g, G_ALLOC)
    tf = g[G_ROTOR_TAU]
    k = g[G_ROTOR_K] if dt == g[G_DT] else 1.0 - math.exp(-dt / tf)
    f1, d1 = first_order(c[C_WF], w1d, tf, k)
    f2, d2 = first_order(c[C_WF + 1], w2d, tf, k)
    f3, d3 = first_order(c[C_WF + 2], w3d, tf, k)
    f4, d4 = first_order(c[C_WF + 3], w4d, tf, k)
    if g[G_FF] == 0.0:
        d1 = d2 = d3 = d4 = 0.0
    i, z = C_INTEG, C_Z
    c1, c[i], c[z] = rotor_law(x[W1], f1, d1, c[i], c[z], g, G_ROT, dt)
    c2, c[i + 1], c[z + 1] = rotor_law(x[W2], f2, d2, c[i + 1], c[z + 1], g, G_ROT, dt)
    c3, c[i + 2], c[z + 2] = rotor_law(x[W3], f3, d3, c[i + 2], c[z + 2], g, G_ROT, dt)
    c4, c[i + 3], c[z + 3] = rotor_law(x[W4], f4, d4, c[i + 3], c[z + 3], g, G_ROT, dt)
    c[C_WF], c[C_WF + 1], c[C_WF + 2], c[C_WF + 3] = f1, f2, f3, f4
    c[C_WD], c[C_WD + 1], c[C_WD + 2], c[C_WD + 3] = w1d, w2d, w3d, w4d
    c[C_TAU], c[C_TAU + 1], c[C_TAU + 2], c[C_TAU + 3] = c1, c2, c3, c4
    c[C_THRUST] = thrust
    c[C_TORQUE_D], c[C_TORQUE_D + 1], c[C_TORQUE_D + 2] = t1, t2, t3


@jit
def nftsm_tick(x, sp, c, g, dt: float) -> None:
    """One tick of all three loops at state x (vfc.plant.state) toward setpoint sp (layout SP_*);
    updates the controller state c (layout C_*), the commanded motor torques (before sat) at C_TAU."""
    # Position loop (paper: u_1 law, d_hat_1' = r_1 s_1), then u1 -> (T, phi_d, theta_d).
    pos, vel = (x[X], x[Y], x[Z]), (x[VX], x[VY], x[VZ])
    yaw = sp[SP_YAW]
    d1 = (c[C_D1], c[C_D1 + 1], c[C_D1 + 2])
    pd = (sp[SP_POS], sp[SP_POS + 1], sp[SP_POS + 2])
    vd = (sp[SP_VEL], sp[SP_VEL + 1], sp[SP_VEL + 2])
    ad = (sp[SP_ACC], sp[SP_ACC + 1], sp[SP_ACC + 2])
    u1, s1 = position_law(pos, vel, pd, vd, ad, d1, g, G_POS)
    thrust, roll_d, pitch_d, limited = invert_thrust(u1, yaw, g, G_POS)
    if not (limited and g[G_POS + P_ANTIWINDUP] != 0.0):
        c[C_D1], c[C_D1 + 1], c[C_D1 + 2] = adapt(d1, s1, g, G_POS + P_AXES, dt)
    nftsm_inner(x, thrust, roll_d, pitch_d, yaw, c, g, dt)


@jit
def nftsm_attitude_tick(x, sp, c, g, dt: float) -> None:
    """One tick without the position loop toward the attitude and collective thrust of sp (SP_ROLL,
    SP_PITCH, SP_YAW, SP_THRUST: the manual modes, SET_ATTITUDE_TARGET); d_hat_1 is held."""
    nftsm_inner(x, sp[SP_THRUST], sp[SP_ROLL], sp[SP_PITCH], sp[SP_YAW], c, g, dt)


@jit
def nftsm_inner(x, thrust: float, roll_d: float, pitch_d: float, yaw: float, c, g, dt: float) -> None:
    """The attitude loop (command filter, NFTSM attitude law, d_hat_2' = r_2 s_2), the allocation and
    the rotor-speed loop toward (T, phi_d, theta_d, psi_d)."""
    # Command filter: Phi_d, Phi_d', Phi_d'' for the attitude feed-forward (PAPER-NOTES 7).
    wn, zeta = g[G_ATT_WN], g[G_ATT_ZETA]
    ax, av = C_ATT_X, C_ATT_V
    yaw_t = c[ax + 2] + wrap_pi_c(yaw - c[ax + 2])
    ax0, av0, aa0 = second_order(c[ax], c[av], roll_d, wn, zeta, dt)
    ax1, av1, aa1 = second_order(c[ax + 1], c[av + 1], pitch_d, wn, zeta, dt)
    ax2, av2, aa2 = second_order(c[ax + 2], c[av + 2], yaw_t, wn, zeta, dt)
    c[ax], c[ax + 1], c[ax + 2] = ax0, ax1, ax2
    c[av], c[av + 1], c[av + 2] = av0, av1, av2
    c[C_ATT_A], c[C_ATT_A + 1], c[C_ATT_A + 2] = aa0, aa1, aa2
    rotor = (x[W1], x[W2], x[W3], x[W4])
    if g[G_FF] != 0.0:
        dref, ddref = (av0, av1, av2), (aa0, aa1, aa2)
    else:
        dref = ddref = (0.0, 0.0, 0.0)
    d2 = (c[C_D2], c[C_D2 + 1], c[C_D2 + 2])
    euler, rate = (x[ROLL], x[PITCH], x[YAW]), (x[P], x[Q], x[R])
    tau_a, s2 = attitude_law(euler, rate, rotor, (ax0, ax1, ax2), dref, ddref, d2, g, G_ATT)
    c[C_D2], c[C_D2 + 1], c[C_D2 + 2] = adapt(d2, s2, g, G_ATT + A_AXES, dt)
    rotor_loops(x, thrust, tau_a[0], tau_a[1], tau_a[2], c, g, dt)
    c[C_EULER_D], c[C_EULER_D + 1], c[C_EULER_D + 2] = roll_d, pitch_d, yaw
    for i in range(3):  # a switch to body rates starts the rate law fresh from here
        c[C_RATE_I + i] = 0.0
        c[C_RATE_PREV + i] = x[P + i]


@jit
def rates_tick(x, sp, c, g, dt: float) -> None:
    """Both controllers: one tick of the body-rate law (vfc.control.rate; the paper has none) toward
    the body rates and collective thrust of sp (SP_RATE, SP_THRUST), then the allocation and rotor loop.
    The attitude command filter restarts at the measured attitude (a later attitude or position command
    starts from there), the estimates are held, the attitude asked reads as the one measured."""
    t1, t2, t3 = rate_law(x, sp, c, g, G_RATE, dt)
    for i in range(3):
        c[C_ATT_X + i] = x[ROLL + i]
        c[C_ATT_V + i] = 0.0
        c[C_ATT_A + i] = 0.0
    rotor_loops(x, sp[SP_THRUST], t1, t2, t3, c, g, dt)
    c[C_EULER_D], c[C_EULER_D + 1], c[C_EULER_D + 2] = x[ROLL], x[PITCH], x[YAW]


class Cascade(CompiledController):
    """The NFTSM cascade's state plus one `update` per base tick; all three loops run every tick."""

    _tick = staticmethod(nftsm_tick)
    _att_tick = staticmethod(nftsm_attitude_tick)
    _rate_tick = staticmethod(rates_tick)

    def _reset_own(self, x) -> None:
        """d_hat_1 = d_hat_2 = 0; the attitude filter starts at the current attitude, at rest."""
        c = self.c
        c[C_ATT_X : C_ATT_X + 3] = x[ROLL : YAW + 1]
