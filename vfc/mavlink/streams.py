"""Telemetry: each stream's message built from the vehicle's status (SI, ENU) into MAVLink units and
frames, and its default rate; `vfc.mavlink.scheduler` sends what is due on each channel.

A stream from outside vfc is a `Stream` (message id, a builder of the message from the VehicleStatus
alone, a default rate) given to `Telemetry.register` (or `RunOptions.streams`, `LiveSim(streams=...)`,
`Autopilot.add_stream` on a running vehicle): it then streams, answers SET_MESSAGE_INTERVAL,
GET_MESSAGE_INTERVAL and REQUEST_MESSAGE, per link, as the built-in ones do (tests/test_extension.py).
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from types import ModuleType
from typing import Any

from vfc.errors import VfcError
from vfc.flight_types import Mode
from vfc.mavlink.convert import (
    LANDED_STATE,
    Geo,
    euler_ned,
    px4_custom_mode,
    quaternion,
    thrust_max_n,
    yaw_enu_to_ned,
)
from vfc.mavlink.mode_messages import CURRENT_MODE_ID, ModeMessages
from vfc.vehicle import Vehicle, VehicleStatus

log = logging.getLogger("vfc.mavlink")
BATTERY_V = 16.2  # the simulated battery is ideal: full and at this voltage
SENSORS = (
    1
    | 2
    | 4
    | 8
    | 32  # gyro, accel, mag, baro, GPS
    | 1024
    | 2048
    | 4096
    | 8192
    | 16384
    | 32768  # rate, attitude, yaw, altitude, xy control, motors
    | 0x200000
    | 0x2000000  # AHRS, battery
)
PREARM_CHECK = 0x10000000
# HEARTBEAT base_mode of every vfc mode (all are PX4 AUTO modes or OFFBOARD): custom mode (1) with the
# stabilize (16), guided (8) and auto (4) flags, as PX4's get_mavlink_navigation_mode sets them for
# AUTO_* and OFFBOARD (mavlink_messages.cpp); tools read them (mavsummarize: "Autonomous sections").
# Armed adds MAV_MODE_FLAG_SAFETY_ARMED (128): 29 disarmed, 157 armed.
HEARTBEAT_BASE_MODE = 1 | 4 | 8 | 16
# PX4's base_mode flags of the modes that are not AUTO (get_mavlink_navigation_mode): custom (1),
# guided (8), stabilize (16), manual input (64): 89 Position and Orbit, 81 Altitude and Stabilized.
BASE_MODE_OF: dict[Mode, int] = {
    Mode.ORBIT: 1 | 8 | 16 | 64,
    Mode.POSCTL: 1 | 8 | 16 | 64,
    Mode.ALTCTL: 1 | 16 | 64,
    Mode.STABILIZED: 1 | 16 | 64,
}
MOTOR_OUTPUTS = 32768
GPS_SENSOR = 32

# Message id -> default rate (Hz); SET_MESSAGE_INTERVAL changes them per link.
DEFAULT_HZ: dict[int, float] = {
    0: 1.0,  # HEARTBEAT
    1: 1.0,  # SYS_STATUS
    2: 1.0,  # SYSTEM_TIME
    24: 5.0,  # GPS_RAW_INT
    30: 50.0,  # ATTITUDE
    31: 10.0,  # ATTITUDE_QUATERNION
    32: 30.0,  # LOCAL_POSITION_NED
    33: 10.0,  # GLOBAL_POSITION_INT
    83: 2.0,  # ATTITUDE_TARGET: the controller's commanded attitude and thrust (PX4's normal-mode 2 Hz)
    42: 1.0,  # MISSION_CURRENT
    74: 4.0,  # VFR_HUD
    141: 10.0,  # ALTITUDE
    147: 0.5,  # BATTERY_STATUS
    242: 0.5,  # HOME_POSITION
    245: 1.0,  # EXTENDED_SYS_STATE
    375: 10.0,  # ACTUATOR_OUTPUT_STATUS: rotor speeds (rad/s) and motor torques (N m)
    360: 2.0,  # ORBIT_EXECUTION_STATUS, while orbiting (PX4's mavlink_main normal mode: 2 Hz)
}


MAX_MSGID = 0xFFFFFF  # MAVLink 2 message ids are 24 bits


@dataclass(frozen=True, slots=True)
class Stream:
    """A telemetry stream added from outside vfc: `build(status, dialect)` makes its pymavlink message from
    the vehicle's status alone (dialect: pymavlink's MAVLink 2 `common`, vfc.mavlink.pymav.dialect());
    default_hz > 0 streams it on every link at that rate, 0 sends it only when asked (REQUEST_MESSAGE,
    SET_MESSAGE_INTERVAL)."""

    msgid: int
    build: Callable[[VehicleStatus, ModuleType], Any]
    default_hz: float = 0.0


class Telemetry:
    """Builds stream messages from a vehicle; `build(msgid)` returns a pymavlink message or None."""

    def __init__(
        self, dialect: Any, vehicle: Vehicle, geo: Geo, boot_unix_us: int, streams: Iterable[Stream] = ()
    ) -> None:
        self.d = dialect
        self.v = vehicle
        self.geo = geo
        self.boot_unix_us = boot_unix_us
        self.builders: dict[int, Callable[[], Any]] = {
            0: self.heartbeat,
            1: self.sys_status,
            2: self.system_time,
            24: self.gps_raw_int,
            30: self.attitude,
            31: self.attitude_quaternion,
            32: self.local_position_ned,
            33: self.global_position_int,
            83: self.attitude_target,
            85: self.position_target_local_ned,  # on request (SET_MESSAGE_INTERVAL / REQUEST_MESSAGE)
            42: self.mission_current,
            74: self.vfr_hud,
            141: self.altitude,
            147: self.battery_status,
            148: self.autopilot_version,
            242: self.home_position,
            245: self.extended_sys_state,
            375: self.actuator_output_status,
            360: self.orbit_execution_status,
        }
        self.modes = ModeMessages(vehicle)
        self.builders[CURRENT_MODE_ID] = self.modes.current  # on request (REQUEST_MESSAGE)
        self.available_modes = self.modes.available  # AVAILABLE_MODES: one message per mode
        self.default_hz: dict[int, float] = dict(DEFAULT_HZ)  # the streams sent without being asked
        p = vehicle.plant.params
        self._thrust_max = thrust_max_n(p.b, p.km, p.cv, p.tau_h)  # the throttle is thrust over it

        for stream in streams:
            self.register(stream)

    def register(self, stream: Stream) -> None:
        """Send `stream` like a built-in one (before the links open; `Autopilot.add_stream` once they are).
        A message id vfc already sends, or a rate that is not a finite number >= 0, is refused. When its
        builder raises, the message is not sent that time (logged) and REQUEST_MESSAGE is denied."""
        msgid, hz = stream.msgid, stream.default_hz
        if not 0 <= msgid <= MAX_MSGID:
            raise VfcError(f"stream {msgid}: not a MAVLink message id")
        if msgid in self.builders:
            raise VfcError(f"stream {msgid}: vfc already sends this message")
        if not (math.isfinite(hz) and hz >= 0.0):
            raise VfcError(f"stream {msgid}: default rate {hz} Hz must be a finite number >= 0")
        status, d, build = self.v.status, self.d, stream.build

        failures = [0]

        def built() -> Any:
            try:
                return build(status(), d)
            except Exception:  # a bug in a user's builder must not stop the vehicle: not sent this time
                if not failures[0]:
                    log.exception("stream %d: its builder failed (logged once)", msgid)
                failures[0] += 1
                return None

        self.builders[msgid] = built
        if hz > 0.0:
            self.default_hz[msgid] = hz

    def build(self, msgid: int) -> Any:
        b = self.builders.get(msgid)
        return b() if b else None

    def _ms(self) -> int:
        return round(self.v.t * 1e3) & 0xFFFFFFFF

    def _us(self) -> int:
        return round(self.v.t * 1e6)

    def heartbeat(self) -> Any:
        s = self.v.status()
        d = self.d
        base = BASE_MODE_OF.get(s.mode, HEARTBEAT_BASE_MODE)
        base |= d.MAV_MODE_FLAG_SAFETY_ARMED if s.armed else 0
        if s.lost or s.crashed:
            status = d.MAV_STATE_EMERGENCY
        else:
            status = d.MAV_STATE_ACTIVE if s.armed else d.MAV_STATE_STANDBY
        return d.MAVLink_heartbeat_message(
            d.MAV_TYPE_QUADROTOR, d.MAV_AUTOPILOT_PX4, base, px4_custom_mode(s.mode), status, 3
        )

    def sys_status(self) -> Any:
        s = self.v.status()
        health = SENSORS | PREARM_CHECK
        if any(s.failed_motors):
            health &= ~(MOTOR_OUTPUTS | PREARM_CHECK)
        if s.gps_failed:
            health &= ~(GPS_SENSOR | PREARM_CHECK)
        if s.lost:
            health &= ~PREARM_CHECK
        load = 0
        return self.d.MAVLink_sys_status_message(
            SENSORS | PREARM_CHECK,
            SENSORS | PREARM_CHECK,
            health,
            load,
            round(BATTERY_V * 1000),
            -1,
            100,
            0,
            0,
            0,
            0,
            0,
            0,
            0,
            0,
            0,
        )

    def system_time(self) -> Any:
        return self.d.MAVLink_system_time_message(self.boot_unix_us + self._us(), self._ms())

    def _global(self, s: VehicleStatus) -> tuple[int, int, int]:
        e, n, u = s.pos_enu_m
        lat, lon = self.geo.e7(e, n)
        return lat, lon, round((self.geo.alt0 + u) * 1000.0)

    def gps_raw_int(self) -> Any:
        s = self.v.status()
        ve, vn, _ = s.vel_enu_mps
        lat, lon, alt = self._global(s)
        gs = math.hypot(ve, vn)
        cog = round(math.degrees(math.atan2(ve, vn)) % 360.0 * 100.0) if gs > 0.1 else 65535
        fix, sats = (0, 0) if s.gps_failed else (3, 12)
        return self.d.MAVLink_gps_raw_int_message(
            self._us(),
            fix,
            lat,
            lon,
            alt,
            80,
            120,
            round(gs * 100.0),
            cog % 36000 if cog != 65535 else cog,
            sats,
            alt,
            500,
            800,
            100,
            0,
            0,
        )

    def attitude(self) -> Any:
        s = self.v.status()
        roll, pitch, yaw = euler_ned(*s.euler_rad)
        p, q, r = s.rate_body_rads
        return self.d.MAVLink_attitude_message(self._ms(), roll, pitch, yaw, p, -q, -r)

    def attitude_target(self) -> Any:
        """The attitude the position loop asks (phi_d, theta_d, psi_d) and T over its maximum; body rates
        are not given (type_mask bits 0-2 set)."""
        s = self.v.status()
        flying = s.flying
        roll, pitch, yaw = euler_ned(*(s.euler_cmd_rad if flying else s.euler_rad))
        thr = min(s.thrust_n / self._thrust_max, 1.0) if flying else 0.0
        return self.d.MAVLink_attitude_target_message(
            self._ms(), 0b0000_0111, quaternion(roll, pitch, yaw), 0.0, 0.0, 0.0, thr
        )

    def attitude_quaternion(self) -> Any:
        s = self.v.status()
        q = quaternion(*euler_ned(*s.euler_rad))
        p, qr, r = s.rate_body_rads
        return self.d.MAVLink_attitude_quaternion_message(
            self._ms(), q[0], q[1], q[2], q[3], p, -qr, -r, [0.0, 0.0, 0.0, 0.0]
        )

    def local_position_ned(self) -> Any:
        s = self.v.status()
        (e, n, u), (ve, vn, vu) = s.pos_enu_m, s.vel_enu_mps
        return self.d.MAVLink_local_position_ned_message(self._ms(), n, e, -u, vn, ve, -vu)

    def position_target_local_ned(self) -> Any:
        """The setpoint the position loop follows now (whatever its source), in LOCAL_NED."""
        sp = self.v.status().setpoint
        (x, y, z), (vx, vy, vz), (ax, ay, az) = sp.pos_enu_m, sp.vel_enu_mps, sp.acc_enu_mps2
        return self.d.MAVLink_position_target_local_ned_message(
            self._ms(), 1, 0x0800, y, x, -z, vy, vx, -vz, ay, ax, -az, yaw_enu_to_ned(sp.yaw_rad), 0.0
        )

    def global_position_int(self) -> Any:
        s = self.v.status()
        ve, vn, vu = s.vel_enu_mps
        lat, lon, alt = self._global(s)
        hdg = round(math.degrees(yaw_enu_to_ned(s.yaw_rad)) % 360.0 * 100.0) % 36000
        return self.d.MAVLink_global_position_int_message(
            self._ms(),
            lat,
            lon,
            alt,
            round(s.pos_enu_m[2] * 1000.0),
            round(vn * 100),
            round(ve * 100),
            round(-vu * 100),
            hdg,
        )

    def mission_current(self) -> Any:
        v = self.v
        n = len(v.mission)
        if n == 0:
            state = 1
        elif v.mission_index >= n:
            state = 5
        else:
            state = 3 if v.mode is Mode.MISSION else 2
        return self.d.MAVLink_mission_current_message(
            v.current_seq, n, state, 1 if v.mode is Mode.MISSION else 0
        )

    def vfr_hud(self) -> Any:
        st = self.v.status()
        ve, vn, vu = st.vel_enu_mps
        s = self.v.cfg.scenario
        air = math.sqrt((ve - s.wind_x) ** 2 + (vn - s.wind_y) ** 2 + (vu - s.wind_z) ** 2)
        hdg = round(math.degrees(yaw_enu_to_ned(st.yaw_rad)) % 360.0) % 360
        thr = st.thrust_n / self._thrust_max * 100.0 if st.flying else 0.0
        return self.d.MAVLink_vfr_hud_message(
            air, math.hypot(ve, vn), hdg, max(0, min(100, round(thr))), self.geo.alt0 + st.pos_enu_m[2], vu
        )

    def altitude(self) -> Any:
        z = self.v.status().pos_enu_m[2]
        amsl = self.geo.alt0 + z
        return self.d.MAVLink_altitude_message(self._us(), amsl, amsl, z, z, math.nan, z)

    def battery_status(self) -> Any:
        cell = round(BATTERY_V / 4 * 1000)
        return self.d.MAVLink_battery_status_message(
            0, 1, 3, 32767, [cell] * 4 + [65535] * 6, -1, -1, -1, 100, 0, 1, [0, 0, 0, 0], 0, 0
        )

    def home_position(self) -> Any:
        lat, lon = round(self.geo.lat0 * 1e7), round(self.geo.lon0 * 1e7)
        return self.d.MAVLink_home_position_message(
            lat,
            lon,
            round(self.geo.alt0 * 1000.0),
            0.0,
            0.0,
            0.0,
            [1.0, 0.0, 0.0, 0.0],
            0.0,
            0.0,
            0.0,
            self._us(),
        )

    def extended_sys_state(self) -> Any:
        return self.d.MAVLink_extended_sys_state_message(0, LANDED_STATE[self.v.status().landed])

    def actuator_output_status(self) -> Any:
        s = self.v.status()
        vals = [*s.rotor_rads, *s.tau_applied_nm, *s.tau_cmd_nm]
        return self.d.MAVLink_actuator_output_status_message(self._us(), 0xFFF, vals + [0.0] * 20)

    def orbit_execution_status(self) -> Any:
        """The circle flown (None, so not sent, outside ORBIT), as PX4's orbit_status: radius signed
        (> 0 clockwise), MAV_FRAME_GLOBAL, centre latitude and longitude degE7, its altitude AMSL."""
        o = self.v.status().orbit
        if o is None:
            return None
        x, y, z = o.center_enu_m
        lat, lon = self.geo.e7(x, y)
        radius = o.radius_m if o.clockwise else -o.radius_m
        amsl = self.geo.alt0 + z
        return self.d.MAVLink_orbit_execution_status_message(self._us(), radius, 0, lat, lon, amsl)

    def autopilot_version(self) -> Any:
        from vfc import __version__

        d = self.d
        caps = (
            d.MAV_PROTOCOL_CAPABILITY_MAVLINK2
            | d.MAV_PROTOCOL_CAPABILITY_MISSION_INT
            | d.MAV_PROTOCOL_CAPABILITY_COMMAND_INT
            | d.MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_LOCAL_NED
            | d.MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_GLOBAL_INT
            | d.MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_BYTEWISE
        )
        major, minor, patch = (int(p) for p in [*__version__.split("."), "0", "0"][:3])
        sw = major << 24 | minor << 16 | patch << 8 | 255
        sysid = 0
        return d.MAVLink_autopilot_version_message(
            caps,
            sw,
            0,
            0,
            0,
            list(b"vfc\0\0\0\0\0"),
            [0] * 8,
            [0] * 8,
            0,
            0,
            0x7FC0000000000000 + sysid,
            [0] * 18,
        )
