"""MAVLink 2 message signing on every channel of an Autopilot (`vfc run --signing-key FILE`).

pymavlink does the cryptography (`MAVLink.signing`: SHA-256 over key + frame, 48-bit tag, per-stream
timestamps); this module decides the policy around it:
- every frame sent is signed (link_id = the channel's index);
- a frame received unsigned or wrongly signed is dropped by the parser unless its message is in the
  allowed-unsigned list (default HEARTBEAT, RADIO_STATUS), and a STATUSTEXT says so (at most every 5 s);
  commands, setpoints, parameter writes and mission uploads are never in the default list;
- a forged frame cannot poison the stream-timestamp table (pymavlink records a stream's timestamp
  before it checks the tag; a failed check is undone here);
- the outgoing timestamp (10 us units since 2015-01-01) starts at max(now, last persisted + MARGIN) and
  is persisted atomically every PERSIST_S by a background thread and at close, so it never goes back
  across restarts, even after a kill;
- SETUP_SIGNING is honoured only when it arrives signed with the current key: a new key (written to
  the key file atomically) or, all-zero key and timestamp, signing off (the key file is removed).
"""

from __future__ import annotations

import logging
import threading
import time
from pathlib import Path
from typing import TYPE_CHECKING, Any

from vfc.errors import VfcError
from vfc.flight_types import Severity
from vfc.mavlink.links import Channel
from vfc.mavlink.ports import Message
from vfc.persist import write_atomic

if TYPE_CHECKING:
    from vfc.mavlink.autopilot import Handler, Say

log = logging.getLogger("vfc.signing")
EPOCH_2015 = 1420070400
PERSIST_S = 0.25
MARGIN = 10 * 100_000  # 10 s in signing units
DEFAULT_UNSIGNED = ("HEARTBEAT", "RADIO_STATUS")
REFUSED_TEXT = "Unsigned or badly signed message refused"
NEVER_UNSIGNED = ("SETUP_SIGNING",)


def now_stamp() -> int:
    """The wall clock as a signing timestamp (10 us units since 2015-01-01 00:00 UTC)."""
    return int((time.time() - EPOCH_2015) * 100_000)


def read_key(path: str | Path) -> bytes:
    """A 32-byte key from a file of 32 raw bytes or 64 hex digits (VfcError otherwise)."""
    p = Path(path)
    try:
        raw = p.read_bytes()
    except OSError as exc:
        raise VfcError(f"--signing-key {path}: cannot read ({exc.strerror or exc})") from None
    if len(raw) == 32:
        return raw
    text = raw.strip()
    if len(text) == 64:
        try:
            return bytes.fromhex(text.decode("ascii"))
        except (ValueError, UnicodeDecodeError):
            pass
    raise VfcError(f"--signing-key {path}: expected 32 raw bytes or 64 hex digits, got {len(raw)} bytes")


def policy_ids(dialect: Any, names: list[str] | tuple[str, ...]) -> frozenset[int]:
    """Message ids of the allowed-unsigned message names (VfcError for an unknown or forbidden name)."""
    ids = set()
    for name in names:
        n = name.strip().upper()
        if not n:
            continue
        if n in NEVER_UNSIGNED:
            raise VfcError(f"--signing-allow-unsigned: {n} is never accepted unsigned")
        mid = getattr(dialect, f"MAVLINK_MSG_ID_{n}", None)
        if mid is None:
            raise VfcError(f"--signing-allow-unsigned: no MAVLink message {n!r}")
        ids.add(mid)
    return frozenset(ids)


class Signing:
    """Signing policy and state for the channels of one Autopilot."""

    def __init__(
        self,
        key: bytes,
        allow_unsigned: frozenset[int],
        state_path: str | Path | None = None,
        key_path: str | Path | None = None,
    ) -> None:
        self.key: bytes | None = key
        self.allowed = allow_unsigned
        self.key_path = Path(key_path) if key_path else None
        self.state_path = Path(state_path) if state_path else None
        self.timestamp = max(now_stamp(), self._persisted() + MARGIN)
        self.refused = 0
        self.channels: list[Channel] = []
        self._say: Say | None = None
        self._saved = -1
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None

    # ---- a LinkTap of the Autopilot (vfc.mavlink.autopilot) ------------------------------------------
    def bind(self, say: Say) -> dict[str, Handler]:
        """Refusals are told with say; SETUP_SIGNING is answered here."""
        self._say = say
        return {"SETUP_SIGNING": self._setup_signing}

    def open_channel(self, ch: Channel) -> None:
        """Sign on ch; the first channel saves the timestamp and starts persisting it."""
        self._setup_channel(ch)
        if self._saved < 0:
            self._save()
        if self.state_path is not None and self._thread is None:
            self._thread = threading.Thread(target=self._persist_loop, name="vfc-signing-state", daemon=True)
            self._thread.start()

    def received(self, ch: Channel, m: Message) -> None:
        if m.get_type() == "BAD_DATA" and getattr(m, "reason", "") == "Invalid signature":
            self.refused += 1
            self._tell(Severity.WARNING, REFUSED_TEXT, throttle_s=5.0)

    def _tell(self, sev: Severity, text: str, throttle_s: float = 0.0) -> None:
        if self._say is not None:
            self._say(sev, text, throttle_s=throttle_s)

    def close(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=1.0)
        self._save()

    def _setup_channel(self, ch: Channel) -> None:
        mav = ch.mav
        s = mav.signing
        s.secret_key = self.key
        s.sign_outgoing = self.key is not None
        s.link_id = ch.index & 0xFF
        s.timestamp = self.timestamp
        s.allow_unsigned_callback = self._allow if self.key is not None else None
        original = mav.check_signature

        def check_signature(msgbuf: bytearray, src_system: int, src_component: int) -> bool:
            key = (msgbuf[-13], src_system, src_component)
            table = s.stream_timestamps
            before = table.get(key)
            ok = original(msgbuf, src_system, src_component)
            if not ok:  # a forged frame must not move the stream's timestamp (no lock-out by forgery)
                if before is None:
                    table.pop(key, None)
                else:
                    table[key] = before
            return ok

        mav.check_signature = check_signature
        self.channels.append(ch)

    def _allow(self, mav: Any, msg_id: int) -> bool:
        return msg_id in self.allowed

    # ---- SETUP_SIGNING ------------------------------------------------------------------------------
    def _setup_signing(self, ch: Channel, m: Message) -> None:
        if self.key is None or not m.get_signed():
            self._tell(Severity.WARNING, "SETUP_SIGNING refused: not signed with the current key")
            return
        key = bytes(m.secret_key)
        if not any(key) and m.initial_timestamp == 0:
            self.key = None
            if self.key_path is not None:
                self.key_path.unlink(missing_ok=True)
            self._tell(Severity.WARNING, "Signing disabled by SETUP_SIGNING")
        else:
            if self.key_path is not None:
                write_atomic(self.key_path, key.hex() + "\n")
            self.key = key
            self._tell(Severity.NOTICE, "Signing key changed by SETUP_SIGNING")
        self.timestamp = max(self.current(), m.initial_timestamp)
        chans, self.channels = self.channels, []
        for c in chans:
            self._setup_channel(c)

    # ---- timestamps ---------------------------------------------------------------------------------
    def current(self) -> int:
        """The highest outgoing timestamp of any channel (what must never be reused)."""
        return max([self.timestamp, *(c.mav.signing.timestamp for c in self.channels)])

    def _persisted(self) -> int:
        if self.state_path is None or not self.state_path.exists():
            return 0
        try:
            return int(self.state_path.read_text().strip() or 0)
        except (OSError, ValueError) as exc:
            raise VfcError(f"signing state {self.state_path}: unreadable ({exc})") from None

    def _save(self) -> None:
        if self.state_path is None:
            return
        ts = self.current()
        if ts == self._saved:
            return
        try:
            write_atomic(self.state_path, f"{ts}\n")
            self._saved = ts
        except OSError as exc:
            log.error("signing state %s not saved: %s", self.state_path, exc)

    def _persist_loop(self) -> None:
        while not self._stop.wait(PERSIST_S):
            self._save()
