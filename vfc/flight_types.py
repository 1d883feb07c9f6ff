"""The live vehicle's vocabulary: flight modes, motor and landed states, command results, offboard
targets and mission items (world ENU, SI units). Value types only; `vfc.vehicle` holds the behaviour and
`vfc.mavlink` the encodings.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass

MAX_POS_M = 1e5  # a setpoint beyond these is absurd and ignored whole
MAX_VEL_MPS = 50.0
MAX_ACC_MPS2 = 50.0
MAX_YAW_RAD = 4.0 * math.pi
MAX_YAW_RATE_RADS = 20.0
MAX_BODY_RATE_RADS = 20.0  # an offboard body rate beyond this is absurd and ignored whole
MAX_THRUST_N = 1e4  # so is a collective thrust beyond this (or below zero)


class Mode(enum.Enum):
    """Flight modes (PX4's names; encodings live in vfc.mavlink)."""

    HOLD = "hold"
    TAKEOFF = "takeoff"
    MISSION = "mission"
    RTL = "rtl"
    LAND = "land"
    OFFBOARD = "offboard"
    ORBIT = "orbit"
    POSCTL = "posctl"  # Position: sticks command velocity, centred sticks hold position
    ALTCTL = "altctl"  # Altitude: sticks tilt, throttle commands climb rate
    STABILIZED = "stabilized"  # Stabilized: sticks tilt and yaw rate, throttle is collective thrust


class Landed(enum.Enum):
    ON_GROUND = "on_ground"
    TAKEOFF = "takeoff"
    IN_AIR = "in_air"
    LANDING = "landing"


class Motors(enum.Enum):
    OFF = "off"  # disarmed: zero torque, rotors spin down and stop
    IDLE = "idle"  # armed on the ground: a fixed idle torque, the controller waits
    FLY = "fly"  # the cascade drives the motors


class Result(enum.Enum):
    ACCEPTED = "accepted"
    DENIED = "denied"
    TEMPORARILY_REJECTED = "temporarily_rejected"
    UNSUPPORTED = "unsupported"
    FAILED = "failed"


class Severity(enum.IntEnum):
    """Syslog levels, as MAVLink's STATUSTEXT uses them."""

    EMERGENCY = 0
    CRITICAL = 2
    ERROR = 3
    WARNING = 4
    NOTICE = 5
    INFO = 6


@dataclass(frozen=True, slots=True)
class Reply:
    """What a command did: the result and, for a refusal, why (one line for a STATUSTEXT)."""

    result: Result
    text: str = ""

    @property
    def ok(self) -> bool:
        return self.result is Result.ACCEPTED


ACCEPTED = Reply(Result.ACCEPTED)


@dataclass(frozen=True, slots=True)
class OffboardTarget:
    """One offboard setpoint; None marks a field the sender does not control (world ENU, SI)."""

    pos_enu_m: tuple[float, float, float] | None = None
    vel_enu_mps: tuple[float, float, float] | None = None
    acc_enu_mps2: tuple[float, float, float] | None = None
    yaw_rad: float | None = None  # ENU yaw (from east, CCW)
    yaw_rate_rads: float | None = None  # about world z (up)


@dataclass(frozen=True, slots=True)
class Sticks:
    """One manual control input as PX4's manual_control_setpoint holds it (MAVLink's MANUAL_CONTROL is
    decoded at the edge, vfc.mavlink.convert.decode_sticks), the throttle as a 0..1 stick position."""

    roll: float  # right stick sideways, [-1, 1]: +1 full right (roll right, fly right)
    pitch: float  # right stick fore-aft, [-1, 1]: +1 full forward (nose down, fly forward)
    throttle: float  # left stick fore-aft, [0, 1]: 0 bottom, 0.5 centre, 1 top
    yaw: float  # left stick sideways, [-1, 1]: +1 full right (yaw clockwise seen from above)


CENTRED = Sticks(0.0, 0.0, 0.5, 0.0)  # every stick at rest (PX4's sticks without input)


@dataclass(frozen=True, slots=True)
class AttitudeTarget:
    """One offboard attitude or body-rate setpoint with a collective thrust (SET_ATTITUDE_TARGET):
    exactly one of euler_rad and rate_body_rads is given (body FLU, world ENU, SI)."""

    thrust_n: float  # collective thrust along body z (up), N
    euler_rad: tuple[float, float, float] | None = None  # roll, pitch (FLU), yaw (ENU), rad
    # (p, q, r) about body FLU, rad/s; None on an axis: the rate measured when the setpoint arrives (PX4)
    rate_body_rads: tuple[float | None, float | None, float | None] | None = None


class ItemKind(enum.Enum):
    WAYPOINT = "waypoint"
    TAKEOFF = "takeoff"
    LAND = "land"
    RTL = "rtl"
    SPEED = "speed"


@dataclass(frozen=True, slots=True)
class MissionItem:
    """One mission item the vehicle flies (world ENU, height above home); None: where the vehicle is."""

    seq: int  # index in the uploaded mission (reported when reached)
    kind: ItemKind
    xy_enu_m: tuple[float, float] | None = None
    z_m: float | None = None
    hold_s: float = 0.0  # wait at a waypoint, s
    accept_m: float = 0.0  # acceptance radius, m (0: NAV_ACC_RAD)
    yaw_rad: float | None = None
    speed_mps: float | None = None  # SPEED items
