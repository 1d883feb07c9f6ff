"""A lean MAVLink 2 frame encoder for the telemetry streams (unsigned frames, numeric fields).

pymavlink's `MAVLink.send` builds a header object, a bytearray and a CRC object per frame; at about 270
frames per simulated second that was a tenth of `vfc run --speed max`. This encoder writes the same bytes
(tests/test_wire.py compares it with pymavlink frame by frame) from what pymavlink's message classes
already describe: the payload's `struct.Struct`, its wire field order, array lengths and CRC extra.
Signed links, and messages with char fields, keep pymavlink's own path (`Encoder.make` returns None).
"""

from __future__ import annotations

import operator
import struct
from collections.abc import Callable
from typing import Any

from fastcrc import crc16  # pymavlink's own dependency: the CRC-16/MCRF4XX (X.25) it uses too

_HEADER = struct.Struct("<BBBBBBHB")  # len, incompat, compat, seq, sysid, compid, msgid low 16, high 8
_CRC = struct.Struct("<H")
_MAGIC_V2 = b"\xfd"
_mcrf4xx = crc16.mcrf4xx


class Encoder:
    """Frames one message class: `frame(msg, seq, sysid, compid)` returns the wire bytes."""

    __slots__ = ("_extra", "_pack", "_values", "msgid")

    def __init__(self, msgid: int, crc_extra: int, pack: Callable[..., bytes], values: Callable) -> None:
        self.msgid = msgid
        self._pack = pack
        self._values = values
        self._extra = bytes((crc_extra,))

    @classmethod
    def make(cls, msg_class: Any) -> Encoder | None:
        """The encoder for a pymavlink message class, or None when it has char (string) fields."""
        names = list(msg_class.ordered_fieldnames)
        lengths = list(msg_class.array_lengths)
        types = dict(zip(msg_class.fieldnames, msg_class.fieldtypes))
        if any(types[n] == "char" for n in names):
            return None
        if any(lengths):
            spec = tuple(zip(names, lengths))

            def values(msg: Any) -> list:
                out: list = []
                for name, n in spec:
                    v = getattr(msg, name)
                    if n:
                        if len(v) != n:
                            raise ValueError(f"{msg_class.msgname}.{name}: {len(v)} values, {n} expected")
                        out.extend(v)
                    else:
                        out.append(v)
                return out
        elif len(names) == 1:
            getter = operator.attrgetter(names[0])

            def values(msg: Any) -> tuple:
                return (getter(msg),)
        else:
            values = operator.attrgetter(*names)
        return cls(msg_class.id, msg_class.crc_extra, msg_class.unpacker.pack, values)

    def frame(self, msg: Any, seq: int, sysid: int, compid: int) -> bytes:
        payload = self._pack(*self._values(msg))
        # MAVLink 2 drops trailing zero bytes of the payload, keeping at least one (as pymavlink does).
        body = payload.rstrip(b"\0") or payload[:1]
        msgid = self.msgid
        head = _HEADER.pack(len(body), 0, 0, seq, sysid, compid, msgid & 0xFFFF, msgid >> 16) + body
        return _MAGIC_V2 + head + _CRC.pack(_mcrf4xx(head + self._extra, 0xFFFF))


_ENCODERS: dict[type, Encoder | None] = {}


def encoder(msg_class: type) -> Encoder | None:
    """The (cached) encoder of a message class, None for the ones pymavlink must frame."""
    try:
        return _ENCODERS[msg_class]
    except KeyError:
        enc = _ENCODERS[msg_class] = Encoder.make(msg_class)
        return enc
