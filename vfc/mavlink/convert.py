"""The only place frames and encodings change: ENU/FLU <-> NED/FRD, local <-> geodetic (degE7, mm),
PX4 custom modes, bytewise parameter values.

World: ENU (x east, y north, z up) inside, NED (north, east, down) on the wire: N = y, E = x, D = -z.
Body: FLU inside, FRD on the wire: roll stays, pitch -> -pitch, yaw_ned = pi/2 - yaw_enu; rates (p, -q, -r).
Geodetic: a local tangent plane at home (equirectangular, fine over a few km).
"""

from __future__ import annotations

import math
import struct
from typing import NamedTuple

from vfc.control.allocation import max_rotor_speed
from vfc.flight_types import Landed, Mode, Sticks
from vfc.numeric import wrap_pi

EARTH_R_M = 6378137.0
HALF_PI = 0.5 * math.pi

# PX4's modes by name: (main, sub) of custom_mode = main << 16 | sub << 24 (PX4 px4_custom_mode.h). The
# one table of them: vfc flies the AUTO ones, OFFBOARD and the manual ones but MANUAL, `ground` names any.
PX4_MAIN_POSCTL = 3
PX4_MAIN_AUTO = 4
PX4_MAIN_OFFBOARD = 6
PX4_SUB_POSCTL_ORBIT = 1
PX4_MODES: dict[str, tuple[int, int]] = {
    "MANUAL": (1, 0),
    "ALTCTL": (2, 0),
    "POSCTL": (PX4_MAIN_POSCTL, 0),
    "OFFBOARD": (PX4_MAIN_OFFBOARD, 0),
    "STABILIZED": (7, 0),
    "TAKEOFF": (PX4_MAIN_AUTO, 2),
    "HOLD": (PX4_MAIN_AUTO, 3),
    "MISSION": (PX4_MAIN_AUTO, 4),
    "RTL": (PX4_MAIN_AUTO, 5),
    "LAND": (PX4_MAIN_AUTO, 6),
    "ORBIT": (PX4_MAIN_POSCTL, 1),
}
# Current MAVLink MAV_STANDARD_MODE (pymavlink 2.4.50's copy predates RETURN_HOME and is off by one).
STD_NON_STANDARD, STD_RETURN_HOME, STD_MISSION, STD_LAND, STD_TAKEOFF = 0, 5, 7, 8, 9
STD_POSITION_HOLD, STD_ORBIT, STD_ALTITUDE_HOLD = 1, 2, 4


class ModeEntry(NamedTuple):
    """How MAVLink shows one vfc mode: its PX4 (main, sub) is PX4_MODES[mode.name]; AVAILABLE_MODES
    lists it with its standard mode and (for a non-standard one) its name."""

    mode: Mode
    standard: int  # MAV_STANDARD_MODE
    name: str  # AVAILABLE_MODES mode_name: PX4 names only the non-standard modes


# vfc's modes in PX4's nav_state order, as PX4's AVAILABLE_MODES lists them. A new vfc Mode gets its
# line here (its name must be a PX4_MODES key); the PX4 word, the reverse lookup, AVAILABLE_MODES and
# CURRENT_MODE follow from it.
VFC_MODES: tuple[ModeEntry, ...] = (
    ModeEntry(Mode.ALTCTL, STD_ALTITUDE_HOLD, ""),
    ModeEntry(Mode.POSCTL, STD_POSITION_HOLD, ""),
    ModeEntry(Mode.MISSION, STD_MISSION, ""),
    ModeEntry(Mode.HOLD, STD_NON_STANDARD, "Hold"),
    ModeEntry(Mode.RTL, STD_RETURN_HOME, ""),
    ModeEntry(Mode.OFFBOARD, STD_NON_STANDARD, "Offboard"),
    ModeEntry(Mode.STABILIZED, STD_NON_STANDARD, "Stabilized"),
    ModeEntry(Mode.TAKEOFF, STD_TAKEOFF, ""),
    ModeEntry(Mode.LAND, STD_LAND, ""),
    ModeEntry(Mode.ORBIT, STD_ORBIT, ""),
)
# Modes PX4's DO_SET_MODE never selects (Commander: POSCTL with sub mode ORBIT is Position); their
# command does (MAV_CMD_DO_ORBIT).
COMMAND_ONLY: frozenset[Mode] = frozenset({Mode.ORBIT})
STANDARD_MODE: dict[Mode, int] = {e.mode: e.standard for e in VFC_MODES}
_PX4_OF: dict[Mode, tuple[int, int]] = {
    e.mode: PX4_MODES[e.mode.name] for e in VFC_MODES if e.mode not in COMMAND_ONLY
}
LANDED_STATE = {Landed.ON_GROUND: 1, Landed.IN_AIR: 2, Landed.TAKEOFF: 3, Landed.LANDING: 4}


def px4_mode_word(name: str) -> int:
    """PX4 custom_mode word of a PX4 mode name (KeyError for an unknown name)."""
    main, sub = PX4_MODES[name]
    return main << 16 | sub << 24


_PX4_WORD: dict[Mode, int] = {e.mode: px4_mode_word(e.mode.name) for e in VFC_MODES}


def px4_custom_mode(mode: Mode) -> int:
    return _PX4_WORD[mode]


def px4_mode_name(custom: int) -> str:
    """Name of a PX4 custom_mode word; AUTO modes are told apart by their sub mode."""
    main, sub = (custom >> 16) & 0xFF, (custom >> 24) & 0xFF
    for name, ms in PX4_MODES.items():  # an exact (main, sub) first: POSCTL's ORBIT
        if ms == (main, sub):
            return name
    for name, (m, s) in PX4_MODES.items():
        if _same_px4_mode(m, s, main, sub):
            return name
    return f"0x{custom:08x}"


def mode_from_px4(main: int, sub: int) -> Mode | None:
    """The Mode PX4's DO_SET_MODE selects for (main, sub), None if vfc has no such mode (AUTO with no sub
    mode: Hold; COMMAND_ONLY modes never: PX4's Commander takes POSCTL with sub mode ORBIT as Position)."""
    if (main, sub) == (PX4_MAIN_POSCTL, PX4_SUB_POSCTL_ORBIT):
        sub = 0
    for mode, (m, s) in _PX4_OF.items():
        if _same_px4_mode(m, s, main, sub):
            return mode
    return Mode.HOLD if (main, sub) == (PX4_MAIN_AUTO, 0) else None


def _same_px4_mode(m: int, s: int, main: int, sub: int) -> bool:
    """(main, sub) is the table's (m, s): only AUTO and POSCTL (sub 1 ORBIT, 2 SLOW) modes are told
    apart by their sub mode."""
    return m == main and (s == sub or m not in (PX4_MAIN_AUTO, PX4_MAIN_POSCTL))


def decode_sticks(x: int, y: int, z: int, r: int) -> Sticks:
    """MANUAL_CONTROL's axes as PX4's handle_message_manual_control takes them: x pitch (forward +),
    y roll (right +), r yaw (right +), each -1000..1000, and z throttle 0..1000 (500 centre; MAVSDK
    and QGC send 0..1000). An axis outside its range (INT16_MAX: unused; a negative z) is left
    centred, as PX4 leaves it 0."""

    def axis(v: int) -> float:
        return v / 1000.0 if -1000 <= v <= 1000 else 0.0

    return Sticks(axis(y), axis(x), z / 1000.0 if 0 <= z <= 1000 else 0.5, axis(r))


def yaw_enu_to_ned(yaw_enu: float) -> float:
    return wrap_pi(HALF_PI - yaw_enu)


def yaw_ned_to_enu(yaw_ned: float) -> float:
    return wrap_pi(HALF_PI - yaw_ned)


def vec_ned_to_enu(n: float, e: float, d: float) -> tuple[float, float, float]:
    return (e, n, -d)


def enu_to_ned(v: tuple[float, float, float]) -> tuple[float, float, float]:
    """(north, east, down) of a world ENU vector."""
    return (v[1], v[0], -v[2])


def ned_to_enu(v: tuple[float, float, float]) -> tuple[float, float, float]:
    """(east, north, up) of a world NED vector."""
    return vec_ned_to_enu(*v)


def flu_frd(x: float, y: float, z: float) -> tuple[float, float, float]:
    """A body vector FLU -> FRD, and FRD -> FLU (its own inverse): (x, -y, -z)."""
    return (x, -y, -z)


def euler_ned(roll: float, pitch: float, yaw_enu: float) -> tuple[float, float, float]:
    """ZYX Euler angles of body FRD in NED from those of body FLU in ENU, in MAVLink's ranges: roll and
    yaw in [-pi, pi), pitch in [-pi/2, pi/2] (the same attitude; a tumbling plant's angles wind up)."""
    r = roll if -math.pi <= roll < math.pi else wrap_pi(roll)
    p = -pitch if -math.pi <= -pitch < math.pi else wrap_pi(-pitch)
    y = yaw_enu_to_ned(yaw_enu)
    if abs(p) > 0.5 * math.pi:  # (r, p, y) and (r + pi, pi - p, y + pi) are one attitude
        r, p, y = wrap_pi(r + math.pi), math.copysign(math.pi, p) - p, wrap_pi(y + math.pi)
    return r, p, y


def euler_enu(roll_frd: float, pitch_frd: float, yaw_ned: float) -> tuple[float, float, float]:
    """ZYX Euler angles of body FRD in NED as those of body FLU in ENU (roll, pitch, yaw): euler_ned back."""
    return roll_frd, -pitch_frd, yaw_ned_to_enu(yaw_ned)


def quat_to_euler(q: tuple[float, float, float, float]) -> tuple[float, float, float]:
    """ZYX Euler angles (roll, pitch, yaw) of a unit (w, x, y, z) quaternion, in its own frames (FRD/NED)."""
    w, x, y, z = q
    s = max(-1.0, min(1.0, 2.0 * (w * y - z * x)))
    return (
        math.atan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y)),
        math.asin(s),
        math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z)),
    )


def thrust_max_n(b: float, km: float, cv: float, tau_h: float) -> float:
    """The collective thrust a normalized thrust of 1 means (ATTITUDE_TARGET, SET_ATTITUDE_TARGET, VFR_HUD
    throttle), N: four rotors at the fastest speed the motor torque bound tau_h holds, 4 b w_max^2."""
    w_max = max_rotor_speed(km, cv, tau_h) if km > 0 else 1.0
    return 4.0 * b * w_max * w_max


def quaternion(roll: float, pitch: float, yaw: float) -> tuple[float, float, float, float]:
    """(w, x, y, z) of ZYX Euler angles."""
    cr, sr = math.cos(0.5 * roll), math.sin(0.5 * roll)
    cp, sp = math.cos(0.5 * pitch), math.sin(0.5 * pitch)
    cy, sy = math.cos(0.5 * yaw), math.sin(0.5 * yaw)
    return (
        cr * cp * cy + sr * sp * sy,
        sr * cp * cy - cr * sp * sy,
        cr * sp * cy + sr * cp * sy,
        cr * cp * sy - sr * sp * cy,
    )


class Geo:
    """Local ENU metres about home <-> latitude/longitude degrees and altitude AMSL metres."""

    def __init__(self, lat_deg: float, lon_deg: float, alt_m: float) -> None:
        self.lat0, self.lon0, self.alt0 = lat_deg, lon_deg, alt_m
        self._m_per_deg_lat = EARTH_R_M * math.pi / 180.0
        self._m_per_deg_lon = self._m_per_deg_lat * math.cos(math.radians(lat_deg))

    def to_global(self, x_east: float, y_north: float) -> tuple[float, float]:
        return (self.lat0 + y_north / self._m_per_deg_lat, self.lon0 + x_east / self._m_per_deg_lon)

    def to_local(self, lat_deg: float, lon_deg: float) -> tuple[float, float]:
        """(x east, y north) in metres."""
        return ((lon_deg - self.lon0) * self._m_per_deg_lon, (lat_deg - self.lat0) * self._m_per_deg_lat)

    def e7(self, x_east: float, y_north: float) -> tuple[int, int]:
        lat, lon = self.to_global(x_east, y_north)
        return round(lat * 1e7), round(lon * 1e7)


_F = struct.Struct("<f")
# MAV_PARAM_TYPE of the integer types -> their struct format (PARAM_ENCODE_BYTEWISE, little-endian).
PARAM_INT_FORMATS = {1: "<B", 2: "<b", 3: "<H", 4: "<h", 5: "<I", 6: "<i"}
PARAM_INT32, PARAM_REAL32 = 6, 9


def param_encode(value: float, ptype: int) -> float:
    """PARAM_ENCODE_BYTEWISE: an integer type travels as its bytes (zero-padded) read as the float field;
    REAL32/REAL64 (and types without a format) as the float itself."""
    fmt = PARAM_INT_FORMATS.get(ptype)
    if fmt is None:
        return float(value)
    return _F.unpack(struct.pack(fmt, round(value)).ljust(4, b"\x00"))[0]


def param_decode(raw: float, ptype: int) -> float:
    """The value a param_value field carries for its type (the inverse of param_encode)."""
    fmt = PARAM_INT_FORMATS.get(ptype)
    if fmt is None:
        return float(raw)
    return struct.unpack(fmt, _F.pack(raw)[: struct.calcsize(fmt)])[0]


def int_as_float(n: int) -> float:
    """An INT32 parameter's bytes read as a float32."""
    return param_encode(n, PARAM_INT32)


def float_as_int(v: float) -> int:
    """The INT32 a float32 parameter field carries."""
    return int(param_decode(v, PARAM_INT32))


def shortest_float32(v: float) -> float:
    """The shortest decimal that is the same float32 (0.652 stays 0.652, not 0.6520000100135803)."""
    if not math.isfinite(v):
        return v
    target = _F.pack(v)
    for digits in range(6, 10):
        c = float(f"{v:.{digits}g}")
        if _F.pack(c) == target:
            return c
    return v
