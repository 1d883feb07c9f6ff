"""Offboard setpoints: SET_POSITION_TARGET_LOCAL_NED (frames LOCAL_NED, LOCAL_OFFSET_NED, BODY_NED,
BODY_OFFSET_NED) and SET_POSITION_TARGET_GLOBAL_INT decoded into the vehicle's OffboardTarget (ENU, SI),
SET_ATTITUDE_TARGET into its AttitudeTarget (FLU/ENU, thrust in N).

type_mask bits set mean "ignore": position 0x7, velocity 0x38, acceleration 0x1C0 (0x200 force is read
as acceleration), yaw 0x400, yaw rate 0x800. A group counts when all three of its bits are clear; a
partly masked group is refused. SET_ATTITUDE_TARGET's bits: decode_attitude.
"""

from __future__ import annotations

import math
from typing import Any

from vfc.flight_types import MAX_YAW_RAD, AttitudeTarget, OffboardTarget
from vfc.mavlink.convert import (
    Geo,
    euler_enu,
    quat_to_euler,
    vec_ned_to_enu,
    yaw_enu_to_ned,
    yaw_ned_to_enu,
)
from vfc.plant.state import State
from vfc.vehicle.status import VehicleStatus

POS, VEL, ACC, YAW, YAW_RATE = 0x7, 0x38, 0x1C0, 0x400, 0x800
LOCAL_NED, LOCAL_OFFSET_NED, BODY_NED, BODY_OFFSET_NED = 1, 7, 8, 9
GLOBAL_INT, GLOBAL_RELATIVE_ALT_INT, GLOBAL_TERRAIN_ALT_INT = 5, 6, 11
# ATTITUDE_TARGET_TYPEMASK: body roll, pitch, yaw rate ignored; thrust_body used; throttle, attitude ignored.
ROLL_RATE, PITCH_RATE, YAW_RATE_BODY, THRUST_BODY, THROTTLE, ATTITUDE = 0x01, 0x02, 0x04, 0x20, 0x40, 0x80
QUAT_NORM_TOL = 0.01  # a quaternion whose norm is farther than this from 1 is refused (not a rotation)


def _group(mask: int, bits: int) -> bool | None:
    """True: used, False: ignored, None: partly masked (refused)."""
    m = mask & bits
    return True if m == 0 else False if m == bits else None


def _rot(yaw_ned: float, f: float, r: float) -> tuple[float, float]:
    c, s = math.cos(yaw_ned), math.sin(yaw_ned)
    return f * c - r * s, f * s + r * c


def decode_local(msg: Any, now: VehicleStatus | State) -> OffboardTarget | str:
    """The target of a SET_POSITION_TARGET_LOCAL_NED, or why it is refused; now: where the vehicle is (its
    position and yaw; the offset and body frames are relative to them)."""
    frame, mask = msg.coordinate_frame, msg.type_mask
    if frame not in (LOCAL_NED, LOCAL_OFFSET_NED, BODY_NED, BODY_OFFSET_NED):
        return f"frame {frame} not supported"
    groups = [_group(mask, b) for b in (POS, VEL, ACC)]
    if None in groups:
        return f"type_mask {mask:#06x}: partly masked position/velocity/acceleration"
    use_pos, use_vel, use_acc = groups
    yaw_now = yaw_enu_to_ned(now.euler_rad[2])
    body = frame in (BODY_NED, BODY_OFFSET_NED)
    pos = vel = acc = None
    if use_pos:
        n, e, d = msg.x, msg.y, msg.z
        if frame == BODY_OFFSET_NED:
            n, e = _rot(yaw_now, n, e)
        if frame in (LOCAL_OFFSET_NED, BODY_OFFSET_NED):
            east, north, up = now.pos_enu_m
            n, e, d = n + north, e + east, d - up
        pos = vec_ned_to_enu(n, e, d)
    if use_vel:
        n, e = _rot(yaw_now, msg.vx, msg.vy) if body else (msg.vx, msg.vy)
        vel = vec_ned_to_enu(n, e, msg.vz)
    if use_acc:
        n, e = _rot(yaw_now, msg.afx, msg.afy) if body else (msg.afx, msg.afy)
        acc = vec_ned_to_enu(n, e, msg.afz)
    return _finish(pos, vel, acc, mask, msg.yaw, msg.yaw_rate)


def decode_global(msg: Any, geo: Geo) -> OffboardTarget | str:
    frame, mask = msg.coordinate_frame, msg.type_mask
    if frame not in (GLOBAL_INT, GLOBAL_RELATIVE_ALT_INT, GLOBAL_TERRAIN_ALT_INT):
        return f"frame {frame} not supported"
    groups = [_group(mask, b) for b in (POS, VEL, ACC)]
    if None in groups:
        return f"type_mask {mask:#06x}: partly masked position/velocity/acceleration"
    pos = vel = acc = None
    if groups[0]:
        xe, yn = geo.to_local(msg.lat_int * 1e-7, msg.lon_int * 1e-7)
        z = msg.alt - geo.alt0 if frame == GLOBAL_INT else msg.alt
        pos = (xe, yn, z)
    if groups[1]:
        vel = vec_ned_to_enu(msg.vx, msg.vy, msg.vz)
    if groups[2]:
        acc = vec_ned_to_enu(msg.afx, msg.afy, msg.afz)
    return _finish(pos, vel, acc, mask, msg.yaw, msg.yaw_rate)


def _finish(pos, vel, acc, mask: int, yaw: float, yaw_rate: float) -> OffboardTarget | str:
    use_yaw, use_rate = not mask & YAW, not mask & YAW_RATE
    if pos is None and vel is None and acc is None:
        return f"type_mask {mask:#06x}: no position, velocity or acceleration"
    if use_yaw and not (math.isfinite(yaw) and abs(yaw) <= MAX_YAW_RAD):
        return f"yaw {yaw!r}: not finite or absurd"
    return OffboardTarget(
        pos,
        vel,
        acc,
        yaw_ned_to_enu(yaw) if use_yaw else None,
        -yaw_rate if (use_rate and not use_yaw) else None,
    )


def decode_attitude(msg: Any, thrust_max_n: float) -> AttitudeTarget | str | None:
    """The target of a SET_ATTITUDE_TARGET as PX4 reads it (mavlink_receiver.cpp
    handle_message_set_attitude_target), why it is refused, or None when it asks nothing (PX4 then
    publishes nothing). thrust_max_n: the collective thrust a normalized thrust of 1 means.

    The attitude (bit 0x80 clear) wins over the body rates (roll and pitch rate bits clear; a yaw rate
    bit set leaves that axis to the vehicle); the thrust is `thrust` (0..1, collective along body z), or
    with THRUST_BODY_SET and an attitude -thrust_body[2] (FRD z; x and y a quadrotor cannot make; refused
    when the dialect does not carry the field), or 0 with THROTTLE_IGNORE (PX4 leaves thrust_body zero).
    A negative thrust (reversible vehicles) is 0 here; beyond [-1, 1] it is refused. With an attitude,
    body_yaw_rate is not used (PX4: a yaw feed-forward). Body rates FRD -> FLU: (p, -q, -r)."""
    mask = msg.type_mask
    use_att = not mask & ATTITUDE
    if not use_att and mask & (ROLL_RATE | PITCH_RATE):
        return None
    if use_att and mask & THRUST_BODY:
        body = getattr(msg, "thrust_body", None)  # a MAVLink 2 extension pymavlink 2.4's dialect lacks
        if body is None:
            return f"type_mask {mask:#04x}: THRUST_BODY_SET, and this dialect has no thrust_body"
        thrust = -float(body[2])
    else:
        thrust = 0.0 if mask & THROTTLE else float(msg.thrust)
    if not math.isfinite(thrust) or abs(thrust) > 1.0:
        return f"thrust {thrust!r}: not finite or beyond [-1, 1]"
    thrust_n = max(thrust, 0.0) * thrust_max_n
    if use_att:
        q = tuple(float(c) for c in msg.q)
        norm = math.sqrt(sum(c * c for c in q))
        if not (math.isfinite(norm) and abs(norm - 1.0) <= QUAT_NORM_TOL):
            return f"quaternion norm {norm!r}: not a rotation"
        w, x, y, z = (c / norm for c in q)
        return AttitudeTarget(thrust_n, euler_rad=euler_enu(*quat_to_euler((w, x, y, z))))
    p, q_, r = float(msg.body_roll_rate), float(msg.body_pitch_rate), float(msg.body_yaw_rate)
    return AttitudeTarget(thrust_n, rate_body_rads=(p, -q_, None if mask & YAW_RATE_BODY else -r))
