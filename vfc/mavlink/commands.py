"""The command protocol (COMMAND_LONG and COMMAND_INT): one COMMAND_ACK per command, resends answered
from a cache without acting twice, unknown commands UNSUPPORTED, NaN where a number is needed DENIED.

Disturbances (same names and units as the config's [scenario], frames as MAVLink's):
- MAV_CMD_USER_1 (31010): force pulse: param1..3 north, east, down force (N), param4 duration (s).
- MAV_CMD_USER_2 (31011): body torque pulse: param1..3 about body x forward, y right, z down (N m),
  param4 duration (s).
- MAV_CMD_USER_3 (31012): rotor torque d_i: param1..4 on rotors 1..4 (N m), param5 duration (s, 0 steady).
- MAV_CMD_INJECT_FAILURE (420): param1 101 (motor) or 4 (GPS), param2 0 ok / 1 off, param3 motor 1..4
  (0 all) or GPS 0/1;
  DENIED unless SYS_FAILURE_EN is 1, as PX4.

Requests (REQUEST_MESSAGE, capabilities, home, interval) are answered in full on every copy, as PX4
does: a client whose first answer was lost, or arrived before it listened, asks again and gets it.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

from vfc.choices import OrbitYaw
from vfc.flight_types import Mode, Reply, Result, Severity
from vfc.mavlink.convert import flu_frd, mode_from_px4, vec_ned_to_enu, yaw_ned_to_enu
from vfc.mavlink.links import Channel
from vfc.mavlink.mav_cmd import (
    FAILURE_UNIT_GPS,
    FAILURE_UNIT_MOTOR,
    FORCE_ARM,
    FORCE_DISARM,
    ORBIT_YAW_UNCHANGED,
    MavCmd,
)
from vfc.mavlink.mode_messages import AVAILABLE_MODES_ID
from vfc.mavlink.ports import Message, Ports
from vfc.numeric import finite
from vfc.vehicle.flight_modes.orbit import OrbitRequest, orbit

# An accepted command repeated by its sender within this (sim) time of its last copy is a resend.
DEDUP_S = 0.75
INT32_MAX = 0x7FFFFFFF
MIN_INTERVAL_S = 0.004  # SET_MESSAGE_INTERVAL faster than 250 Hz is clamped (no flood of our own)
RELATIVE_FRAMES = (3, 6, 10, 11)  # COMMAND_INT frames whose altitude is above home (else AMSL)

MAV_RESULT = {
    Result.ACCEPTED: 0,
    Result.TEMPORARILY_REJECTED: 1,
    Result.DENIED: 2,
    Result.UNSUPPORTED: 3,
    Result.FAILED: 4,
}


@dataclass(frozen=True, slots=True)
class Cmd:
    """A command as numbers: p1..p7 with p5, p6 as latitude/longitude degrees for COMMAND_INT's x, y."""

    command: int
    p: tuple[float, float, float, float, float, float, float]
    frame: int  # COMMAND_INT's frame; COMMAND_LONG: 0 (global, AMSL)
    src: tuple[int, int]

    @classmethod
    def from_msg(cls, msg: Message) -> Cmd:
        src = (msg.get_srcSystem(), msg.get_srcComponent())
        if msg.get_type() == "COMMAND_INT":
            x = math.nan if msg.x == INT32_MAX else msg.x * 1e-7
            y = math.nan if msg.y == INT32_MAX else msg.y * 1e-7
            p = (msg.param1, msg.param2, msg.param3, msg.param4, x, y, msg.z)
            return cls(msg.command, p, msg.frame, src)
        p = (msg.param1, msg.param2, msg.param3, msg.param4, msg.param5, msg.param6, msg.param7)
        return cls(msg.command, p, 0, src)


Handler = Callable[[Ports, Channel, Cmd], Reply]


def _nan_denied(*idx: int) -> Callable[[Handler], Handler]:
    """Decorator: DENIED when any of params idx (1-based) is not a finite number."""

    def wrap(fn: Handler) -> Handler:
        def run(ap: Ports, ch: Channel, cmd: Cmd) -> Reply:
            if not finite(*(cmd.p[i - 1] for i in idx)):
                return Reply(Result.DENIED, f"Command {cmd.command}: param {idx} must be numbers")
            return fn(ap, ch, cmd)

        return run

    return wrap


@_nan_denied(1)
def _arm(ap: Ports, ch: Channel, cmd: Cmd) -> Reply:
    # param2 NaN is "not given" (MAVSDK 4 sends NaN in every unused param): a plain arm/disarm.
    if math.isinf(cmd.p[1]):
        return Reply(Result.DENIED, f"Command {cmd.command}: param 2 must be a number")
    v = ap.vehicle
    if cmd.p[0] >= 0.5:
        return v.arm(force=cmd.p[1] == FORCE_ARM)
    return v.disarm(force=cmd.p[1] == FORCE_DISARM)


def _alt_local(ap: Ports, cmd: Cmd, value: float) -> float | None:
    """Altitude param -> height above home: AMSL (PX4; COMMAND_INT frame 0/5) or relative (frame 3/6)."""
    if not math.isfinite(value):
        return None
    return value if cmd.frame in RELATIVE_FRAMES else value - ap.geo().alt0


def _takeoff(ap: Ports, ch: Channel, cmd: Cmd) -> Reply:
    if math.isinf(cmd.p[6]):
        return Reply(Result.DENIED, "Takeoff denied: altitude not finite")
    return ap.vehicle.takeoff(_alt_local(ap, cmd, cmd.p[6]))


def _land(ap: Ports, ch: Channel, cmd: Cmd) -> Reply:
    return ap.vehicle.land()


def _rtl(ap: Ports, ch: Channel, cmd: Cmd) -> Reply:
    return ap.vehicle.rtl()


@_nan_denied(1, 2, 3)
def _set_mode(ap: Ports, ch: Channel, cmd: Cmd) -> Reply:
    return set_mode(ap, int(cmd.p[0]), int(cmd.p[1]), int(cmd.p[2]))


def set_mode(ap: Ports, base: int, main: int, sub: int) -> Reply:
    """DO_SET_MODE and SET_MODE: PX4's (base, main, sub) mode to one of the vehicle's."""
    if not base & 1:
        return Reply(Result.DENIED, "Mode denied: only PX4 custom modes")
    mode = mode_from_px4(main, sub)
    if mode is None:
        return Reply(Result.DENIED, f"Mode {main}.{sub} not available")
    return ap.vehicle.set_mode(mode)


def _reposition(ap: Ports, ch: Channel, cmd: Cmd) -> Reply:
    p = cmd.p
    if any(math.isinf(v) for v in p):
        return Reply(Result.DENIED, "Reposition denied: infinite parameter")
    xy = ap.geo().to_local(p[4], p[5]) if finite(p[4], p[5]) else None
    yaw = yaw_ned_to_enu(p[3]) if math.isfinite(p[3]) else None  # radians, as PX4 and QGC/MAVSDK
    if math.isfinite(p[0]) and p[0] > 0.0:
        ap.vehicle.set_speed(p[0])
    return ap.vehicle.reposition(xy, _alt_local(ap, cmd, p[6]), yaw)


def _orbit(ap: Ports, ch: Channel, cmd: Cmd) -> Reply:
    """DO_ORBIT, as PX4's FlightTaskOrbit reads it: param1 radius (sign: direction), param2 speed, param3
    ORBIT_YAW_BEHAVIOUR, params 5-7 the centre (lat, lon, altitude AMSL whatever the frame: PX4 takes
    param7 as AMSL); NaN keeps the current (or a fresh orbit's) value. param4 (orbits) PX4 ignores."""
    p = cmd.p
    if any(math.isinf(v) for v in p):
        return Reply(Result.DENIED, "Orbit denied: infinite parameter")
    yaw_code = round(p[2]) if math.isfinite(p[2]) else None
    yaws = list(OrbitYaw)
    req = OrbitRequest(
        radius_m=p[0] if math.isfinite(p[0]) else None,
        speed_mps=p[1] if math.isfinite(p[1]) else None,
        yaw=None
        if yaw_code is None or yaw_code == ORBIT_YAW_UNCHANGED
        else (
            yaws[yaw_code] if 0 <= yaw_code < len(yaws) else OrbitYaw.CENTER  # PX4's default branch
        ),
        yaw_unchanged=yaw_code == ORBIT_YAW_UNCHANGED,
        center_xy_enu_m=ap.geo().to_local(p[4], p[5]) if finite(p[4], p[5]) else None,
        z_m=p[6] - ap.geo().alt0 if math.isfinite(p[6]) else None,
    )
    return orbit(ap.vehicle, req)


@_nan_denied(2)
def _change_speed(ap: Ports, ch: Channel, cmd: Cmd) -> Reply:
    if cmd.p[1] < 0.0:
        return Reply(Result.ACCEPTED)  # -1: no change
    return ap.vehicle.set_speed(cmd.p[1])


def _mission_start(ap: Ports, ch: Channel, cmd: Cmd) -> Reply:
    """Mission mode from item param1 and, on the ground, arm (PX4's Commander does both)."""
    first = int(cmd.p[0]) if math.isfinite(cmd.p[0]) and cmd.p[0] >= 0 else 0
    v = ap.vehicle
    reply = v.mission_start(first)
    return v.arm() if reply.ok and not v.armed else reply


def _get_home(ap: Ports, ch: Channel, cmd: Cmd) -> Reply:
    ap.out.after_ack(ch, ap.streams.home_position())
    return Reply(Result.ACCEPTED)


@_nan_denied(1, 2)
def _set_interval(ap: Ports, ch: Channel, cmd: Cmd) -> Reply:
    msgid, us = int(cmd.p[0]), cmd.p[1]
    interval = None if us == 0 else (-1.0 if us < 0 else max(us * 1e-6, MIN_INTERVAL_S))
    if not ap.streams.set_interval(ch, msgid, interval):
        return Reply(Result.DENIED, f"Message {msgid}: not a stream vfc sends")
    return Reply(Result.ACCEPTED)


@_nan_denied(1)
def _get_interval(ap: Ports, ch: Channel, cmd: Cmd) -> Reply:
    msgid = int(cmd.p[0])
    if not ap.streams.sends(msgid):
        return Reply(Result.DENIED, f"Message {msgid}: not a stream vfc sends")
    s = ap.streams.interval_s(ch, msgid)
    ap.out.after_ack(ch, ap.out.d.MAVLink_message_interval_message(msgid, round(s * 1e6) if s > 0 else -1))
    return Reply(Result.ACCEPTED)


@_nan_denied(1)
def _request_message(ap: Ports, ch: Channel, cmd: Cmd) -> Reply:
    msgid = int(cmd.p[0])
    if msgid == AVAILABLE_MODES_ID:  # param2: mode index, 0 all (PX4's mavlink module, QGC asks 1..N)
        index = round(cmd.p[1]) if math.isfinite(cmd.p[1]) else -1
        msgs = ap.streams.available_modes(index)
        if not msgs:
            return Reply(Result.DENIED, f"AVAILABLE_MODES: no mode {index}")
    else:
        msg = ap.streams.build(msgid)
        if msg is None:
            return Reply(Result.DENIED, f"Message {msgid}: vfc does not send it")
        msgs = [msg]
    for m in msgs:
        ap.out.after_ack(ch, m)
    return Reply(Result.ACCEPTED)


def _request_caps(ap: Ports, ch: Channel, cmd: Cmd) -> Reply:
    ap.out.after_ack(ch, ap.streams.autopilot_version())
    return Reply(Result.ACCEPTED)


@_nan_denied(1, 2, 3, 4)
def _user_force(ap: Ports, ch: Channel, cmd: Cmd) -> Reply:
    n, e, d, dur = cmd.p[:4]
    return ap.vehicle.force_pulse(vec_ned_to_enu(n, e, d), dur)


@_nan_denied(1, 2, 3, 4)
def _user_torque(ap: Ports, ch: Channel, cmd: Cmd) -> Reply:
    tx, ty, tz, dur = cmd.p[:4]
    return ap.vehicle.torque_pulse(flu_frd(tx, ty, tz), dur)


@_nan_denied(1, 2, 3, 4, 5)
def _user_rotor(ap: Ports, ch: Channel, cmd: Cmd) -> Reply:
    return ap.vehicle.rotor_torque(cmd.p[:4], cmd.p[4])


@_nan_denied(1, 2, 3)
def _inject_failure(ap: Ports, ch: Channel, cmd: Cmd) -> Reply:
    if not ap.vehicle.cfg.flight.failure_inject:
        return Reply(Result.DENIED, "Failure injection disabled (SYS_FAILURE_EN 0)")
    unit, kind, inst = (int(v) for v in cmd.p[:3])
    if unit not in (FAILURE_UNIT_GPS, FAILURE_UNIT_MOTOR):
        return Reply(Result.UNSUPPORTED, f"Failure unit {unit}: only GPS (4) and motors (101)")
    if kind not in (0, 1):
        return Reply(Result.UNSUPPORTED, f"Failure type {kind}: only 0 (ok) and 1 (off)")
    if unit == FAILURE_UNIT_GPS:
        if inst not in (0, 1):
            return Reply(Result.DENIED, f"GPS {inst}: there is one (instance 0 or 1)")
        return ap.vehicle.fail_gps(kind == 1)
    return ap.vehicle.fail_motor(inst, kind == 1)


HANDLERS: dict[int, Handler] = {
    MavCmd.COMPONENT_ARM_DISARM: _arm,
    MavCmd.NAV_TAKEOFF: _takeoff,
    MavCmd.NAV_LAND: _land,
    MavCmd.NAV_RETURN_TO_LAUNCH: _rtl,
    MavCmd.DO_SET_MODE: _set_mode,
    MavCmd.DO_REPOSITION: _reposition,
    MavCmd.DO_ORBIT: _orbit,
    MavCmd.DO_CHANGE_SPEED: _change_speed,
    MavCmd.MISSION_START: _mission_start,
    MavCmd.GET_HOME_POSITION: _get_home,
    MavCmd.GET_MESSAGE_INTERVAL: _get_interval,
    MavCmd.SET_MESSAGE_INTERVAL: _set_interval,
    MavCmd.REQUEST_MESSAGE: _request_message,
    MavCmd.REQUEST_AUTOPILOT_CAPABILITIES: _request_caps,
    MavCmd.USER_1: _user_force,
    MavCmd.USER_2: _user_torque,
    MavCmd.USER_3: _user_rotor,
    MavCmd.INJECT_FAILURE: _inject_failure,
}
QUERIES = frozenset(  # answered on every copy, never deduplicated
    (MavCmd.GET_HOME_POSITION, MavCmd.GET_MESSAGE_INTERVAL, MavCmd.REQUEST_MESSAGE,
     MavCmd.REQUEST_AUTOPILOT_CAPABILITIES)
)  # fmt: skip


class CommandService:
    """Runs commands once and answers every copy with one COMMAND_ACK."""

    def __init__(self, ports: Ports) -> None:
        self.ap = ports
        self._last: dict[tuple[int, int, int], tuple[int, bytes, float, int]] = {}

    def handle(self, ch: Channel, msg: Message) -> None:
        cmd = Cmd.from_msg(msg)
        key = (ch.index, *cmd.src)
        sig = repr((cmd.p, cmd.frame)).encode()
        t = self.ap.vehicle.t
        last = self._last.get(key)
        if (
            last is not None
            and last[0] == cmd.command
            and last[1] == sig
            and t - last[2] <= DEDUP_S
            and cmd.command not in QUERIES
        ):
            self._last[key] = (cmd.command, sig, t, last[3])
            self._ack(ch, cmd, last[3])  # a resend of an accepted command: same answer, no second action
            return
        handler = HANDLERS.get(cmd.command)
        if handler is None:
            reply = Reply(Result.UNSUPPORTED)
        else:
            reply = handler(self.ap, ch, cmd)
        result = MAV_RESULT[reply.result]
        if reply.ok:
            self._last[key] = (cmd.command, sig, t, result)
        else:
            self._last.pop(key, None)  # a refusal did nothing: a retry is judged afresh
        self._ack(ch, cmd, result)
        if reply.text:
            sev = Severity.INFO if reply.ok else Severity.WARNING
            self.ap.out.statustext(sev, reply.text)
        self.ap.out.flush_after_ack(ch)

    def _ack(self, ch: Channel, cmd: Cmd, result: int) -> None:
        ch.send(self.ap.out.d.MAVLink_command_ack_message(cmd.command, result, 0, 0, cmd.src[0], cmd.src[1]))


__all__ = ["HANDLERS", "CommandService", "Mode", "set_mode"]
