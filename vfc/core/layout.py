"""Named layouts of the float vectors the compiled core works on.

A gains vector is the packed frozen dataclasses of vfc.control (each block's fields at the indices its
module names, e.g. nftsm.AX_*, position.P_*), behind a header; the controller state, the setpoint, the
plant constants and the flight status are vectors indexed by the constants below. `flat` packs a frozen
dataclass field by field (tuples and nested dataclasses inline, bools as 0.0/1.0).
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np

_NAMES: dict[type, tuple[str, ...]] = {}  # a dataclass's field names, in order


def flat(obj: Any) -> list[float]:
    """The values of a frozen dataclass (or tuple, or number) in field order, as floats."""
    if isinstance(obj, (float, int)):  # (bool is an int)
        return [float(obj)]
    if isinstance(obj, tuple):
        return [v for item in obj for v in flat(item)]
    names = _NAMES.get(type(obj))
    if names is None:
        names = _NAMES[type(obj)] = tuple(f.name for f in dataclasses.fields(obj))
    return [v for name in names for v in flat(getattr(obj, name))]


class Packed:
    """Mixin of the gains dataclasses: `packed()` is the block a compiled law reads at offset 0."""

    __slots__ = ()

    def packed(self) -> np.ndarray:
        return np.array(flat(self))


def offsets(obj: Any) -> dict[str, int]:
    """Field name -> index of its first value in flat(obj) (for the layout tests)."""
    out, i = {}, 0
    for f in dataclasses.fields(obj):
        out[f.name] = i
        i += len(flat(getattr(obj, f.name)))
    return out


# ---- the blocks: each frozen dataclass's fields, in its field order (tests/test_core.py checks) -----
# nftsm.Axis: one NFTSM axis
AX_ALPHA, AX_GAMMA, AX_XI, AX_MU, AX_R, AX_BETA, AX_P, AX_ES, AX_K1, AX_K2 = range(10)
AXIS_SIZE = 10
# position.PositionGains: three axes (x, y, z) then the inversion's limits and model terms
P_AXES = 0
P_MASS, P_GRAVITY, P_CD_OVER_M, P_TILT_MAX, P_TAN_TILT, P_AZ_MIN, P_ACC_MAX, P_ANTIWINDUP = range(30, 38)
P_SIZE = 38
# attitude.AttitudeGains: three axes (roll, pitch, yaw), J, j_r, the kinematics
A_AXES = 0
A_INERTIA = 30  # J_x, J_y, J_z
A_JX, A_JY, A_JZ, A_JR, A_EXACT = range(30, 35)
A_SIZE = 35
# rotor.RotorGains
R_KAPPA, R_EPS, R_K, R_C_GAIN, R_JR, R_KM, R_CV, R_TAU_H, R_TAU_B, R_BLAYER, R_ANTIWINDUP = range(11)
R_SIZE = 11
# allocation.Allocation
AL_INV_4B, AL_INV_2LB, AL_INV_4KM, AL_WSQ_MAX = range(4)
AL_SIZE = 4
# pid.PIDGains's own gains (x, y, z or roll, pitch, yaw triples)
PID_POS_P = 0
PID_VEL_MAX_XY, PID_VEL_MAX_Z = 3, 4
PID_VEL_P, PID_VEL_I, PID_VEL_D = 5, 8, 11
PID_VEL_I_MAX = 14
PID_ATT_P = 15
PID_RATE_MAX = 18
PID_RATE_P, PID_RATE_I, PID_RATE_D = 19, 22, 25
PID_RATE_I_MAX = 28
PID_INERTIA = 29
PID_GRAVITY = 32
PID_SIZE = 33
# rate.RateGains: the body-rate law of update_rates (both controllers)
RG_KP, RG_KI, RG_KD, RG_I_MAX, RG_INERTIA = 0, 3, 6, 9, 10
RG_SIZE = 13

# ---- gains vector: header, then the blocks ------------------------------------------------------------
KIND_NFTSM, KIND_PID = 0.0, 1.0
# Header: which controller, the tick the gains were built for, the command filters, the options.
G_KIND, G_DT, G_ROTOR_TAU, G_ROTOR_K, G_FF, G_CLIP, G_ATT_WN, G_ATT_ZETA = range(8)
G_POS = 8  # position.PositionGains (both controllers: the thrust inversion)
G_ATT = G_POS + P_SIZE  # attitude.AttitudeGains (NFTSM)
G_ROT = G_ATT + A_SIZE  # rotor.RotorGains (both)
G_ALLOC = G_ROT + R_SIZE  # allocation.Allocation (both)
G_PID = G_ALLOC + AL_SIZE  # pid.PIDGains's own gains (PID)
G_RATE = G_PID + PID_SIZE  # rate.RateGains (both: body-rate setpoints)
G_SIZE = G_RATE + RG_SIZE


def gains_vector(
    kind: float, header: tuple[float, ...], pos=None, att=None, rot=None, alloc=None, pid=None, rate=None
):
    """One packed gains vector (G_SIZE floats); a block not given is zeros."""
    g = np.zeros(G_SIZE)
    g[G_KIND] = kind
    g[G_DT : G_DT + len(header)] = header
    blocks = ((G_POS, pos, P_SIZE), (G_ATT, att, A_SIZE), (G_ROT, rot, R_SIZE), (G_ALLOC, alloc, AL_SIZE),
              (G_PID, pid, PID_SIZE), (G_RATE, rate, RG_SIZE))  # fmt: skip
    for at, block, size in blocks:
        if block is not None:
            values = flat(block)
            if len(values) != size:
                raise ValueError(f"{type(block).__name__}: {len(values)} values, layout says {size}")
            g[at : at + size] = values
    return g


# ---- setpoint vector: Setpoint's fields ------------------------------------------------------------
SP_POS, SP_VEL, SP_ACC, SP_YAW = 0, 3, 6, 9  # P_d (3), P_d' (3), P_d'' (3), psi_d
# AttitudeSetpoint (phi_d, theta_d at SP_ROLL, SP_PITCH, psi_d at SP_YAW, T) and RateSetpoint (p, q, r, T)
SP_ROLL, SP_PITCH, SP_THRUST, SP_RATE = 10, 11, 12, 13  # rad, rad, N, rad/s (3)
SP_SIZE = 16


def pack_setpoint(s: np.ndarray, sp: Any) -> None:
    """A vfc.control.setpoint.Setpoint into setpoint vector s (SP_POS, SP_VEL, SP_ACC, SP_YAW)."""
    s[SP_POS : SP_POS + 3] = sp.pos_enu_m
    s[SP_VEL : SP_VEL + 3] = sp.vel_enu_mps
    s[SP_ACC : SP_ACC + 3] = sp.acc_enu_mps2
    s[SP_YAW] = sp.yaw_rad


def pack_inner(s: np.ndarray, att: Any) -> None:
    """An AttitudeSetpoint (SP_ROLL, SP_PITCH, SP_YAW) or a RateSetpoint (SP_RATE), and its thrust
    (SP_THRUST), into setpoint vector s."""
    rates = getattr(att, "rate_body_rads", None)
    if rates is not None:
        s[SP_RATE : SP_RATE + 3] = rates
    else:
        s[SP_ROLL], s[SP_PITCH], s[SP_YAW] = att.euler_rad
    s[SP_THRUST] = att.thrust_n


# ---- controller state vector ------------------------------------------------------------------------
# Shared by both controllers (the rotor-speed loop, handed over on a swap) and their outputs:
C_WF = 0  # filtered w_d, rad/s (4)
C_INTEG = 4  # int e of each rotor loop, rad (4)
C_Z = 8  # observer states z_i, rad/s (4)
C_THRUST = 12  # T asked, N
C_EULER_D = 13  # (phi_d, theta_d, psi_d) asked, rad (3)
C_TORQUE_D = 16  # tau_a asked of the allocation, N m (3)
C_WD = 19  # rotor speed setpoints, rad/s (4)
C_TAU = 23  # commanded motor torques, N m (4)
# NFTSM cascade:
C_D1 = 27  # d_hat_1, m/s^2 (3)
C_D2 = 30  # d_hat_2, rad/s^2 (3)
C_ATT_X = 33  # filtered Phi_d (3)
C_ATT_V = 36  # filtered Phi_d' (3)
C_ATT_A = 39  # filtered Phi_d'' (3)
# PID baseline:
C_VEL_I = 42  # velocity integrators, m/s^2 (3)
C_RATE_I = 45  # rate integrators, rad/s^2 (3)
C_VEL_PREV = 48  # the previous tick's velocity (3)
C_RATE_PREV = 51  # the previous tick's body rates (3)
C_SIZE = 54

# ---- plant constants vector: Table 1 pre-divided, the held disturbance, the torque bounds ----------
# The derivative's constants (dynamics.plant_constants: as the paper's model divides them once)
(K_BM, K_CDM, K_G, K_JYZ, K_JZX, K_JXY, K_GX, K_GY, K_LX, K_LY, K_KZ, K_DAX, K_DAY, K_DAZ, K_DTX, K_DTY,
 K_DTZ, K_KMJ, K_CVJ, K_WX, K_WY, K_WZ) = range(22)  # fmt: skip
# The step's: torque bounds, 1 / j_r, the rotor disturbances d_i (4), ground contact on?
K_TAU_B, K_TAU_H, K_INV_JR, K_ROTOR_D, K_GROUND = 22, 23, 24, 25, 29
K_SIZE = 30
# plant_step's result bits
STEP_LOST, STEP_ON_GROUND, STEP_NONFINITE = 1, 2, 4

# ---- one vehicle's flight status (the drivers' bookkeeping around the plant) ---------------------------
S_LOST_AT, S_T, S_BAD, S_ON_GROUND = range(4)  # s (NaN: flying), plant time s, NaN commands held, 0/1
S_SIZE = 4
# ---- a telemetry row: vfc.sim.COLUMNS, then the attitude the controller asked ---------------------------
ROW_T, ROW_POS, ROW_GOAL, ROW_EULER, ROW_YAW_D, ROW_W, ROW_TAU_CMD, ROW_TAU = 0, 1, 4, 7, 10, 11, 15, 19
ROW_EULER_D = 23
ROW_SIZE = 26
# ---- a vehicle's goal (the scenario's setpoint the rows report) ----------------------------------------
GOAL_SIZE = 4  # x_d, y_d, z_d (m), yaw_d (rad)
# ---- a vehicle's Table 3 scoring state (vfc.core.scoring: vfc.metrics' definitions, row by row) --------
M_TARGET, M_PULSE, M_TAU_H, M_TAU_B = 0, 4, 5, 6  # set before the flight: x_d, y_d, z_d, yaw_d; s; N m; N m
M_ROWS = 7  # rows scored
M_STEP, M_BAND, M_SIGN = 8, 12, 16  # target - first row, 2 % of |step|, its sign (4 each)
M_LOST_LIMIT = 20  # (start-to-setpoint distance + LOST_DISTANCE_M)^2, m^2
M_PRE = 21  # rows before the pulse
M_LAST_PRE1, M_LAST_POST1 = 22, 26  # last row outside the band before / after the pulse, + 1 (0: none) (4)
M_OVER = 30  # largest (y - target) sign before the pulse (4)
M_LAST_FAR1 = 34  # last row farther than ARRIVE_M from the target, + 1 (0: none)
M_MIN_COS, M_LOST_AT = 35, 36  # min cos(roll) cos(pitch); first row's time control was lost, s (NaN: never)
M_SAT, M_SAT_LAST = 37, 38  # rows with a command outside [tau_b, tau_h]; the newest row's 0/1
M_PEAK_CMD, M_MIN_CMD, M_PEAK_APP, M_MIN_APP = 39, 40, 41, 42  # torque extremes over the rotors, N m
M_SIZE = 43
