"""The vehicle's per-tick status: one frozen snapshot the faces read (MAVLink streams, the Zenoh state
record, offboard decoding), as PX4's uORB topics decouple the flight core from mavlink_main.

SI units, world ENU, body FLU. Built on the first ask after a tick or a command (`Vehicle.status()`),
never inside the 1 kHz loop, so a tick nobody looks at costs nothing.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

from vfc.choices import OrbitYaw
from vfc.control.setpoint import Setpoint
from vfc.flight_types import Landed, Mode, Motors
from vfc.plant.state import EULER, POS, RATE, ROTORS, VEL

Vec3 = tuple[float, float, float]
Vec4 = tuple[float, float, float, float]


@dataclass(frozen=True, slots=True)
class OrbitStatus:
    """The circle an orbit flies (what ORBIT_EXECUTION_STATUS reports)."""

    center_enu_m: Vec3  # centre (x east, y north) and the circle's height above home, m
    radius_m: float  # > 0, m
    clockwise: bool  # the direction it flies, seen from above (MAVLink's positive radius)
    yaw: OrbitYaw  # the yaw behaviour


class VehicleStatus(NamedTuple):
    """What the vehicle is and does at t_s = k dt. Immutable; a NamedTuple rather than a frozen dataclass
    because it is built in the 1 kHz loop's time (0.3 us instead of 2 us for its 20 fields). Read it
    by field name; its order is not an interface."""

    k: int  # base ticks done
    t_s: float  # simulated time, s
    pos_enu_m: Vec3
    vel_enu_mps: Vec3
    euler_rad: Vec3  # roll, pitch, yaw (ZYX, ENU/FLU), rad
    rate_body_rads: Vec3  # p, q, r, body FLU, rad/s
    rotor_rads: Vec4  # w1..w4, rad/s
    tau_applied_nm: Vec4  # motor torques the plant took (after saturation and failures), N m
    tau_cmd_nm: Vec4  # motor torques the controller commanded, N m
    thrust_n: float  # collective thrust the position loop asks, N
    euler_cmd_rad: Vec3  # attitude the position loop asks (phi_d, theta_d, psi_d), rad
    setpoint: Setpoint  # what the position loop follows now
    mode: Mode
    armed: bool
    landed: Landed
    motors: Motors
    failed_motors: tuple[bool, bool, bool, bool]
    gps_failed: bool
    lost: bool  # the simulation diverged (plant frozen)
    crashed: bool  # flipped since the last (forced) arm
    orbit: OrbitStatus | None = None  # the circle, in ORBIT mode

    @property
    def yaw_rad(self) -> float:
        return self.euler_rad[2]

    @property
    def flying(self) -> bool:
        return self.motors is Motors.FLY

    @property
    def state_vector(self) -> tuple[float, ...]:
        """The 16 plant states in vfc.plant.state order (the Zenoh state record's layout)."""
        return (*self.pos_enu_m, *self.vel_enu_mps, *self.euler_rad, *self.rate_body_rads, *self.rotor_rads)


def pose_slices(x: tuple[float, ...]) -> tuple[Vec3, Vec3, Vec3, Vec3, Vec4]:
    """Position, velocity, Euler angles, body rates and rotor speeds of the flat state vector x."""
    return x[POS], x[VEL], x[EULER], x[RATE], x[ROTORS]  # type: ignore[return-value]
