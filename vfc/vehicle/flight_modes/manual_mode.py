"""What PX4's three manual modes share (Position, Altitude, Stabilized; one file each beside this):
selected only with a fresh manual control input when armed (PX4's mode requirement), the throttle
checks of arming, lifting off when the throttle asks, the yaw stick integrated into the yaw reference
and, for the climb-rate modes, the height reference the throttle stick moves (shaped within MPC_ACC_*
and MPC_JERK_MAX by vfc.control.reference.ramp_velocity, so no stick can flip the vehicle)."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, ClassVar

from vfc.control.manual import (
    TAKEOFF_THROTTLE,
    THROTTLE_ABOVE_CENTRE,
    THROTTLE_LOW,
    climb_rate,
    low_pass,
    yaw_rate,
)
from vfc.control.reference import ramp_velocity
from vfc.control.setpoint import Setpoint
from vfc.flight_types import Mode, Reply, Sticks
from vfc.numeric import wrap_pi
from vfc.plant.state import YAW, X, Y, Z
from vfc.vehicle.base import deny
from vfc.vehicle.flight_modes.base import FlightMode, State

if TYPE_CHECKING:
    from vfc.vehicle.base import VehicleBase

Vec3 = tuple[float, float, float]
YAW_RATE_ZERO_RADS = 1e-3  # the filtered yaw rate below this, the stick at rest: the heading holds


class ManualMode(FlightMode):
    """A mode flown by the sticks (vfc.vehicle.manual gives them, centred once the input is lost)."""

    shaped = False  # the mode sets v.sp (and v.att_sp) itself every navigator step
    label: ClassVar[str]  # PX4's name of the mode, for refusals
    climb_rate_mode: ClassVar[bool] = True  # the throttle asks a climb rate (False: collective thrust)

    def __init__(self) -> None:
        self._yaw_rate = 0.0  # filtered yaw rate asked, rad/s
        self._tilt = (0.0, 0.0)  # filtered right stick (pitch, roll), MC_MAN_TILT_TAU

    def _tilt_stick(self, v: VehicleBase, s: Sticks, dtn: float) -> tuple[float, float]:
        """The right stick (pitch, roll) through MC_MAN_TILT_TAU's first-order filter (StickTiltXY and
        mc_att_control's _man_x/y_input_filter); returns it."""
        tau = v.cfg.flight.man_tilt_tau
        p, r = self._tilt
        self._tilt = (low_pass(p, s.pitch, tau, dtn), low_pass(r, s.roll, tau, dtn))
        return self._tilt

    def select(self, v: VehicleBase) -> Reply | None:
        if v.armed and not v.manual_ok():
            return deny(f"{self.label} mode denied: no manual control input")
        return None

    def arm_denial(self, v: VehicleBase) -> str:
        if not v.manual_ok():
            return "Arming denied: no manual control input"
        throttle = v.sticks().throttle
        if self.climb_rate_mode and throttle > THROTTLE_ABOVE_CENTRE:
            return "Arming denied: throttle above center"
        if not self.climb_rate_mode and throttle >= THROTTLE_LOW:
            return "Arming denied: high throttle"
        return ""

    def enter(self, v: VehicleBase, prev: Mode) -> None:
        self._yaw_rate, self._tilt = 0.0, (0.0, 0.0)
        x = v.plant.x
        v.sp = Setpoint((x[X], x[Y], x[Z]), x[YAW])

    def lift_height(self, v: VehicleBase) -> float:
        """On the ground with the motors idle: lift off when the throttle passes 65 % (PX4's
        _checkTakeoff), the height asked then being above the ground."""
        return 1.0 if v.sticks().throttle > TAKEOFF_THROTTLE else 0.0

    def asked_height(self, v: VehicleBase) -> float:
        """The height reference, above it while the throttle makes it climb (a lift-off is no landing)."""
        z = v._ref[2]
        return z + 1.0 if v._ref_vel[2] > 0.0 else z

    def _rest(self, v: VehicleBase, x: State) -> None:
        """Not flying: the references wait at the vehicle."""
        v._ref = [x[X], x[Y], x[Z]]
        v._ref_vel = [0.0, 0.0, 0.0]
        v._ref_acc = (0.0, 0.0, 0.0)
        v._yaw_ref = x[YAW]
        self._yaw_rate = 0.0
        v.sp = Setpoint((x[X], x[Y], x[Z]), x[YAW])

    def _yaw(self, v: VehicleBase, s: Sticks, dtn: float) -> float:
        """The yaw reference moved by the yaw stick (StickYaw: expo, deadzone, MPC_MAN_Y_MAX, filtered
        by MPC_MAN_Y_TAU); returns it."""
        f = v.cfg.flight
        want = yaw_rate(s.yaw, math.radians(f.man_yaw_max), f.yaw_expo, f.hold_dz)
        r = low_pass(self._yaw_rate, want, f.man_yaw_tau, dtn)
        self._yaw_rate = 0.0 if want == 0.0 and abs(r) < YAW_RATE_ZERO_RADS else r
        v._yaw_ref = wrap_pi(v._yaw_ref + self._yaw_rate * dtn)
        return v._yaw_ref

    def _climb(self, v: VehicleBase, s: Sticks, vel_xy: tuple[float, float], dtn: float) -> None:
        """Move the reference: toward the horizontal velocity vel_xy and the climb rate the throttle asks
        (MPC_Z_VEL_MAX_UP/DN), within MPC_ACC_HOR, MPC_ACC_UP_MAX/DOWN_MAX and MPC_JERK_MAX; a reference
        that stops stays where it stopped (centred sticks hold). Never below the ground."""
        f = v.cfg.flight
        vz = climb_rate(s.throttle, f.climb_speed, f.descent_speed, f.z_man_expo, f.hold_dz)
        lim = v._limits(min(f.man_vel, f.xy_vel_max))
        rv = v._ref_vel
        vel, acc = ramp_velocity((rv[0], rv[1], rv[2]), v._ref_acc, (vel_xy[0], vel_xy[1], vz), lim, dtn)
        r = v._ref
        z = r[2] + vel[2] * dtn
        if z < 0.0:  # on the ground the reference stops
            z, vel, acc = 0.0, (vel[0], vel[1], 0.0), (acc[0], acc[1], 0.0)
        v._ref = [r[0] + vel[0] * dtn, r[1] + vel[1] * dtn, z]
        v._ref_vel = [vel[0], vel[1], vel[2]]
        v._ref_acc = acc
