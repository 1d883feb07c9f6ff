"""A telemetry log of every frame sent and received, in pymavlink's tlog format (each record: an 8-byte
big-endian wall-clock timestamp in microseconds, then the raw MAVLink frame), as MAVProxy and QGC write it.

Writes are buffered and flushed to the operating system whenever a write finds the last flush FLUSH_S old
(the vehicle sends a HEARTBEAT every second), so a kill loses at most about the last second.
Received frames are logged as parsed (CRC checked); garbage and refused frames are not.
With several links, a message sent on all of them (telemetry, STATUSTEXT, broadcast replies) is logged
once, as the first link framed it; what goes to one link only (a reply to its request) is logged as well.
"""

from __future__ import annotations

import struct
import time
from collections import OrderedDict
from pathlib import Path
from typing import TYPE_CHECKING, Any

from vfc.errors import VfcError
from vfc.mavlink.links import Channel
from vfc.mavlink.ports import Message

if TYPE_CHECKING:
    from vfc.mavlink.autopilot import Handler, Say

FLUSH_S = 0.5
_STAMP = struct.Struct(">Q")
_RECENT = 512  # messages remembered to tell a copy on another link from a new message


class Tlog:
    """An append-only tlog file; `record(frame)` from the loop thread only."""

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        try:
            self._fh: Any = open(self.path, "ab", buffering=1 << 16)  # noqa: SIM115 (closed by close())
        except OSError as exc:
            raise VfcError(f"--tlog {path}: cannot open ({exc.strerror or exc})") from None
        self._last_flush = time.perf_counter()
        self.frames = 0
        # id(message) -> (message, frames of it each channel wrote): a message object sent on a second
        # link is a copy of one already logged (the message is held so that its id stays unique).
        self._sent: OrderedDict[int, tuple[Any, dict[int, int]]] = OrderedDict()

    def record(self, frame: bytes | bytearray) -> None:
        fh = self._fh
        if fh is None:
            return
        fh.write(_STAMP.pack(int(time.time() * 1e6)))
        fh.write(frame)
        self.frames += 1
        now = time.perf_counter()
        if now - self._last_flush >= FLUSH_S:
            fh.flush()
            self._last_flush = now

    def flush(self) -> None:
        if self._fh is not None:
            self._fh.flush()

    def close(self) -> None:
        if self._fh is not None:
            self._fh.close()
            self._fh = None

    # ---- a LinkTap of the Autopilot (vfc.mavlink.autopilot): every frame sent and parsed -------------
    def bind(self, say: Say) -> dict[str, Handler]:
        return {}

    def open_channel(self, ch: Channel) -> None:
        link = _RecordingLink(ch.link, self)
        ch.link = link
        ch.mav.file = link
        send = ch.send

        def logged_send(msg: Any) -> None:
            link.recording = self._first_copy(ch.index, msg)
            try:
                send(msg)
            finally:
                link.recording = True

        ch.send = logged_send

    def _first_copy(self, index: int, msg: Any) -> bool:
        """True unless msg is a copy of a message already written on another link."""
        key = id(msg)
        entry = self._sent.get(key)
        if entry is None or entry[0] is not msg:
            entry = (msg, {})
            self._sent[key] = entry
            if len(self._sent) > _RECENT:
                self._sent.popitem(last=False)
        counts = entry[1]
        n = counts.get(index, 0) + 1
        counts[index] = n
        return n > max((c for i, c in counts.items() if i != index), default=0)

    def received(self, ch: Channel, m: Message) -> None:
        if m.get_type() != "BAD_DATA":
            self.record(m.get_msgbuf())


class _RecordingLink:
    """A link whose writes are also recorded, unless `recording` is off (everything else passes through)."""

    def __init__(self, link: Any, tlog: Tlog) -> None:
        self._link = link
        self._tlog = tlog
        self.recording = True

    def write(self, buf: bytes) -> None:
        if self.recording:
            self._tlog.record(buf)
        self._link.write(buf)

    def flush(self) -> None:
        self._link.flush()

    def __getattr__(self, name: str) -> Any:
        return getattr(self._link, name)


def read(path: str | Path) -> list[tuple[int, bytes]]:
    """(timestamp_us, frame) records of a tlog, parsed independently of the writer (frame length from the
    MAVLink 1/2 header; a torn record at the end is dropped)."""
    data = Path(path).read_bytes()
    out: list[tuple[int, bytes]] = []
    i = 0
    while i + 8 + 3 <= len(data):
        (ts,) = _STAMP.unpack_from(data, i)
        j = i + 8
        magic, plen = data[j], data[j + 1]
        if magic == 0xFD:
            n = 10 + plen + 2 + (13 if data[j + 2] & 1 else 0)
        elif magic == 0xFE:
            n = 6 + plen + 2
        else:
            raise ValueError(f"{path}: no MAVLink frame at byte {j}")
        if j + n > len(data):
            break
        out.append((ts, data[j : j + n]))
        i = j + n
    return out
