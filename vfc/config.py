"""Configuration: the parameter table (single source) and the TOML loader that validates against it.

Every parameter is declared once, as a field of a frozen section dataclass with its range, unit and
description in the field's metadata. The same declarations back loading and validation here, the
generated docs (`vfc params --markdown`) and the MAVLink parameter protocol (the `param` name).
SI units throughout; world frame ENU (x east, y north, z up), body frame FLU, ZYX Euler angles.
"""

from __future__ import annotations

import dataclasses
import enum
import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from vfc.choices import (
    AllocationKind,
    ControllerKind,
    FenceAction,
    Kinematics,
    LambdaForm,
    LinkLossAction,
    OffboardLossAction,
    OrbitYaw,
)
from vfc.errors import ConfigError

# When a write to the running vehicle acts: at once, only while disarmed (refused when armed), or never
# (read-only live: the value is read at start, from the config file).
LIVE_NOW, LIVE_DISARMED, LIVE_START = "now", "disarmed", "start"

_PREFIX = {
    "vehicle": "VEH",
    "scenario": "SCN",
    "position": "POS",
    "attitude": "ATT",
    "rotor": "ROT",
    "control": "CTL",
    "sim": "SIM",
    "flight": "FLT",
    "pid": "PID",
}


def _p(
    default: Any,
    lo: float | None,
    hi: float | None,
    unit: str,
    doc: str,
    *,
    param: str | None = None,
    choices: type[enum.StrEnum] | None = None,
    live: str = "now",
) -> Any:
    """Declare one parameter: default, inclusive range [lo, hi] (None: unbounded), unit, description;
    live: when a live write (PARAM_SET) takes effect (LIVE_NOW, LIVE_DISARMED, LIVE_START)."""
    meta = {"min": lo, "max": hi, "unit": unit, "doc": doc, "param": param, "choices": choices, "live": live}
    return field(default=default, metadata=meta)


@dataclass(frozen=True, slots=True)
class VehicleConfig:
    """Table 1 of the paper (quadrotor system parameters), plus the drag coefficient it leaves out."""

    mass: float = _p(0.652, 0.01, 100.0, "kg", "mass m (Table 1)")
    gravity: float = _p(9.8, 0.0, 30.0, "m/s^2", "gravity g (Table 1)")
    jx: float = _p(1.3215e-4, 1e-7, 10.0, "kg m^2", "inertia J_x (Table 1)")
    jy: float = _p(1.2522e-4, 1e-7, 10.0, "kg m^2", "inertia J_y (Table 1)")
    jz: float = _p(2.3527e-4, 1e-7, 10.0, "kg m^2", "inertia J_z (Table 1)")
    jr: float = _p(2.3e-3, 1e-9, 1.0, "kg m^2", "rotor inertia j_r (Table 1; see PAPER-NOTES 10)")
    b: float = _p(2.103e-4, 1e-9, 1.0, "N/(rad/s)^2", "thrust coefficient b (Table 1)")
    km: float = _p(2.091e-6, 1e-12, 1.0, "N m/(rad/s)^2", "torque coefficient k_m (Table 1)")
    cv: float = _p(0.6e-4, 0.0, 1.0, "N m/(rad/s)", "rotor viscous friction c_v (Table 1)")
    arm: float = _p(0.12, 0.01, 5.0, "m", "arm length l (Table 1)")
    cd: float = _p(0.01, 0.0, 10.0, "kg/m", "quadratic drag C_d (not in the paper; gap 3)")


@dataclass(frozen=True, slots=True)
class ScenarioConfig:
    """The paper's simulation scenario: initial state, setpoint, saturation bounds, pulse disturbance."""

    x0: float = _p(0.0, -1e4, 1e4, "m", "initial position x (ENU east)", live=LIVE_START)
    y0: float = _p(0.0, -1e4, 1e4, "m", "initial position y (ENU north)", live=LIVE_START)
    z0: float = _p(0.0, -1e4, 1e4, "m", "initial position z (up)", live=LIVE_START)
    yaw0: float = _p(0.0, -math.pi, math.pi, "rad", "initial yaw (ENU, from east, CCW)", live=LIVE_START)
    x_d: float = _p(0.5, -1e4, 1e4, "m", "position setpoint x", live=LIVE_START)
    y_d: float = _p(0.8, -1e4, 1e4, "m", "position setpoint y", live=LIVE_START)
    z_d: float = _p(1.0, -1e4, 1e4, "m", "position setpoint z", live=LIVE_START)
    yaw_d: float = _p(0.1, -math.pi, math.pi, "rad", "yaw setpoint", live=LIVE_START)
    tau_h: float = _p(0.1, 0.0, 1e6, "N m", "motor torque upper bound tau_h (gap 4)")
    tau_b: float = _p(0.0, -1e6, 1e6, "N m", "motor torque lower bound tau_b (gap 4)")
    pulse_time: float = _p(
        5.0, 0.0, 1e6, "s", "start of the pulse disturbance", param="SCN_PULSE_T", live=LIVE_START
    )
    pulse_duration: float = _p(
        0.1, 0.0, 1e3, "s", "length of the pulse", param="SCN_PULSE_DUR", live=LIVE_START
    )
    pulse_fx: float = _p(1.304, -1e3, 1e3, "N", "pulse force along x (ENU); D1 = F/m", live=LIVE_START)
    pulse_fy: float = _p(1.304, -1e3, 1e3, "N", "pulse force along y (ENU)", live=LIVE_START)
    pulse_fz: float = _p(1.304, -1e3, 1e3, "N", "pulse force along z (ENU)", live=LIVE_START)
    pulse_tx: float = _p(0.0, -10.0, 10.0, "N m", "pulse body torque about x (FLU)", live=LIVE_START)
    pulse_ty: float = _p(0.0, -10.0, 10.0, "N m", "pulse body torque about y (FLU)", live=LIVE_START)
    pulse_tz: float = _p(0.0, -10.0, 10.0, "N m", "pulse body torque about z (FLU)", live=LIVE_START)
    pulse_rotor: float = _p(0.0, -10.0, 10.0, "N m", "pulse rotor torque d_i on every rotor", live=LIVE_START)
    wind_x: float = _p(0.0, -50.0, 50.0, "m/s", "steady wind x (ENU)")
    wind_y: float = _p(0.0, -50.0, 50.0, "m/s", "steady wind y (ENU)")
    wind_z: float = _p(0.0, -50.0, 50.0, "m/s", "steady wind z (ENU)")
    ground: bool = _p(True, None, None, "", "ground contact at z = 0")
    shape: bool = _p(
        False, None, None, "", "fly the step shaped as the live vehicle shapes an OFFBOARD position step "
        "(NAV_SP_SHAPE's reference within the MPC_* limits; false: raw, the paper's step)",
        param="SCN_SHAPE", live=LIVE_START,
    )

    def check(self) -> None:
        if self.tau_b >= self.tau_h:
            raise FieldError("tau_b", f"tau_b = {self.tau_b} must be below tau_h = {self.tau_h}")


@dataclass(frozen=True, slots=True)
class PositionConfig:
    """Position loop (Table 2): NFTSM surface s1 = e' + alpha e + lambda(e), adaptive d1 estimate."""

    alpha_x: float = _p(10.0, 0.0, 1e3, "1/s", "alpha_1,x (Table 2)")
    alpha_y: float = _p(10.0, 0.0, 1e3, "1/s", "alpha_1,y (Table 2)")
    alpha_z: float = _p(11.0, 0.0, 1e3, "1/s", "alpha_1,z (Table 2)")
    beta_x: float = _p(1.0, 0.0, 1e3, "", "beta_1,x (Table 2)")
    beta_y: float = _p(1.0, 0.0, 1e3, "", "beta_1,y (Table 2)")
    beta_z: float = _p(1.0, 0.0, 1e3, "", "beta_1,z (Table 2)")
    gamma_x: float = _p(3.0, 0.0, 1e3, "1/s", "gamma_1,x (Table 2)")
    gamma_y: float = _p(3.0, 0.0, 1e3, "1/s", "gamma_1,y (Table 2)")
    gamma_z: float = _p(5.0, 0.0, 1e3, "1/s", "gamma_1,z (Table 2)")
    xi_x: float = _p(1.0, 0.0, 1e3, "", "xi_1,x (Table 2)")
    xi_y: float = _p(1.0, 0.0, 1e3, "", "xi_1,y (Table 2)")
    xi_z: float = _p(1.0, 0.0, 1e3, "", "xi_1,z (Table 2)")
    r_x: float = _p(0.1, 0.0, 1e3, "", "adaptation gain r_1,x (not in the paper; gap 3)")
    r_y: float = _p(0.1, 0.0, 1e3, "", "adaptation gain r_1,y (gap 3)")
    r_z: float = _p(0.1, 0.0, 1e3, "", "adaptation gain r_1,z (gap 3)")
    m: int = _p(3, 1, 99, "", "exponent numerator m_1, odd (Table 2)")
    n: int = _p(5, 1, 99, "", "exponent denominator n_1, odd, m_1 < n_1 (Table 2)")
    mu: float = _p(0.6, 0.001, 0.999, "", "reaching exponent mu_1, 0 < mu < 1 (Table 2)")
    es: float = _p(0.01, 1e-6, 10.0, "m", "lambda switch point e_s1 (Table 2)")
    tilt_max: float = _p(0.6, 0.05, 1.5, "rad", "tilt limit of the thrust inversion (gap 5)")
    az_min: float = _p(2.0, 0.1, 100.0, "m/s^2", "floor on the vertical thrust acceleration (gap 5)")
    acc_max: float = _p(30.0, 1.0, 1e3, "m/s^2", "limit on the thrust acceleration |u1| (gap 5)")

    def check(self) -> None:
        _check_exponents(self.m, self.n, self.mu)


@dataclass(frozen=True, slots=True)
class AttitudeConfig:
    """Attitude loop (Table 2): NFTSM surface on the Euler angle error, adaptive d2 estimate."""

    alpha_roll: float = _p(8.0, 0.0, 1e3, "1/s", "alpha_2,phi (Table 2)", param="ATT_ALPHA_R")
    alpha_pitch: float = _p(8.0, 0.0, 1e3, "1/s", "alpha_2,theta (Table 2)", param="ATT_ALPHA_P")
    alpha_yaw: float = _p(9.0, 0.0, 1e3, "1/s", "alpha_2,psi (Table 2)", param="ATT_ALPHA_Y")
    beta_roll: float = _p(0.5, 0.0, 1e3, "", "beta_2,phi (Table 2)", param="ATT_BETA_R")
    beta_pitch: float = _p(0.5, 0.0, 1e3, "", "beta_2,theta (Table 2)", param="ATT_BETA_P")
    beta_yaw: float = _p(0.5, 0.0, 1e3, "", "beta_2,psi (Table 2)", param="ATT_BETA_Y")
    gamma_roll: float = _p(2.0, 0.0, 1e3, "1/s", "gamma_2,phi (Table 2)", param="ATT_GAMMA_R")
    gamma_pitch: float = _p(2.0, 0.0, 1e3, "1/s", "gamma_2,theta (Table 2)", param="ATT_GAMMA_P")
    gamma_yaw: float = _p(3.0, 0.0, 1e3, "1/s", "gamma_2,psi (Table 2)", param="ATT_GAMMA_Y")
    xi_roll: float = _p(1.0, 0.0, 1e3, "", "xi_2,phi (not in the paper; gap 3)", param="ATT_XI_R")
    xi_pitch: float = _p(1.0, 0.0, 1e3, "", "xi_2,theta (gap 3)", param="ATT_XI_P")
    xi_yaw: float = _p(1.0, 0.0, 1e3, "", "xi_2,psi (gap 3)", param="ATT_XI_Y")
    r_roll: float = _p(1.0, 0.0, 1e4, "", "adaptation gain r_2,phi (gap 3)", param="ATT_R_R")
    r_pitch: float = _p(1.0, 0.0, 1e4, "", "adaptation gain r_2,theta (gap 3)", param="ATT_R_P")
    r_yaw: float = _p(1.0, 0.0, 1e4, "", "adaptation gain r_2,psi (gap 3)", param="ATT_R_Y")
    m: int = _p(3, 1, 99, "", "exponent numerator m_2, odd (Table 2)")
    n: int = _p(5, 1, 99, "", "exponent denominator n_2, odd, m_2 < n_2 (Table 2)")
    mu: float = _p(0.6, 0.001, 0.999, "", "reaching exponent mu_2, 0 < mu < 1 (Table 2)")
    es: float = _p(0.01, 1e-6, 10.0, "rad", "lambda switch point e_s2 (Table 2)")
    kinematics: Kinematics = _p(
        Kinematics.BODY,
        None,
        None,
        "",
        "body: Phi' = Omega as printed; euler: exact W(Phi) (gap 6)",
        choices=Kinematics,
    )

    def check(self) -> None:
        _check_exponents(self.m, self.n, self.mu)


@dataclass(frozen=True, slots=True)
class RotorConfig:
    """Rotor speed loop (Table 2): s = e + kappa int e, sliding-mode disturbance observer."""

    kappa: float = _p(5.0, 0.0, 1e4, "1/s", "kappa_i (Table 2)")
    eps: float = _p(0.1, 0.0, 1e4, "rad/s^2", "epsilon_i, switching gain (Table 2)")
    k: float = _p(2.0, 0.0, 1e4, "1/s", "k_i, proportional gain (Table 2)")
    eta: float = _p(0.5, 0.0, 1e4, "rad/s^2", "eta_i, observer margin (Table 2)")
    d_bound: float = _p(1.0, 0.0, 1e6, "rad/s^2", "D_i, bound of Delta Gamma (Table 2)", param="ROT_D")


@dataclass(frozen=True, slots=True)
class ControlConfig:
    """Choices the paper leaves open: lambda form, filters, boundary layer, anti-windup (gaps 1, 7-9, 13)."""

    lambda_form: LambdaForm = _p(
        LambdaForm.SCALED,
        None,
        None,
        "",
        "paper: k1, k2 as printed; scaled: times beta (C1 at e_s, gap 1)",
        choices=LambdaForm,
        param="CTL_LAMBDA",
    )
    att_filter_wn: float = _p(
        50.0, 1.0, 1e4, "rad/s", "attitude command filter bandwidth (gap 7)", param="CTL_ATT_WN"
    )
    att_filter_zeta: float = _p(
        1.0, 0.1, 10.0, "", "attitude command filter damping (gap 7)", param="CTL_ATT_ZETA"
    )
    rotor_filter_tau: float = _p(
        0.005, 1e-4, 1.0, "s", "omega_d filter time constant (gap 7)", param="CTL_ROT_TAU"
    )
    boundary_layer: float = _p(
        0.0, 0.0, 100.0, "", "phi of sat(s/phi) for sgn; 0: pure sgn (gap 13)", param="CTL_BLAYER"
    )
    antiwindup: bool = _p(
        False, None, None, "", "conditional integration, observer on applied torque", param="CTL_ANTIWINDUP"
    )
    omega_margin: float = _p(
        0.95, 0.1, 1.0, "", "share of the torque-bound speed the mixer may ask", param="CTL_W_MARGIN"
    )
    feedforward: bool = _p(
        True, None, None, "", "Phi_d', Phi_d'' and w_d' feed-forward from the command filters (gap 7)",
        param="CTL_FF",
    )
    allocation: AllocationKind = _p(
        AllocationKind.PRIORITY, None, None, "", "priority: roll/pitch first, then collective, then yaw; "
        "clip: per-rotor clip of the exact inverse (gap 8)", choices=AllocationKind, param="CTL_ALLOC",
    )
    controller: ControllerKind = _p(
        ControllerKind.NFTSM, None, None, "",
        "nftsm: the paper's cascade; pid: the PX4-style PID baseline ([pid])",
        choices=ControllerKind, param="CTL_CONTROLLER",
    )


@dataclass(frozen=True, slots=True)
class SimConfig:
    """Fixed-step simulation settings."""

    dt: float = _p(0.001, 1e-5, 0.01, "s", "base tick and RK4 step", live=LIVE_START)
    duration: float = _p(10.0, 0.0, 1e5, "s", "default length of `vfc sim`", live=LIVE_START)


@dataclass(frozen=True, slots=True)
class FlightConfig:
    """The live vehicle (`vfc run`): flight modes, failsafes, geofence and home, with PX4 parameter names."""

    takeoff_alt: float = _p(2.5, 0.2, 100.0, "m", "take-off height above home", param="MIS_TAKEOFF_ALT")
    offboard_loss_t: float = _p(
        1.0, 0.05, 60.0, "s", "offboard setpoint loss timeout before the failsafe", param="COM_OF_LOSS_T"
    )
    offboard_loss_act: OffboardLossAction = _p(
        OffboardLossAction.HOLD,
        None,
        None,
        "",
        "action on offboard setpoint loss",
        choices=OffboardLossAction,
        param="COM_OBL_RC_ACT",
    )
    link_loss_act: LinkLossAction = _p(
        LinkLossAction.OFF,
        None,
        None,
        "",
        "action on ground station heartbeat loss (armed, in the air)",
        choices=LinkLossAction,
        param="NAV_DLL_ACT",
    )
    link_loss_t: float = _p(
        10.0, 1.0, 300.0, "s", "ground station heartbeat loss timeout", param="COM_DL_LOSS_T"
    )
    disarm_land: float = _p(
        2.0, 0.0, 60.0, "s", "auto-disarm this long after landing (0: off)", param="COM_DISARM_LAND"
    )
    disarm_preflight: float = _p(
        10.0,
        0.0,
        600.0,
        "s",
        "auto-disarm when armed on the ground without taking off (0: off)",
        param="COM_DISARM_PRFLT",
    )
    fence_radius: float = _p(
        0.0, 0.0, 1e4, "m", "geofence: max horizontal distance from home (0: off, as PX4)",
        param="GF_MAX_HOR_DIST",
    )
    fence_alt: float = _p(
        0.0, 0.0, 1e4, "m", "geofence: max height above home (0: off, as PX4)", param="GF_MAX_VER_DIST"
    )
    fence_act: FenceAction = _p(
        FenceAction.HOLD,
        None,
        None,
        "",
        "action when the vehicle itself leaves the geofence in flight (PX4's values and order)",
        choices=FenceAction,
        param="GF_ACTION",
    )
    cruise_speed: float = _p(
        5.0, 0.1, 20.0, "m/s", "horizontal speed of missions, RTL, reposition", param="MPC_XY_CRUISE"
    )
    climb_speed: float = _p(
        3.0, 0.1, 10.0, "m/s", "climb speed (take-off, missions)", param="MPC_Z_VEL_MAX_UP"
    )
    descent_speed: float = _p(1.5, 0.1, 10.0, "m/s", "descent speed in the air", param="MPC_Z_VEL_MAX_DN")
    land_speed: float = _p(0.7, 0.1, 5.0, "m/s", "descent speed of the final landing", param="MPC_LAND_SPEED")
    xy_vel_max: float = _p(
        12.0, 0.5, 20.0, "m/s", "horizontal speed limit of every shaped reference", param="MPC_XY_VEL_MAX"
    )
    acc_hor: float = _p(
        3.0, 0.5, 15.0, "m/s^2", "horizontal acceleration of every shaped reference",
        param="MPC_ACC_HOR",
    )
    acc_up: float = _p(4.0, 0.5, 15.0, "m/s^2", "upward acceleration of every shaped reference",
                       param="MPC_ACC_UP_MAX")
    acc_down: float = _p(3.0, 0.5, 15.0, "m/s^2", "downward acceleration of every shaped reference",
                         param="MPC_ACC_DOWN_MAX")
    jerk: float = _p(
        30.0, 5.0, 500.0, "m/s^3", "jerk limit of every shaped reference (PX4: 8; below about"
        " 3 MPC_ACC_HOR x 10/s the unplanned reference oscillates)", param="MPC_JERK_MAX",
    )
    sp_shape: bool = _p(
        True, None, None, "", "offboard setpoints shaped by the MPC_* speed and acceleration limits "
        "(false: raw, the paper's step)", param="NAV_SP_SHAPE",
    )
    # Manual control (MANUAL_CONTROL; Position, Altitude, Stabilized): PX4's names, units and defaults.
    man_vel: float = _p(
        10.0, 3.0, 20.0, "m/s", "Position mode: horizontal speed at full stick", param="MPC_VEL_MANUAL"
    )
    man_tilt_max: float = _p(
        35.0, 1.0, 70.0, "deg", "Stabilized and Altitude mode: tilt at full stick", param="MPC_MAN_TILT_MAX"
    )
    man_tilt_tau: float = _p(
        0.2, 0.0, 2.0, "s", "Stabilized and Altitude mode: stick tilt input filter time constant (PX4: 0;"
        " the paper's attitude loop overshoots a raw 35 deg step, docs/px4-behaviour.md)",
        param="MC_MAN_TILT_TAU",
    )
    man_yaw_max: float = _p(
        150.0, 0.0, 400.0, "deg/s", "manual modes: yaw rate at full yaw stick", param="MPC_MAN_Y_MAX"
    )
    man_yaw_tau: float = _p(
        0.08, 0.0, 5.0, "s", "Position and Altitude mode: yaw rate input filter time constant",
        param="MPC_MAN_Y_TAU",
    )
    hold_dz: float = _p(
        0.1, 0.0, 1.0, "", "Position and Altitude mode: stick deadzone (share of the travel)",
        param="MPC_HOLD_DZ",
    )
    xy_man_expo: float = _p(
        0.6, 0.0, 1.0, "", "Position mode: roll/pitch stick expo (0 linear, 1 cubic)", param="MPC_XY_MAN_EXPO"
    )
    z_man_expo: float = _p(
        0.6, 0.0, 1.0, "", "Position and Altitude mode: throttle stick expo", param="MPC_Z_MAN_EXPO"
    )
    yaw_expo: float = _p(
        0.6, 0.0, 1.0, "", "Position and Altitude mode: yaw stick expo", param="MPC_YAW_EXPO"
    )
    thr_hover: float = _p(
        0.5, 0.1, 0.8, "norm", "hover thrust: centre throttle in Stabilized (MPC_THR_CURVE 0)",
        param="MPC_THR_HOVER",
    )
    manthr_min: float = _p(
        0.08, 0.0, 1.0, "norm", "Stabilized mode: collective thrust at the lowest throttle",
        param="MPC_MANTHR_MIN",
    )
    thr_max: float = _p(
        1.0, 0.0, 1.0, "norm", "Stabilized mode: collective thrust at full throttle", param="MPC_THR_MAX"
    )
    rc_loss_t: float = _p(
        0.5, 0.0, 35.0, "s", "manual control loss timeout (no MANUAL_CONTROL this long)",
        param="COM_RC_LOSS_T",
    )
    rc_loss_act: LinkLossAction = _p(
        LinkLossAction.RTL, None, None, "",
        "action on manual control loss (armed, in the air, after COM_FAIL_ACT_T in Hold)",
        choices=LinkLossAction, param="NAV_RCL_ACT",
    )
    rc_loss_except: int = _p(
        0, 0, 7, "", "modes without the manual control loss failsafe: bits 0 Mission, 1 Hold (and"
        " Takeoff), 2 Offboard", param="COM_RCL_EXCEPT",
    )
    fail_act_t: float = _p(
        5.0, 0.0, 25.0, "s", "Hold this long before the manual control loss action (vfc: that failsafe"
        " only)", param="COM_FAIL_ACT_T",
    )
    arm_gesture: bool = _p(
        True, None, None, "", "arm and disarm by the sticks' gesture (throttle low, yaw full right / left)",
        param="MAN_ARM_GESTURE",
    )
    arm_hyst: int = _p(
        1000, 100, 1500, "ms", "how long the arm or disarm gesture must be held", param="COM_RC_ARM_HYST"
    )
    acceptance_radius: float = _p(
        10.0, 0.05, 100.0, "m", "waypoint acceptance radius (item param2 overrides)", param="NAV_ACC_RAD"
    )
    rtl_alt: float = _p(
        3.0, 0.5, 500.0, "m", "return-to-launch height above home (PX4: 60; docs/px4-behaviour.md)",
        param="RTL_RETURN_ALT",
    )
    orbit_rad_max: float = _p(
        1000.0, 1.0, 10000.0, "m", "largest radius MAV_CMD_DO_ORBIT accepts", param="MC_ORBIT_RAD_MAX"
    )
    orbit_yaw: OrbitYaw = _p(
        OrbitYaw.CENTER, None, None, "",
        "orbit yaw when DO_ORBIT asks ORBIT_YAW_BEHAVIOUR_UNCHANGED before orbiting",
        choices=OrbitYaw, param="MC_ORBIT_YAW_MOD",
    )
    failure_inject: bool = _p(
        False, None, None, "", "MAV_CMD_INJECT_FAILURE accepted only when true (as PX4)",
        param="SYS_FAILURE_EN",
    )
    home_lat: float = _p(
        47.397742, -90.0, 90.0, "deg", "home latitude (WGS84)", param="HOME_LAT", live=LIVE_DISARMED
    )
    home_lon: float = _p(
        8.545594, -180.0, 180.0, "deg", "home longitude (WGS84)", param="HOME_LON", live=LIVE_DISARMED
    )
    home_alt: float = _p(
        488.0, -500.0, 9000.0, "m", "home altitude AMSL", param="HOME_ALT", live=LIVE_DISARMED
    )


@dataclass(frozen=True, slots=True)
class PIDConfig:
    """Baseline cascaded PID of the kind PX4 flies (CTL_CONTROLLER = pid): position P -> velocity PID
    -> thrust inversion -> attitude P -> rate PID -> J alpha, then the same allocation and rotor loop.
    Gains in SI (accelerations), not PX4's normalised thrust. Defaults tuned on the nominal scenario of
    configs/consistent.toml in PX4's order (rate, attitude, velocity, position; the four P gains first
    placed together) by `python benchmarks/tune_pid.py`; they meet Table 3 there (docs/robustness.md)."""

    pos_p_xy: float = _p(2.8, 0.0, 100.0, "1/s", "position P, x and y (PX4 MPC_XY_P)")
    pos_p_z: float = _p(2.0, 0.0, 100.0, "1/s", "position P, z (PX4 MPC_Z_P)")
    vel_max_xy: float = _p(3.0, 0.1, 50.0, "m/s", "horizontal velocity setpoint limit (MPC_XY_VEL_MAX)")
    vel_max_z: float = _p(2.0, 0.1, 50.0, "m/s", "vertical velocity setpoint limit (MPC_Z_VEL_MAX_UP)")
    vel_p_xy: float = _p(18.0, 0.0, 1e3, "1/s", "velocity P, x and y (MPC_XY_VEL_P_ACC)")
    vel_i_xy: float = _p(0.25, 0.0, 1e3, "1/s^2", "velocity I, x and y (MPC_XY_VEL_I_ACC)")
    vel_d_xy: float = _p(0.4, 0.0, 1e3, "", "velocity D on the measured acceleration (MPC_XY_VEL_D_ACC)")
    vel_p_z: float = _p(6.0, 0.0, 1e3, "1/s", "velocity P, z (MPC_Z_VEL_P_ACC)")
    vel_i_z: float = _p(1.0, 0.0, 1e3, "1/s^2", "velocity I, z (MPC_Z_VEL_I_ACC)")
    vel_d_z: float = _p(0.0, 0.0, 1e3, "", "velocity D, z (MPC_Z_VEL_D_ACC)")
    vel_i_max: float = _p(5.0, 0.0, 100.0, "m/s^2", "limit of each velocity integrator")
    att_p_rp: float = _p(30.0, 0.0, 1e3, "1/s", "attitude P, roll and pitch (MC_ROLL_P, MC_PITCH_P)")
    att_p_yaw: float = _p(4.0, 0.0, 1e3, "1/s", "attitude P, yaw (MC_YAW_P)")
    rate_max: float = _p(4.0, 0.1, 100.0, "rad/s", "body rate setpoint limit (MC_ROLLRATE_MAX)")
    rate_p_rp: float = _p(100.0, 0.0, 1e4, "1/s", "rate P, roll and pitch, as angular acceleration")
    rate_i_rp: float = _p(50.0, 0.0, 1e4, "1/s^2", "rate I, roll and pitch")
    rate_d_rp: float = _p(0.05, 0.0, 1e3, "", "rate D on the measured angular acceleration, roll and pitch")
    rate_p_yaw: float = _p(15.0, 0.0, 1e4, "1/s", "rate P, yaw")
    rate_i_yaw: float = _p(5.0, 0.0, 1e4, "1/s^2", "rate I, yaw")
    rate_i_max: float = _p(50.0, 0.0, 1e5, "rad/s^2", "limit of each rate integrator")


@dataclass(frozen=True, slots=True)
class Config:
    """The whole validated configuration; `source` names the file it came from."""

    vehicle: VehicleConfig = field(default_factory=VehicleConfig)
    scenario: ScenarioConfig = field(default_factory=ScenarioConfig)
    position: PositionConfig = field(default_factory=PositionConfig)
    attitude: AttitudeConfig = field(default_factory=AttitudeConfig)
    rotor: RotorConfig = field(default_factory=RotorConfig)
    control: ControlConfig = field(default_factory=ControlConfig)
    sim: SimConfig = field(default_factory=SimConfig)
    flight: FlightConfig = field(default_factory=FlightConfig)
    pid: PIDConfig = field(default_factory=PIDConfig)
    source: str = "<defaults>"


_SECTION_TYPES = {
    "vehicle": VehicleConfig,
    "scenario": ScenarioConfig,
    "position": PositionConfig,
    "attitude": AttitudeConfig,
    "rotor": RotorConfig,
    "control": ControlConfig,
    "sim": SimConfig,
    "flight": FlightConfig,
    "pid": PIDConfig,
}


@dataclass(frozen=True, slots=True)
class ParamSpec:
    """One row of the parameter table."""

    name: str  # MAVLink-style name, at most 16 characters
    section: str  # TOML table
    key: str  # TOML key (and dataclass field)
    type: type  # float, int, bool or str
    default: Any
    min: float | None
    max: float | None
    unit: str
    description: str
    choices: tuple[str, ...] | None  # the words of a choice, in wire (index) order
    live: str = LIVE_NOW  # when a live write acts: LIVE_NOW, LIVE_DISARMED or LIVE_START (read-only)
    enum: type[enum.StrEnum] | None = None  # a choice's Enum: what validate() returns

    def allowed(self) -> str:
        """Human text of what this parameter accepts."""
        if self.choices:
            return "one of " + ", ".join(repr(c) for c in self.choices)
        if self.type is bool:
            return "true or false"
        kind = "an integer" if self.type is int else "a number"
        if self.min is None and self.max is None:
            return kind
        return f"{kind} in [{self.min:g}, {self.max:g}]" + (f" {self.unit}" if self.unit else "")

    def validate(self, value: Any) -> Any:
        """Return the value converted to this parameter's type, or raise ValueError saying what is allowed."""
        t = self.type
        if t is bool:
            if not isinstance(value, bool):
                raise ValueError(f"got {value!r}; allowed: {self.allowed()}")
            return value
        if t is str:
            if not isinstance(value, str) or (self.choices and value not in self.choices):
                raise ValueError(f"got {value!r}; allowed: {self.allowed()}")
            return self.enum(value) if self.enum is not None else value
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ValueError(f"got {value!r}; allowed: {self.allowed()}")
        if t is int:
            if isinstance(value, float) and not value.is_integer():
                raise ValueError(f"got {value!r}; allowed: {self.allowed()}")
            value = int(value)
        else:
            value = float(value)
            if not math.isfinite(value):
                raise ValueError(f"got {value!r}; allowed: {self.allowed()}")
        if (self.min is not None and value < self.min) or (self.max is not None and value > self.max):
            raise ValueError(f"got {value!r}; allowed: {self.allowed()}")
        return value


_TYPES = {"float": float, "int": int, "bool": bool, "str": str}


def _build_table() -> tuple[ParamSpec, ...]:
    rows = []
    for section, cls in _SECTION_TYPES.items():
        for f in dataclasses.fields(cls):
            md = f.metadata
            name = md["param"] or f"{_PREFIX[section]}_{f.name.upper()}"
            choice = md["choices"]
            typ = str if choice is not None else _TYPES[str(f.type)]
            rows.append(
                ParamSpec(
                    name,
                    section,
                    f.name,
                    typ,
                    f.default.value if choice is not None else f.default,
                    md["min"],
                    md["max"],
                    md["unit"],
                    md["doc"],
                    tuple(c.value for c in choice) if choice is not None else None,
                    md["live"],
                    choice,
                )
            )
    return tuple(rows)


PARAMS: tuple[ParamSpec, ...] = _build_table()
PARAMS_BY_NAME: dict[str, ParamSpec] = {p.name: p for p in PARAMS}


class FieldError(ValueError):
    """A cross-field check failed; `key` names the field to blame inside its table."""

    def __init__(self, key: str, message: str) -> None:
        super().__init__(message)
        self.key = key


def _check_exponents(m: int, n: int, mu: float) -> None:
    if m % 2 == 0 or not m < n:
        raise FieldError("m", f"m = {m}, n = {n}: both must be positive odd integers with m < n")
    if n % 2 == 0:
        raise FieldError("n", f"m = {m}, n = {n}: both must be positive odd integers with m < n")
    if not 0.0 < mu < 1.0:
        raise FieldError("mu", f"mu = {mu} must lie strictly between 0 and 1")


def build(values: dict[str, dict[str, Any]], source: str = "<defaults>") -> Config:
    """Validate nested {section: {key: value}} against the table and return a Config."""
    sections: dict[str, Any] = {}
    for name, cls in _SECTION_TYPES.items():
        given = dict(values.get(name, {}))
        known = {f.name for f in dataclasses.fields(cls)}
        for key in given:
            if key not in known:
                raise ConfigError(
                    source, f"{name}.{key}", f"unknown key; allowed keys: {', '.join(sorted(known))}"
                )
        clean = {}
        for spec in (p for p in PARAMS if p.section == name):
            if spec.key in given:
                try:
                    clean[spec.key] = spec.validate(given[spec.key])
                except ValueError as exc:
                    raise ConfigError(source, f"{name}.{spec.key}", str(exc)) from None
        obj = cls(**clean)
        try:
            obj.check() if hasattr(obj, "check") else None
        except FieldError as exc:
            raise ConfigError(source, f"{name}.{exc.key}", str(exc)) from None
        except ValueError as exc:
            raise ConfigError(source, name, str(exc)) from None
        sections[name] = obj
    for name in values:
        if name not in _SECTION_TYPES:
            raise ConfigError(source, name, f"unknown table; allowed tables: {', '.join(_SECTION_TYPES)}")
    return Config(**sections, source=source)


PRESETS_DIR = Path(__file__).resolve().parents[1] / "configs"  # the checkout's configs/ (paper, consistent)


def resolve(path_or_preset: str | Path) -> Path:
    """A config path as given if it exists, else a preset by name from configs/ ('consistent', 'paper')."""
    path = Path(path_or_preset)
    if not path.exists() and path.parent == Path(".") and (PRESETS_DIR / f"{path.stem}.toml").is_file():
        return PRESETS_DIR / f"{path.stem}.toml"
    return path


def load(path: str | Path) -> Config:
    """Read and validate a TOML config (a path, or a preset name); problems raise ConfigError naming the
    file and key."""
    path = resolve(path)
    try:
        with path.open("rb") as fh:
            raw = tomllib.load(fh)
    except FileNotFoundError:
        raise ConfigError(str(path), "", "file not found") from None
    except IsADirectoryError:
        raise ConfigError(str(path), "", "is a folder, not a TOML file") from None
    except OSError as exc:
        raise ConfigError(str(path), "", f"cannot be read: {exc.strerror or exc}") from None
    except UnicodeDecodeError as exc:
        raise ConfigError(str(path), "", f"not UTF-8 text (byte {exc.start}): not a TOML file") from None
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(str(path), "", f"not valid TOML: {exc}") from None
    for name, table in raw.items():
        if isinstance(table, list):
            raise ConfigError(str(path), name, "must be a single table [name], not an array [[name]]")
        if not isinstance(table, dict):
            raise ConfigError(str(path), name, "must be a table like [vehicle], not a bare key")
    return build(raw, source=str(path))


def get_value(cfg: Config, spec: ParamSpec) -> Any:
    """The current value of one parameter in a Config."""
    return getattr(getattr(cfg, spec.section), spec.key)


def changed(old: Config, new: Config) -> list[ParamSpec]:
    """The parameters whose values differ between two configs."""
    return [p for p in PARAMS if get_value(old, p) != get_value(new, p)]


def with_value(cfg: Config, name: str, value: Any) -> Config:
    """A new Config with one parameter changed, validated like a config file (raises ConfigError)."""
    spec = PARAMS_BY_NAME.get(name)
    if spec is None:
        raise ConfigError(cfg.source, name, "unknown parameter")
    try:
        clean = spec.validate(value)
    except ValueError as exc:
        raise ConfigError(cfg.source, name, str(exc)) from None
    section = dataclasses.replace(getattr(cfg, spec.section), **{spec.key: clean})
    try:
        section.check() if hasattr(section, "check") else None
    except ValueError as exc:
        raise ConfigError(cfg.source, name, str(exc)) from None
    return dataclasses.replace(cfg, **{spec.section: section})


def parameters_doc() -> str:
    """docs/parameters.md: a short header and the table (`vfc params --markdown > docs/parameters.md`)."""
    return (
        "# Parameters\n\n"
        "Generated from the parameter table (`vfc/config.py`) by "
        "`vfc params --markdown > docs/parameters.md`; a test checks it is current. Names are the MAVLink\n"
        "parameter names (at most 16 characters); config keys are `table.key` in the TOML files.\n"
        "Parameters with PX4's names have PX4's defaults, except RTL_RETURN_ALT (3 m; PX4: 60 m, lowered\n"
        "near home by a cone vfc does not have): see [px4-behaviour.md](px4-behaviour.md).\n"
        "Column *live*: what a PARAM_SET to the running vehicle (`vfc run`) does: *now*: acts from the next\n"
        "tick; *disarmed*: acts when sent disarmed, refused armed; *start*: read at start only, every write\n"
        "refused (the PARAM_VALUE answer carries the old value, a STATUSTEXT says why).\n\n"
        + markdown_table()
    )


def markdown_table() -> str:
    """The parameter table as Markdown, for docs/parameters.md."""
    lines = [
        "| name | config key | type | default | min | max | unit | live | description |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for p in PARAMS:
        rng = ("", "") if p.min is None else (f"{p.min:g}", f"{p.max:g}")
        default = p.default if not isinstance(p.default, float) else f"{p.default:g}"
        typ = p.type.__name__ + (f" ({'/'.join(p.choices)})" if p.choices else "")
        lines.append(
            f"| {p.name} | {p.section}.{p.key} | {typ} | {default} | {rng[0]} | {rng[1]} "
            f"| {p.unit} | {p.live} | {p.description} |"
        )
    return "\n".join(lines) + "\n"
