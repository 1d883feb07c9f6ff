"""Every MAVLink encoding `ground` uses, in one module: the pymavlink import (MAVLink 2, common dialect,
chosen by vfc.mavlink.pymav before the first import), the PX4 mode table, MAV_CMD numbers, the
SET_POSITION_TARGET type_mask bits, ENU <-> NED, degE7, the parameter codec and the disturbance
commands' frames.

The tables and conversions that are MAVLink's or PX4's, not vfc's (mode words, MAV_CMD numbers, the
bytewise parameter codec, yaw and vector frames), are vfc's pure edge module `vfc.mavlink.convert`
re-exported: one copy, and `ground` still flies any PX4 because none of it depends on vfc's vehicle.

Frames: inside `ground` everything is world ENU (x east, y north, z up), SI, ZYX Euler angles, as in vfc.
MAVLink's local frame is NED: north = y, east = x, down = -z; yaw_ned = pi/2 - yaw_enu; pitch flips sign.
"""

from __future__ import annotations

from types import ModuleType

from vfc.mavlink import pymav
from vfc.mavlink.convert import (
    PX4_MAIN_AUTO,
    PX4_MODES,
    enu_to_ned,
    euler_enu,
    flu_frd,
    ned_to_enu,
    param_decode,
    param_encode,
    quat_to_euler,
    yaw_enu_to_ned,
    yaw_ned_to_enu,
)
from vfc.mavlink.convert import px4_mode_name as mode_name
from vfc.mavlink.convert import px4_mode_word as custom_mode
from vfc.mavlink.mav_cmd import FAILURE_UNIT_MOTOR, FORCE_DISARM, MavCmd
from vfc.numeric import wrap_pi

# SET_POSITION_TARGET_LOCAL_NED type_mask bits (MAVLINK.md POSITION_TARGET_TYPEMASK).
MASK_POS = 0x0007
MASK_VEL = 0x0038
MASK_ACC = 0x01C0
MASK_YAW = 0x0400
MASK_YAW_RATE = 0x0800
DEG_E7 = 1e7  # degrees <-> MAVLink's integer degE7
LOCAL_E4 = 1e4  # metres <-> MISSION_ITEM_INT x/y of a local frame (1e-4 m)
# MAV_RESULT and MAV_LANDED_STATE names.
RESULTS = {
    0: "ACCEPTED",
    1: "TEMPORARILY_REJECTED",
    2: "DENIED",
    3: "UNSUPPORTED",
    4: "FAILED",
    5: "IN_PROGRESS",
    6: "CANCELLED",
}
LANDED = {0: "UNDEFINED", 1: "ON_GROUND", 2: "IN_AIR", 3: "TAKEOFF", 4: "LANDING"}

__all__ = [
    "DEG_E7",
    "FAILURE_UNIT_MOTOR",
    "FORCE_DISARM",
    "LANDED",
    "LOCAL_E4",
    "MASK_ACC",
    "MASK_POS",
    "MASK_VEL",
    "MASK_YAW",
    "MASK_YAW_RATE",
    "PX4_MAIN_AUTO",
    "PX4_MODES",
    "RESULTS",
    "MavCmd",
    "custom_mode",
    "enu_to_ned",
    "euler_enu",
    "force_pulse",
    "load",
    "mode_name",
    "ned_to_enu",
    "param_decode",
    "param_encode",
    "quat_to_euler",
    "torque_pulse",
    "wrap_pi",
    "yaw_enu_to_ned",
    "yaw_ned_to_enu",
]  # fmt: skip


def load() -> tuple[ModuleType, ModuleType]:
    """(mavutil, mavlink) of pymavlink, MAVLink 2, common dialect. Call this instead of importing."""
    mavutil = pymav.mavutil()
    return mavutil, mavutil.mavlink


def force_pulse(force_enu_n: tuple[float, float, float], duration_s: float) -> tuple[float, ...]:
    """MAV_CMD_USER_1's params of a force pulse given in world ENU: north, east, down N, duration s."""
    n, e, d = enu_to_ned(force_enu_n)
    return (n, e, d, duration_s)


def torque_pulse(torque_flu_nm: tuple[float, float, float], duration_s: float) -> tuple[float, ...]:
    """MAV_CMD_USER_2's params of a torque pulse about body FLU: about FRD x, y, z N m, duration s."""
    return (*flu_frd(*torque_flu_nm), duration_s)
