"""What the sticks ask, as PX4's manual flight tasks map them (not part of the paper, which has no pilot):
stick shaping (deadzone, expo), the stick-to-velocity, -tilt and -thrust maps, the yaw rate filter, and
the collective thrust of the paper's z-axis position law for Altitude mode. Plain functions over floats;
world ENU, body FLU, SI units; the sticks are PX4's normalised positions (vfc.flight_types.Sticks).

Sources (PX4-Autopilot): mathlib Functions.hpp (expo, deadzone, expo_deadzone), flight_mode_manager
Utility/Sticks.cpp, StickTiltXY.cpp, StickYaw.cpp, ManualAltitude/FlightTaskManualAltitude.cpp,
mc_att_control_main.cpp (Stabilized: tilt, yaw and throttle_curve).
"""

from __future__ import annotations

import math

import numpy as np

from vfc.control.position import PositionGains, invert_thrust, position_law

TAKEOFF_THROTTLE = 0.65  # PX4's _checkTakeoff: throttle above 65 % lifts off in Position and Altitude
THROTTLE_LOW = 0.1  # PX4's "throttle low" (stick -0.8 of [-1, 1]): Stabilized may arm, lands
THROTTLE_ABOVE_CENTRE = 0.6  # PX4's "throttle above centre" (0.2 of [-1, 1]): climb-rate modes refuse arming
MIN_TILT_ACC_G, MAX_TILT_ACC_G = 0.02, 3.0  # StickTiltXY: the tilt's sideways acceleration within [0.02, 3] g


def _clip1(v: float) -> float:
    return -1.0 if v < -1.0 else 1.0 if v > 1.0 else v


def expo_deadzone(value: float, expo: float, dz: float) -> float:
    """PX4's expo(deadzone(value, dz), expo): zero within +-dz, linear outside and continuous, then
    (1 - e) x + e x^3. value in [-1, 1]; dz in [0, 0.99]; e in [0, 1]."""
    x = _clip1(value)
    d = min(max(dz, 0.0), 0.99)
    x = (x - math.copysign(d, x)) / (1.0 - d) if abs(x) > d else 0.0
    e = min(max(expo, 0.0), 1.0)
    return (1.0 - e) * x + e * x * x * x


def unit_limited(a: float, b: float) -> tuple[float, float]:
    """(a, b) scaled down to length 1 if longer (Sticks::limitStickUnitLengthXY)."""
    n = math.hypot(a, b)
    return (a / n, b / n) if n > 1.0 else (a, b)


def heading_frame(forward: float, right: float, yaw_rad: float) -> tuple[float, float]:
    """A horizontal vector given forward/right of the heading yaw_rad (ENU) in world ENU (east, north)."""
    c, s = math.cos(yaw_rad), math.sin(yaw_rad)
    return forward * c + right * s, forward * s - right * c


def stick_velocity(
    pitch: float, roll: float, yaw_rad: float, v_max: float, expo: float, dz: float
) -> tuple[float, float]:
    """Position mode: the horizontal velocity the right stick asks, world ENU m/s (stick expo and
    deadzone per axis, the pair limited to unit length, in the heading frame, times MPC_VEL_MANUAL)."""
    f, r = unit_limited(expo_deadzone(pitch, expo, dz), expo_deadzone(roll, expo, dz))
    vx, vy = heading_frame(f, r, yaw_rad)
    return vx * v_max, vy * v_max


def climb_rate(throttle: float, v_up: float, v_down: float, expo: float, dz: float) -> float:
    """Position and Altitude mode: the climb rate the throttle stick (0..1, 0.5 centre) asks, m/s up
    (FlightTaskManualAltitude::_scaleSticks: MPC_Z_VEL_MAX_UP above centre, _DN below)."""
    s = expo_deadzone(2.0 * throttle - 1.0, expo, dz)
    return s * (v_up if s > 0.0 else v_down)


def yaw_rate(stick: float, rate_max_rads: float, expo: float, dz: float) -> float:
    """The yaw rate the yaw stick asks, rad/s about world up (stick right: clockwise, negative ENU)."""
    return -expo_deadzone(stick, expo, dz) * rate_max_rads


def low_pass(prev: float, target: float, tau_s: float, dt: float) -> float:
    """First-order low pass one step of dt toward target (tau 0: no filter), as PX4's AlphaFilter."""
    return target if tau_s <= 0.0 else prev + (target - prev) * dt / (tau_s + dt)


def stick_tilt_acc(
    pitch: float, roll: float, yaw_rad: float, tilt_max_rad: float, g: float
) -> tuple[float, float]:
    """Altitude mode: the horizontal acceleration the right stick asks, world ENU m/s^2 (StickTiltXY:
    the raw sticks limited to unit length, in the heading frame, times g tan(MPC_MAN_TILT_MAX))."""
    k = min(max(math.tan(min(tilt_max_rad, math.radians(89.0))), MIN_TILT_ACC_G), MAX_TILT_ACC_G) * g
    f, r = unit_limited(pitch, roll)
    ax, ay = heading_frame(f, r, yaw_rad)
    return ax * k, ay * k


def stick_attitude(pitch: float, roll: float, tilt_max_rad: float) -> tuple[float, float]:
    """Stabilized mode: (roll_d, pitch_d) in rad, body FLU, from the raw right stick: each axis times
    MPC_MAN_TILT_MAX, the tilt limited to it (positive FLU pitch is nose down, as stick forward)."""
    r, p = roll * tilt_max_rad, pitch * tilt_max_rad
    n = math.hypot(r, p)
    if n > tilt_max_rad:
        r, p = r * tilt_max_rad / n, p * tilt_max_rad / n
    return r, p


def throttle_thrust(throttle: float, thr_min: float, thr_hover: float, thr_max: float) -> float:
    """Stabilized mode: normalised collective thrust of the throttle stick (0..1), PX4's throttle_curve
    with MPC_THR_CURVE 0: bottom MPC_MANTHR_MIN, centre the hover thrust, top MPC_THR_MAX, linear
    between."""
    s = min(max(2.0 * throttle - 1.0, -1.0), 1.0)
    return thr_hover + s * ((thr_max - thr_hover) if s > 0.0 else (thr_hover - thr_min))


def altitude_attitude(
    pos: tuple[float, ...],
    vel: tuple[float, ...],
    z_d: tuple[float, float, float],
    acc_xy: tuple[float, float],
    yaw_d: float,
    d_hat_z: float,
    g: PositionGains,
    gp: np.ndarray | None = None,
) -> tuple[float, float, float, float, bool]:
    """Altitude mode through the paper's laws: the z axis of the position law (u_{1,z} toward the
    height reference z_d = (z, z', z'') with the adaptive estimate d_hat_z) and the stick's horizontal
    acceleration make u1, and the thrust inversion gives (T, phi_d, theta_d) within its tilt limit.
    Returns (T N, phi_d, theta_d rad, s_z the z sliding variable, limited?). gp: g.packed(), the block the
    compiled laws read (packed here when not given)."""
    gp = g.packed() if gp is None else gp
    p, v = (pos[0], pos[1], pos[2]), (vel[0], vel[1], vel[2])
    u1, s = position_law(
        p, v, (p[0], p[1], z_d[0]), (v[0], v[1], z_d[1]), (0.0, 0.0, z_d[2]), (0.0, 0.0, d_hat_z), gp, 0
    )
    thrust, roll_d, pitch_d, limited = invert_thrust((acc_xy[0], acc_xy[1], u1[2]), yaw_d, gp, 0)
    return thrust, roll_d, pitch_d, s[2], limited
