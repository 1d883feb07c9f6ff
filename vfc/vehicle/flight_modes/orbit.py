"""Orbit (PX4's NAVIGATION_STATE_ORBIT, FlightTaskOrbit): circle a centre at a radius, speed and yaw
behaviour that MAV_CMD_DO_ORBIT gives, after approaching the circle.

As PX4's FlightTaskOrbit: entering the mode starts from a 1 m circle at 1 m/s clockwise about where the
vehicle is, front to the centre (`activate`), and a command's given values replace those (NaN keeps them:
`applyCommandParameters`); the speed is limited to MPC_XY_VEL_MAX and to a centripetal acceleration of
2 m/s^2 (`_sanitizeParams`; here also MPC_ACC_HOR and the position loop's tilt limit, whichever is
smallest); the vehicle first flies to the closest point of the circle (PX4: PositionSmoothing at
MPC_XY_CRUISE, here the navigator's shaped reference), then circles with the tangential speed ramped up
from zero at MPC_ACC_HOR (PX4's velocity slew rate). PX4 flies the circle as a velocity setpoint with a
radial correction; here the reference moves along the circle itself (position, velocity and centripetal
acceleration fed forward, so the paper's position law follows it), speed ramped within the never-flip
limits (vfc.control.reference.ramp_velocity). World ENU, SI; PX4's positive speed (clockwise seen from
above) is a negative angular rate about z up.

With manual control (MANUAL_CONTROL, fresh within COM_RC_LOSS_T) the sticks adjust the orbit as PX4's
FlightTaskOrbit::_adjustParametersByStick does: the pitch stick the radius (forward: smaller, at
MPC_XY_CRUISE m/s at full stick), the roll stick the speed (right: toward counter-clockwise, at
MPC_ACC_HOR m/s^2); with the front tangent to the circle the two swap, signed by the commanded
direction. Once circling, the throttle climbs or descends the circle as Altitude mode does
(MPC_Z_VEL_MAX_UP/DN, ramped at MPC_ACC_UP_MAX/DOWN_MAX), and in ORBIT_YAW_BEHAVIOUR_RC_CONTROLLED the
yaw stick turns the heading (MPC_MAN_Y_MAX). Centred sticks, or none, change nothing.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING

from vfc.choices import OrbitYaw
from vfc.control.manual import climb_rate, expo_deadzone, yaw_rate
from vfc.control.reference import ramp_velocity
from vfc.control.setpoint import Setpoint
from vfc.flight_types import ACCEPTED, MAX_POS_M, Mode, Motors, Reply
from vfc.numeric import finite, wrap_pi
from vfc.plant.state import YAW, X, Y, Z
from vfc.vehicle.base import Vec3, deny
from vfc.vehicle.flight_modes.base import FlightMode, State
from vfc.vehicle.navigator import YAW_RATE_NAV_RADS
from vfc.vehicle.status import OrbitStatus

if TYPE_CHECKING:
    from vfc.config import FlightConfig
    from vfc.vehicle.base import VehicleBase

RADIUS_MIN_M = 1.0  # PX4 FlightTaskOrbit::_radius_min (and the radius a fresh orbit starts with)
START_SPEED_MPS = 1.0  # the speed a fresh orbit starts with (FlightTaskOrbit::activate)
CENTRIPETAL_MAX_MPS2 = 2.0  # FlightTaskOrbit::_acceleration_max: v^2 / r never above it
FENCE_STEP_M = 0.5  # the circle is checked against the geofence every this much of its length
FENCE_POINTS_MAX = 4096
AT_CENTRE_M = 1e-6  # a vehicle this close to the centre has no closest point on the circle


@dataclass(frozen=True, slots=True)
class OrbitRequest:
    """MAV_CMD_DO_ORBIT in SI, world ENU; None keeps the current value (a fresh orbit's: PX4's defaults)."""

    radius_m: float | None = None  # signed as MAVLink's param1: > 0 clockwise seen from above
    speed_mps: float | None = None  # param2, signed as PX4 takes it (it multiplies the radius's sign)
    yaw: OrbitYaw | None = None  # param3; None: keep
    yaw_unchanged: bool = False  # param3 ORBIT_YAW_BEHAVIOUR_UNCHANGED: MC_ORBIT_YAW_MOD unless orbiting
    center_xy_enu_m: tuple[float, float] | None = None  # params 5, 6
    z_m: float | None = None  # param 7, height above home


@dataclass(frozen=True, slots=True)
class Circle:
    """What an orbit flies: centre, radius, PX4's signed speed, the yaw behaviour."""

    center_enu_m: Vec3  # m
    radius_m: float  # [RADIUS_MIN_M, MC_ORBIT_RAD_MAX], m
    speed_mps: float  # PX4's sign: > 0 clockwise seen from above, m/s
    clockwise: bool  # the direction it was commanded (PX4's _started_clockwise: the tangent yaw's side)
    yaw: OrbitYaw


def centripetal_max(f: FlightConfig, tilt_max_rad: float, g: float) -> float:
    """The largest v^2 / r an orbit asks: PX4's 2 m/s^2, MPC_ACC_HOR, and what the tilt limit allows."""
    return min(CENTRIPETAL_MAX_MPS2, f.acc_hor, g * math.tan(tilt_max_rad))


def _centripetal_max(v: VehicleBase) -> float:
    return centripetal_max(v.cfg.flight, v.cfg.position.tilt_max, v.cfg.vehicle.gravity)


def fresh_circle(v: VehicleBase) -> Circle:
    """FlightTaskOrbit::activate's circle: 1 m at 1 m/s (within the limits) clockwise about the vehicle,
    front to the centre."""
    x = v.plant.x
    speed = orbit_speed(RADIUS_MIN_M, START_SPEED_MPS, v.cfg.flight.xy_vel_max, _centripetal_max(v))
    return Circle((x[X], x[Y], x[Z]), RADIUS_MIN_M, speed, True, OrbitYaw.CENTER)


def orbit_speed(radius_m: float, speed_mps: float, v_max: float, a_max: float) -> float:
    """PX4's _sanitizeParams: the speed within +-v_max and, when v^2 >= a_max r, reduced to
    sqrt(a_max r) (a small radius at a low speed is the safe combination); the sign is kept."""
    v = min(max(speed_mps, -v_max), v_max)
    if v * v >= a_max * radius_m:
        v = math.copysign(math.sqrt(a_max * radius_m), v)
    return v


def closest_on_circle(center: Vec3, radius: float, p: Vec3, away_yaw: float) -> Vec3:
    """The point of the circle nearest p, at the circle's height; from the centre itself, the point
    behind a vehicle heading away_yaw (it backs out, already facing the centre)."""
    dx, dy = p[0] - center[0], p[1] - center[1]
    d = math.hypot(dx, dy)
    if d < AT_CENTRE_M:
        dx, dy, d = -math.cos(away_yaw), -math.sin(away_yaw), 1.0
    return (center[0] + dx / d * radius, center[1] + dy / d * radius, center[2])


def circle_yaw(c: Circle, p: Vec3, held_yaw: float, vehicle_yaw: float) -> float:
    """The yaw of an orbit's yaw behaviour at position p (FlightTaskOrbit::_generate_circle_yaw_setpoints);
    held_yaw is the heading held (INITIAL: when commanded; RC without sticks: when circling began)."""
    dx, dy = p[0] - c.center_enu_m[0], p[1] - c.center_enu_m[1]
    if c.yaw is OrbitYaw.UNCONTROLLED:
        return vehicle_yaw
    if c.yaw in (OrbitYaw.INITIAL, OrbitYaw.RC) or math.hypot(dx, dy) < AT_CENTRE_M:
        return held_yaw
    if c.yaw is OrbitYaw.TANGENT:  # the commanded direction's tangent
        return math.atan2(-dx, dy) if c.clockwise else math.atan2(dx, -dy)
    return math.atan2(-dy, -dx)  # front to the centre


def resolve(now: Circle, req: OrbitRequest, orbiting: bool, f: FlightConfig, a_max: float) -> Circle | str:
    """The circle after a command (FlightTaskOrbit::applyCommandParameters), or why it is refused."""
    clockwise = now.speed_mps > 0.0
    radius, speed = now.radius_m, abs(now.speed_mps)
    if req.radius_m is not None:
        clockwise = req.radius_m > 0.0
        radius = abs(req.radius_m)
        if not RADIUS_MIN_M <= radius <= f.orbit_rad_max:
            return f"Orbit radius limit exceeded ({RADIUS_MIN_M:g} to {f.orbit_rad_max:g} m)"
    if req.speed_mps is not None:
        speed = req.speed_mps
    yaw = now.yaw
    if req.yaw_unchanged:
        yaw = now.yaw if orbiting else f.orbit_yaw
    elif req.yaw is not None:
        yaw = req.yaw
    cx, cy, cz = now.center_enu_m
    if req.center_xy_enu_m is not None:
        cx, cy = req.center_xy_enu_m
    if req.z_m is not None:
        cz = req.z_m
    if max(abs(cx), abs(cy), abs(cz)) > MAX_POS_M:
        return "Orbit denied: centre absurd"
    v = orbit_speed(radius, speed if clockwise else -speed, f.xy_vel_max, a_max)
    return Circle((cx, cy, max(cz, 0.0)), radius, v, clockwise, yaw)


def inside_fence(v: VehicleBase, c: Circle) -> bool:
    """Every point of the circle inside the geofence (sampled every FENCE_STEP_M of its length)."""
    n = min(FENCE_POINTS_MAX, max(72, math.ceil(2.0 * math.pi * c.radius_m / FENCE_STEP_M)))
    cx, cy, cz = c.center_enu_m
    r = c.radius_m
    return all(
        v._inside((cx + r * math.cos(2.0 * math.pi * i / n), cy + r * math.sin(2.0 * math.pi * i / n), cz))
        for i in range(n)
    )


class OrbitMode(FlightMode):
    mode = Mode.ORBIT
    shaped = False  # the approach is shaped (v._shape), the circle is this mode's own reference
    disarmed_to = Mode.HOLD
    prevents_arming = True  # PX4's mode_requirements: ORBIT prevents arming

    def __init__(self) -> None:
        self.circle = Circle((0.0, 0.0, 0.0), RADIUS_MIN_M, START_SPEED_MPS, True, OrbitYaw.CENTER)
        self.approaching = True
        self.held_yaw = 0.0  # INITIAL: the heading when commanded; RC: when circling began
        self.phase = 0.0  # angle of the reference about the centre (ENU, from east, CCW), rad
        self.speed = 0.0  # the reference's tangential speed, ENU sign (> 0 counter-clockwise), m/s
        self.accel = 0.0  # and its rate, m/s^2
        self.climb = 0.0  # the circle's climb rate the throttle asks, ramped, m/s up

    def select(self, v: VehicleBase) -> Reply | None:
        return None if v.armed and v.motors is Motors.FLY else deny("Orbit denied: not flying")

    def enter(self, v: VehicleBase, prev: Mode) -> None:
        """FlightTaskOrbit::activate: a 1 m circle at 1 m/s clockwise about the vehicle, front to centre."""
        self.circle = fresh_circle(v)
        self.held_yaw = v.plant.x[YAW]
        self.approaching = True  # from the vehicle (the reference restarted there)
        self.climb = 0.0

    def _approach(self, v: VehicleBase) -> None:
        """Fly to the circle again from where the reference is now (its motion kept)."""
        self.approaching = True
        sp = v.sp
        v._ref = list(sp.pos_enu_m)
        v._ref_vel = list(sp.vel_enu_mps)
        v._ref_acc = sp.acc_enu_mps2
        v._yaw_ref = sp.yaw_rad

    def apply(self, v: VehicleBase, c: Circle, fresh: bool) -> None:
        """A command's circle: a new centre or radius is approached again; a new speed is ramped to."""
        old = self.circle
        self.circle = c
        self.held_yaw = v.plant.x[YAW]  # PX4: _initial_heading = the yaw when commanded
        if not fresh and (c.center_enu_m != old.center_enu_m or c.radius_m != old.radius_m):
            self._approach(v)

    def step(self, v: VehicleBase, t: float, x: State, dtn: float) -> None:
        if v.motors is not Motors.FLY:
            return
        self._sticks(v, dtn)
        c = self.circle
        if self.approaching:
            ref = (v._ref[0], v._ref[1], v._ref[2])
            goal = closest_on_circle(c.center_enu_m, c.radius_m, ref, v._yaw_ref)
            dx, dy = c.center_enu_m[0] - ref[0], c.center_enu_m[1] - ref[1]
            yaw = math.atan2(dy, dx) if math.hypot(dx, dy) > AT_CENTRE_M else v._yaw_ref
            v._go(goal, yaw)  # PX4's approach: to the closest point, front to the centre
            v._shape(dtn)
            if (v._ref[0], v._ref[1], v._ref[2]) == v._goal:
                self._start_circle(v)
            return
        self._circle_step(v, x, dtn)

    def _sticks(self, v: VehicleBase, dtn: float) -> None:
        """The orbit adjusted by the sticks over dtn (see the module docstring): PX4's
        _adjustParametersByStick and _sanitizeParams, then, circling, the throttle's climb and the RC yaw."""
        s, f = v.sticks(), v.cfg.flight
        c = self.circle
        pitch = expo_deadzone(s.pitch, f.xy_man_expo, f.hold_dz)
        roll = expo_deadzone(s.roll, f.xy_man_expo, f.hold_dz)
        if pitch or roll:
            r, speed = c.radius_m, c.speed_mps
            if c.yaw is OrbitYaw.TANGENT:
                sign = 1.0 if c.clockwise else -1.0
                r -= sign * roll * dtn * f.cruise_speed
                speed += sign * pitch * dtn * f.acc_hor
            else:
                r -= pitch * dtn * f.cruise_speed
                speed -= roll * dtn * f.acc_hor
            r = min(max(r, RADIUS_MIN_M), f.orbit_rad_max)
            c = replace(c, radius_m=r, speed_mps=orbit_speed(r, speed, f.xy_vel_max, _centripetal_max(v)))
        if not self.approaching:
            want = climb_rate(s.throttle, f.climb_speed, f.descent_speed, f.z_man_expo, f.hold_dz)
            step = (f.acc_up if want > self.climb else f.acc_down) * dtn  # (MPC_ACC_UP_MAX, _DOWN_MAX)
            self.climb += min(max(want - self.climb, -step), step)
            cx, cy, cz = c.center_enu_m
            cz += self.climb * dtn
            if cz <= 0.0:
                cz, self.climb = 0.0, 0.0
            if self.climb:
                c = replace(c, center_enu_m=(cx, cy, cz))
            if c.yaw is OrbitYaw.RC:
                rate = yaw_rate(s.yaw, math.radians(f.man_yaw_max), f.yaw_expo, f.hold_dz)
                self.held_yaw = wrap_pi(self.held_yaw + rate * dtn)
        self.circle = c

    def _start_circle(self, v: VehicleBase) -> None:
        c = self.circle
        self.approaching = False
        self.phase = math.atan2(v._ref[1] - c.center_enu_m[1], v._ref[0] - c.center_enu_m[0])
        self.speed = self.accel = 0.0  # PX4 resets the orbit's velocity slew rate to zero
        self.climb = 0.0
        if c.yaw is OrbitYaw.RC:
            self.held_yaw = v._yaw_ref

    def _circle_step(self, v: VehicleBase, x: State, dtn: float) -> None:
        """The reference dtn further along the circle: the tangential speed ramped toward the circle's
        (MPC_ACC_HOR, MPC_JERK_MAX), the centripetal acceleration s^2 / r fed forward."""
        c = self.circle
        r = c.radius_m
        lim = v._limits(v.cfg.flight.xy_vel_max)
        s0 = self.speed
        (s, _, _), (a, _, _) = ramp_velocity(
            (s0, 0.0, 0.0), (self.accel, 0.0, 0.0), (-c.speed_mps, 0.0, 0.0), lim, dtn
        )
        self.speed, self.accel = s, a
        self.phase = wrap_pi(self.phase + 0.5 * (s0 + s) / r * dtn)
        cos, sin = math.cos(self.phase), math.sin(self.phase)
        cx, cy, cz = c.center_enu_m
        pos = (cx + r * cos, cy + r * sin, cz)
        vel = (-s * sin, s * cos, self.climb)
        acc = (-s * s / r * cos - a * sin, -s * s / r * sin + a * cos, 0.0)
        want = circle_yaw(c, (x[X], x[Y], x[Z]), self.held_yaw, x[YAW])
        if c.yaw is OrbitYaw.UNCONTROLLED:
            yaw = want
        else:
            e = wrap_pi(want - v._yaw_ref)
            step = YAW_RATE_NAV_RADS * dtn
            yaw = want if abs(e) <= step else wrap_pi(v._yaw_ref + math.copysign(step, e))
        v._yaw_ref = yaw
        v._ref, v._ref_vel, v._ref_acc = list(pos), list(vel), acc
        v._goal = pos
        v.sp = Setpoint(pos, yaw, vel, acc)

    def status(self) -> OrbitStatus:
        c = self.circle
        return OrbitStatus(c.center_enu_m, c.radius_m, c.speed_mps >= 0.0, c.yaw)  # PX4's signNoZero


def orbit(v: VehicleBase, req: OrbitRequest) -> Reply:
    """MAV_CMD_DO_ORBIT: orbit (PX4's Commander switches to ORBIT, FlightTaskOrbit takes the values), or a
    refusal."""
    if not v.armed or v.motors is not Motors.FLY:
        return deny("Orbit denied: not flying")
    values = (req.radius_m, req.speed_mps, req.z_m, *(req.center_xy_enu_m or ()))
    if not finite(*(p for p in values if p is not None)):
        return deny("Orbit denied: parameter not finite")
    mode = v._modes[Mode.ORBIT]
    if not isinstance(mode, OrbitMode):
        return deny("Orbit not supported")
    orbiting = v.mode is Mode.ORBIT
    now = mode.circle if orbiting else fresh_circle(v)  # entering starts from FlightTaskOrbit::activate's
    c = resolve(now, req, orbiting, v.cfg.flight, _centripetal_max(v))
    if isinstance(c, str):
        return deny(c)
    if not inside_fence(v, c):
        return deny("Orbit denied: circle outside the geofence")
    if not orbiting:
        v._enter(Mode.ORBIT)
    mode.apply(v, c, fresh=not orbiting)
    return ACCEPTED


def orbit_status(v: VehicleBase) -> OrbitStatus | None:
    """The circle flown, in ORBIT mode."""
    mode = v._modes.get(Mode.ORBIT)
    return mode.status() if v.mode is Mode.ORBIT and isinstance(mode, OrbitMode) else None
