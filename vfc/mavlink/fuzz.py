"""Random MAVLink input for the fuzz tests (tests/test_fuzz.py, driven by hypothesis' Random) and the fuzz
harness (benchmarks/fuzz_mavlink.py): messages of a type with random field values (NaN, infinities,
extremes and plain numbers, biased toward the edges), packed with a valid CRC so they reach the handlers;
mutated frames; raw junk."""

from __future__ import annotations

import math
import random
import struct
from typing import Any

_INT_RANGE = {
    "uint8_t": (0, 2**8 - 1),
    "int8_t": (-(2**7), 2**7 - 1),
    "uint16_t": (0, 2**16 - 1),
    "int16_t": (-(2**15), 2**15 - 1),
    "uint32_t": (0, 2**32 - 1),
    "int32_t": (-(2**31), 2**31 - 1),
    "uint64_t": (0, 2**64 - 1),
    "int64_t": (-(2**63), 2**63 - 1),
}
_FLOATS = (math.nan, math.inf, -math.inf, 0.0, -0.0, 1e30, -1e30, 3.4e38, 1e-45, 1.0, -1.0, 0.5)

# What the vehicle accepts (vfc.mavlink.autopilot) and the handful it merely parses.
ACCEPTED_TYPES = (
    "HEARTBEAT", "COMMAND_LONG", "COMMAND_INT", "SET_MODE", "PARAM_REQUEST_LIST", "PARAM_REQUEST_READ",
    "PARAM_SET", "MISSION_REQUEST_LIST", "MISSION_REQUEST_INT", "MISSION_REQUEST", "MISSION_COUNT",
    "MISSION_ITEM_INT", "MISSION_ITEM", "MISSION_CLEAR_ALL", "MISSION_SET_CURRENT",
    "SET_POSITION_TARGET_LOCAL_NED", "SET_POSITION_TARGET_GLOBAL_INT", "TIMESYNC", "PING",
    "FILE_TRANSFER_PROTOCOL", "SETUP_SIGNING",
)  # fmt: skip
# Those a well-formed copy of may legitimately change what the vehicle does (the harness addresses them
# to another system so that only the parser sees them; the in-process fuzz tests run them for real).
STATE_CHANGING = (
    "COMMAND_LONG", "COMMAND_INT", "SET_MODE", "PARAM_SET", "MISSION_COUNT", "MISSION_ITEM_INT",
    "MISSION_ITEM", "MISSION_CLEAR_ALL", "MISSION_SET_CURRENT", "SET_POSITION_TARGET_LOCAL_NED",
    "SET_POSITION_TARGET_GLOBAL_INT", "SETUP_SIGNING",
)  # fmt: skip


def _value(rng: random.Random, ftype: str) -> Any:
    if ftype in ("float", "double"):
        if rng.random() < 0.5:
            return rng.choice(_FLOATS)
        if ftype == "float" and rng.random() < 0.5:
            return struct.unpack("<f", rng.getrandbits(32).to_bytes(4, "little"))[0]
        return rng.uniform(-1e3, 1e3)
    if ftype == "char":
        return bytes(rng.getrandbits(8) for _ in range(16))
    lo, hi = _INT_RANGE[ftype]
    if rng.random() < 0.3:
        return rng.choice((lo, hi, 0, 1))
    return rng.randint(lo, hi)


def random_message(d: Any, rng: random.Random, mtype: str, target: tuple[int, int] | None = (1, 1)) -> Any:
    """A message of a type with random fields; target (system, component) fixed unless None."""
    cls = getattr(d, f"MAVLink_{mtype.lower()}_message")
    args = []
    lengths = dict(zip(cls.ordered_fieldnames, cls.array_lengths))  # array_lengths is in wire order
    for name, ftype in zip(cls.fieldnames, cls.fieldtypes):
        n = lengths[name]
        if ftype == "char":
            args.append(bytes(rng.getrandbits(8) for _ in range(n or 1)).rstrip(b"\0")[: n or 1])
        elif n:
            args.append([_value(rng, ftype) for _ in range(n)])
        elif target is not None and name == "target_system":
            args.append(target[0])
        elif target is not None and name == "target_component":
            args.append(target[1])
        else:
            args.append(_value(rng, ftype))
    return cls(*args)


def pack(d: Any, msg: Any, sysid: int = 255, compid: int = 190) -> bytes:
    mav = d.MAVLink(None, srcSystem=sysid, srcComponent=compid)
    return bytes(msg.pack(mav))


def mutate(rng: random.Random, frame: bytes) -> bytes:
    """A frame with a few bytes flipped, cut short, or with junk appended."""
    b = bytearray(frame)
    r = rng.random()
    if r < 0.6 and b:
        for _ in range(rng.randint(1, 4)):
            b[rng.randrange(len(b))] ^= 1 << rng.randrange(8)
    elif r < 0.8:
        b = b[: rng.randrange(len(b) + 1)]
    else:
        b += bytes(rng.getrandbits(8) for _ in range(rng.randint(1, 40)))
    return bytes(b)


def junk(rng: random.Random) -> bytes:
    n = rng.randint(1, 280)
    head = bytes([rng.choice((0xFD, 0xFE))]) if rng.random() < 0.5 else b""
    return head + bytes(rng.getrandbits(8) for _ in range(n))
