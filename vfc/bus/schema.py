"""Payload schemas of the Zenoh bus: the binary state record and the JSON commands, with validation.

Everything on the bus is in vfc's internal frames and SI units: world ENU (x east, y north, z up),
body FLU, ZYX Euler angles, radians, seconds. (MAVLink's NED/FRD conversions happen only at the
MAVLink edge; nothing here is NED.) Command names and units are those of the config's [scenario]
table, so a disturbance sent over Zenoh means what the same key means in a config file.

A command is accepted whole or rejected whole: a non-finite, out-of-range, unknown or missing field
raises `BadCommand` naming the field and what is allowed; nothing is clamped into range.
"""

from __future__ import annotations

import enum
import json
import math
import struct
from dataclasses import dataclass
from typing import Any

from vfc.config import PARAMS_BY_NAME, ParamSpec
from vfc.control.setpoint import Setpoint
from vfc.numeric import wrap_pi
from vfc.plant.state import Disturbance

SCHEMA_VERSION = 1

# --- State record: `<prefix>vfc/<sysid>/state`, little-endian, fixed 96 bytes (version 1) ----------------
#
#   offset size type  field            unit / frame
#   0      1    u8    version          = 1; a reader refuses other versions
#   1      1    u8    sysid            MAVLink system id of the vehicle (also in the key)
#   2      1    u8    mode             flight mode code, see MODE_CODES (255: unknown)
#   3      1    u8    flags            bit 0 armed, bit 1 landed, bit 2 plant lost (diverged, frozen)
#   4      4    u32   seq              record counter since start, wraps at 2**32 (gaps = drops)
#   8      8    f64   t_s              simulated time since boot, s (the vehicle's one clock)
#   16     12   3xf32 pos_enu_m        position, world ENU, m
#   28     12   3xf32 vel_enu_mps      velocity, world ENU, m/s
#   40     12   3xf32 euler_rad        roll, pitch, yaw (ZYX; yaw from east, counter-clockwise), rad
#   52     12   3xf32 rate_body_rads   body rates p, q, r, body FLU, rad/s
#   64     16   4xf32 rotor_rads       rotor speeds w1..w4, rad/s
#   80     16   4xf32 tau_nm           applied motor torques tau1..tau4 (after saturation), N m
STATE_FORMAT = "<BBBBId3f3f3f3f4f4f"
STATE_STRUCT = struct.Struct(STATE_FORMAT)
STATE_SIZE = STATE_STRUCT.size  # 96
STATE_ENCODING = "application/x-vfc-state;v=1"

FLAG_ARMED = 1
FLAG_LANDED = 2
FLAG_LOST = 4

# Flight mode codes of the state record (PX4 mode names, lower case).
MODE_CODES: dict[str, int] = {
    "manual": 0,
    "hold": 1,
    "takeoff": 2,
    "offboard": 3,
    "mission": 4,
    "land": 5,
    "rtl": 6,
    "position": 7,
    "altitude": 8,
    "stabilized": 9,
}
MODE_NAMES: dict[int, str] = {v: k for k, v in MODE_CODES.items()}
MODE_UNKNOWN = 255


def mode_code(mode: object) -> int:
    """The code of a mode given as a name ('hold', 'AUTO_LOITER' is not known) or an Enum (by its name)."""
    name = getattr(mode, "name", mode)
    if not isinstance(name, str):
        return MODE_UNKNOWN
    key = name.lower()
    for prefix in ("auto_", "auto."):
        if key.startswith(prefix):
            key = key[len(prefix) :]
    key = {"loiter": "hold", "posctl": "position", "altctl": "altitude"}.get(key, key)
    return MODE_CODES.get(key, MODE_UNKNOWN)


@dataclass(frozen=True, slots=True)
class StateRecord:
    """One decoded state record (fields as in the table above)."""

    sysid: int
    mode: int  # MODE_CODES value, MODE_UNKNOWN if not in the table
    flags: int  # FLAG_* bits
    seq: int
    t_s: float  # simulated time, s
    pos_enu_m: tuple[float, float, float]
    vel_enu_mps: tuple[float, float, float]
    euler_rad: tuple[float, float, float]
    rate_body_rads: tuple[float, float, float]
    rotor_rads: tuple[float, float, float, float]
    tau_nm: tuple[float, float, float, float]

    @property
    def armed(self) -> bool:
        return bool(self.flags & FLAG_ARMED)

    @property
    def mode_name(self) -> str:
        return MODE_NAMES.get(self.mode, "unknown")


def encode_state(
    sysid: int,
    seq: int,
    t_s: float,
    x: list[float] | tuple[float, ...],
    tau_nm: list[float] | tuple[float, ...],
    mode: int,
    flags: int,
) -> bytes:
    """Pack one record; x is the plant's flat 16-vector (vfc.plant.state order), tau the 4 applied torques."""
    return STATE_STRUCT.pack(
        SCHEMA_VERSION, sysid & 0xFF, mode & 0xFF, flags & 0xFF, seq & 0xFFFFFFFF, t_s, *x[:16], *tau_nm[:4]
    )


def decode_state(data: bytes) -> StateRecord:
    """Unpack one record; raises ValueError on a wrong size or version."""
    if len(data) != STATE_SIZE:
        raise ValueError(f"state record of {len(data)} bytes; version {SCHEMA_VERSION} has {STATE_SIZE}")
    v = STATE_STRUCT.unpack(data)
    if v[0] != SCHEMA_VERSION:
        raise ValueError(f"state record version {v[0]}; this reader knows {SCHEMA_VERSION}")
    return StateRecord(v[1], v[2], v[3], v[4], v[5], v[6:9], v[9:12], v[12:15], v[15:18], v[18:22], v[22:26])  # type: ignore[arg-type]


# --- Commands (JSON objects, UTF-8) -----------------------------------------------------------------------


class BadCommand(ValueError):
    """A command payload that is rejected whole; the message says which field and what is allowed."""


# Bounds of a setpoint: position as the config's setpoint keys (x_d, y_d, z_d), the rest physical sanity.
POS_LIMIT_M = 1e4
VEL_LIMIT_MPS = 50.0
ACC_LIMIT_MPS2 = 50.0
YAW_LIMIT_RAD = 2.0 * math.pi


def _object(payload: bytes | str) -> dict[str, Any]:
    try:
        obj = json.loads(payload)
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise BadCommand(f"not valid JSON: {exc}") from None
    if not isinstance(obj, dict):
        raise BadCommand(f"expected a JSON object, got {type(obj).__name__}")
    return obj


def _number(obj: dict[str, Any], key: str, limit: float) -> float:
    v = obj[key]
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise BadCommand(f"{key}: got {v!r}; expected a number")
    v = float(v)
    if not math.isfinite(v) or abs(v) > limit:
        raise BadCommand(f"{key}: got {v!r}; allowed: a finite number in [{-limit:g}, {limit:g}]")
    return v


def _vector(obj: dict[str, Any], key: str, limit: float) -> tuple[float, float, float]:
    v = obj[key]
    if not isinstance(v, list) or len(v) != 3:
        raise BadCommand(f"{key}: got {v!r}; expected a list of 3 numbers")
    items = {f"{key}[{i}]": x for i, x in enumerate(v)}
    return tuple(_number(items, k, limit) for k in items)  # type: ignore[return-value]


def _check_keys(obj: dict[str, Any], allowed: set[str], required: set[str], what: str) -> None:
    unknown = set(obj) - allowed
    if unknown:
        raise BadCommand(f"{what}: unknown field(s) {sorted(unknown)}; allowed: {sorted(allowed)}")
    missing = required - set(obj)
    if missing:
        raise BadCommand(f"{what}: missing field(s) {sorted(missing)}")


SETPOINT_KEYS = {"pos_enu_m", "vel_enu_mps", "acc_enu_mps2", "yaw_rad", "yaw_rate_rads"}
YAW_RATE_LIMIT_RADS = 20.0


@dataclass(frozen=True, slots=True)
class SetpointCommand:
    """A validated `cmd/setpoint`; None marks a field the sender does not control (as MAVLink's type_mask)."""

    pos_enu_m: tuple[float, float, float] | None = None  # world ENU, m
    vel_enu_mps: tuple[float, float, float] | None = None  # world ENU, m/s (feed-forward or velocity)
    acc_enu_mps2: tuple[float, float, float] | None = None  # world ENU, m/s^2
    yaw_rad: float | None = None  # ENU yaw (from east, counter-clockwise), wrapped to [-pi, pi)
    yaw_rate_rads: float | None = None  # about world z (up), rad/s


def decode_setpoint(payload: bytes | str) -> SetpointCommand:
    """`cmd/setpoint`: a JSON object with any of pos_enu_m, vel_enu_mps, acc_enu_mps2 ([x, y, z]),
    yaw_rad, yaw_rate_rads; at least one of the vectors. Limits: |pos| <= 1e4 m, |vel| <= 50 m/s,
    |acc| <= 50 m/s^2 per component, |yaw| <= 2 pi, |yaw rate| <= 20 rad/s.
    """
    obj = _object(payload)
    _check_keys(obj, SETPOINT_KEYS, set(), "setpoint")
    if not {"pos_enu_m", "vel_enu_mps", "acc_enu_mps2"} & set(obj):
        raise BadCommand("setpoint: needs at least one of pos_enu_m, vel_enu_mps, acc_enu_mps2")
    yaw = _number(obj, "yaw_rad", YAW_LIMIT_RAD) if "yaw_rad" in obj else None
    return SetpointCommand(
        _vector(obj, "pos_enu_m", POS_LIMIT_M) if "pos_enu_m" in obj else None,
        _vector(obj, "vel_enu_mps", VEL_LIMIT_MPS) if "vel_enu_mps" in obj else None,
        _vector(obj, "acc_enu_mps2", ACC_LIMIT_MPS2) if "acc_enu_mps2" in obj else None,
        None if yaw is None else wrap_pi(yaw),
        _number(obj, "yaw_rate_rads", YAW_RATE_LIMIT_RADS) if "yaw_rate_rads" in obj else None,
    )


def encode_setpoint(sp: SetpointCommand | Setpoint) -> bytes:
    """JSON for a setpoint (a control Setpoint sends position, yaw and both feed-forward vectors)."""
    if isinstance(sp, Setpoint):
        sp = SetpointCommand(sp.pos_enu_m, sp.vel_enu_mps, sp.acc_enu_mps2, sp.yaw_rad)
    fields = {k: getattr(sp, k) for k in sorted(SETPOINT_KEYS)}
    obj = {k: list(v) if isinstance(v, tuple) else v for k, v in fields.items() if v is not None}
    return json.dumps(obj).encode()


@dataclass(frozen=True, slots=True)
class DisturbCommand:
    """A validated disturbance: `disturbance` applies for `duration_s` from receipt (None: until changed).

    'force' and 'torque' are pulses (duration > 0) added on top of the steady wind; 'rotor' sets the
    rotor torque disturbance (duration 0: until replaced; a new one replaces it); 'wind' replaces the
    steady wind (the SCN_WIND_* parameters, as over MAVLink).
    """

    kind: str
    disturbance: Disturbance
    duration_s: float | None


# The payload keys of each kind are the config's [scenario] keys (units of the parameter table).
DISTURB_KEYS: dict[str, tuple[str, ...]] = {
    "force": ("pulse_fx", "pulse_fy", "pulse_fz", "pulse_duration"),  # N (world ENU), s
    "torque": ("pulse_tx", "pulse_ty", "pulse_tz", "pulse_duration"),  # N m (body FLU), s
    "rotor": ("pulse_rotor", "pulse_duration"),  # N m on every rotor, s
    "wind": ("wind_x", "wind_y", "wind_z"),  # m/s (world ENU), steady
}
_SCENARIO_SPEC: dict[str, ParamSpec] = {p.key: p for p in PARAMS_BY_NAME.values() if p.section == "scenario"}


def decode_disturb(kind: str, payload: bytes | str) -> DisturbCommand:
    """`cmd/disturb/<kind>`: a JSON object of that kind's [scenario] keys, each validated like the config.

    Missing components default to 0; force, torque and rotor require pulse_duration (s).
    """
    if kind not in DISTURB_KEYS:
        raise BadCommand(f"disturbance kind {kind!r}; allowed: {', '.join(DISTURB_KEYS)}")
    obj = _object(payload) if payload not in (b"", "") else {}
    keys = DISTURB_KEYS[kind]
    required = {"pulse_duration"} if "pulse_duration" in keys else set()
    _check_keys(obj, set(keys), required, f"disturb/{kind}")
    vals: dict[str, float] = {}
    for key in keys:
        spec = _SCENARIO_SPEC[key]
        raw = obj.get(key, 0.0)
        if isinstance(raw, bool) or not isinstance(raw, (int, float)):
            raise BadCommand(f"{key}: got {raw!r}; allowed: {spec.allowed()}")
        try:
            vals[key] = spec.validate(float(raw))
        except ValueError as exc:
            raise BadCommand(f"{key} ({spec.name}): {exc}") from None
    if kind in ("force", "torque") and vals["pulse_duration"] <= 0.0:
        raise BadCommand("pulse_duration: must be more than 0 s")
    g = vals.get
    if kind == "force":
        d = Disturbance(force_enu_n=(g("pulse_fx"), g("pulse_fy"), g("pulse_fz")))  # type: ignore[arg-type]
    elif kind == "torque":
        d = Disturbance(torque_body_nm=(g("pulse_tx"), g("pulse_ty"), g("pulse_tz")))  # type: ignore[arg-type]
    elif kind == "rotor":
        d = Disturbance(rotor_torque_nm=(g("pulse_rotor"),) * 4)  # type: ignore[arg-type]
    else:
        d = Disturbance(wind_enu_mps=(g("wind_x"), g("wind_y"), g("wind_z")))  # type: ignore[arg-type]
    return DisturbCommand(kind, d, vals.get("pulse_duration"))


class Action(enum.StrEnum):
    """`cmd/action`'s actions, each the twin of a MAVLink command."""

    ARM = "arm"
    DISARM = "disarm"
    TAKEOFF = "takeoff"
    LAND = "land"
    HOLD = "hold"
    OFFBOARD = "offboard"
    RTL = "rtl"


ACTIONS = tuple(a.value for a in Action)


def decode_action(payload: bytes | str) -> Action:
    """`cmd/action`: {"action": one of ACTIONS}; the vehicle treats it as the matching MAVLink command."""
    obj = _object(payload)
    _check_keys(obj, {"action"}, {"action"}, "action")
    action = obj["action"]
    if action not in ACTIONS:
        raise BadCommand(f"action: got {action!r}; allowed: {', '.join(ACTIONS)}")
    return Action(action)


def decode_param_value(spec: ParamSpec, payload: bytes | str) -> Any:
    """A parameter write: the payload is a JSON scalar (1.5, 3, true, "hold") or {"value": scalar}.

    Validated against the parameter table (type, range, choices); raises BadCommand with what is allowed.
    """
    try:
        v = json.loads(payload)
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise BadCommand(f"{spec.name}: not valid JSON: {exc}") from None
    if isinstance(v, dict):
        if set(v) != {"value"}:
            raise BadCommand(f'{spec.name}: expected a JSON scalar or {{"value": scalar}}')
        v = v["value"]
    try:
        return spec.validate(v)
    except ValueError as exc:
        raise BadCommand(f"{spec.name}: {exc}") from None


def param_json(spec: ParamSpec, value: Any) -> bytes:
    """The reply to a parameter get or a successful set."""
    return json.dumps(
        {
            "name": spec.name,
            "value": value,
            "type": spec.type.__name__,
            "unit": spec.unit,
            "min": spec.min,
            "max": spec.max,
            "choices": list(spec.choices) if spec.choices else None,
            "description": spec.description,
        }
    ).encode()
