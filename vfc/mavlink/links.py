"""Links: byte transports (UDP in our own non-blocking sockets; anything else through mavutil) and the
per-link MAVLink codec with its own sequence numbers and stream rates.

`udpout:HOST:PORT` sends to HOST:PORT until someone talks to it, then replies to whoever talks (as PX4
SITL); it hears packets from any address and port. `udpin:HOST:PORT` (or `udp:`) listens and replies to
whoever talks. Other pymavlink connection strings (tcp:, tcpin:, serial devices) go through mavutil.
"""

from __future__ import annotations

import contextlib
import io
import logging
import socket
import time
from typing import Any

from vfc.errors import VfcError
from vfc.mavlink.wire import encoder

log = logging.getLogger("vfc.mavlink")

MAX_PEERS = 8  # a link replies to at most this many distinct talkers at once
PEER_TIMEOUT_S = 5.0  # wall seconds without a valid frame after which a talker's slot is free again
_READ_BURST = 64  # datagrams read per poll at most, so a flood cannot stall the loop
DATAGRAM_MAX = 1200  # bytes: frames written in one tick leave in one datagram up to this size (< MTU)


def resolve_ipv4(url: str, host: str, port: int) -> tuple[str, int]:
    """host:port as a numeric IPv4 address; a name that does not resolve is a one-line VfcError."""
    try:
        info = socket.getaddrinfo(host, port, socket.AF_INET, socket.SOCK_DGRAM)
    except (OSError, UnicodeError) as exc:  # socket.gaierror; UnicodeError: not a valid host name
        why = exc.strerror if isinstance(exc, OSError) else "not a valid host name"
        raise VfcError(f"link {url!r}: cannot resolve {host!r} to an IPv4 address ({why})") from None
    addr = info[0][4]
    return str(addr[0]), int(addr[1])


class UdpLink:
    """A non-blocking UDP socket that replies to whoever talks to it."""

    def __init__(self, url: str, mode: str, host: str, port: int) -> None:
        self.url = url
        self.mode = mode
        self._addr = (host, port)
        self.peers: list[tuple[str, int]] = []
        self._last: dict[tuple[str, int], float] = {}  # peer -> monotonic time of its last valid frame
        self.sock: socket.socket | None = None
        self.errors = 0
        self.sources: list[tuple[str, int]] = []  # sender of each datagram of the last read()
        self._queued: list[bytes] = []  # frames written since the last flush()
        self._queued_n = 0  # their bytes

    def open(self) -> None:
        self._addr = resolve_ipv4(self.url, *self._addr)  # once: a name in sendto() resolves every send
        s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        if self.mode == "udpin":
            s.bind(self._addr)
        else:
            s.bind(("0.0.0.0", 0))
            self.peers = [self._addr]
        s.setblocking(False)
        self.sock = s

    def fileno(self) -> int | None:
        return self.sock.fileno() if self.sock else None

    @property
    def local_port(self) -> int:
        return self.sock.getsockname()[1] if self.sock else 0

    def read(self) -> list[bytes]:
        out: list[bytes] = []
        self.sources = src = []
        s = self.sock
        if s is None:
            return out
        for _ in range(_READ_BURST):
            try:
                data, addr = s.recvfrom(65535)
            except (BlockingIOError, InterruptedError):
                break
            except OSError:  # e.g. ICMP port unreachable from an earlier send
                self.errors += 1
                continue
            out.append(data)
            src.append(addr)
        return out

    def heard(self, i: int) -> None:
        """Datagram i of the last read() held a valid frame: its sender becomes a peer (garbage never
        makes one, so a flood of junk from many addresses cannot push the ground station out)."""
        self._heard(self.sources[i])

    def _heard(self, addr: tuple[str, int]) -> None:
        """First come, first served: a talker keeps its slot while it keeps talking (valid frames within
        PEER_TIMEOUT_S), so a flood of new senders cannot push an active ground station out; a new
        talker gets a free or stale slot, or none until one frees up."""
        now = time.monotonic()
        last = self._last
        if addr in last:
            last[addr] = now
            return
        peers = self.peers
        if self.mode == "udpout" and peers == [self._addr] and not last:
            peers.clear()  # someone talks: reply to them instead of the configured address
        if len(peers) >= MAX_PEERS:
            stale = [p for p in peers if now - last.get(p, now) > PEER_TIMEOUT_S]
            for p in stale:
                peers.remove(p)
                del last[p]
            if len(peers) >= MAX_PEERS:
                return
        peers.append(addr)
        last[addr] = now

    def write(self, buf: bytes) -> None:
        """Queue a frame; `flush()` sends the queue as one datagram (as PX4 and ArduPilot do on UDP)."""
        if self.sock is None:
            return
        if self._queued_n + len(buf) > DATAGRAM_MAX:
            self.flush()
        self._queued.append(buf)
        self._queued_n += len(buf)

    def flush(self) -> None:
        """Send the queued frames to every peer in one datagram each."""
        q = self._queued
        if not q:
            return
        data = q[0] if len(q) == 1 else b"".join(q)
        q.clear()
        self._queued_n = 0
        s = self.sock
        if s is None:
            return
        for p in self.peers:
            try:
                s.sendto(data, p)
            except OSError:  # nobody listening, buffer full: the datagram is lost, the vehicle goes on
                self.errors += 1

    def close(self) -> None:
        if self.sock is not None:
            self.flush()
            self.sock.close()
            self.sock = None


class MavutilLink:
    """Any other pymavlink connection string, through mavutil's byte-level read/write."""

    def __init__(self, url: str) -> None:
        self.url = url
        self.conn: Any = None
        self.errors = 0

    def open(self) -> None:
        from vfc.mavlink import pymav

        said = io.StringIO()  # mavutil prints its retries ("... sleeping"): logged, not on stdout
        try:
            with contextlib.redirect_stdout(said):
                self.conn = pymav.mavutil().mavlink_connection(self.url, autoreconnect=True)
        except Exception as exc:  # mavutil raises whatever the transport raises
            raise VfcError(f"link {self.url!r}: {exc}") from None
        finally:
            for line in said.getvalue().splitlines():
                log.debug("link %r: %s", self.url, line)

    def heard(self, i: int) -> None:
        pass  # mavutil keeps its own peer

    def fileno(self) -> int | None:
        return None  # read every poll (mavutil buffers on its own)

    def read(self) -> list[bytes]:
        try:
            data = self.conn.recv(65535)
        except OSError:
            self.errors += 1
            return []
        return [data] if data else []

    def write(self, buf: bytes) -> None:
        try:
            self.conn.write(buf)
        except OSError:
            self.errors += 1

    def flush(self) -> None:
        pass  # written at once

    def close(self) -> None:
        if self.conn is not None:
            self.conn.close()
            self.conn = None


def open_link(url: str) -> UdpLink | MavutilLink:
    """A link for a connection string (not yet opened)."""
    kind, _, rest = url.partition(":")
    if kind in ("udpout", "udpin", "udp"):
        host, _, port = rest.rpartition(":")
        if not host or not port.isdigit() or not 0 < int(port) < 65536:
            raise VfcError(f"link {url!r}: expected {kind}:HOST:PORT")
        return UdpLink(url, "udpout" if kind == "udpout" else "udpin", host, int(port))
    if not rest and "/" not in url and not url.upper().startswith("COM"):
        raise VfcError(f"link {url!r}: not a pymavlink connection string (udpout:HOST:PORT, tcp:...)")
    return MavutilLink(url)


def check_url(url: str) -> None:
    """Raise VfcError (one line) for a connection string that cannot open: malformed, or a UDP host
    that does not resolve."""
    link = open_link(url)
    if isinstance(link, UdpLink):
        resolve_ipv4(url, *link._addr)


class Channel:
    """One link with its MAVLink codec (own sequence numbers), its stream dividers and when each is due."""

    def __init__(self, index: int, link: UdpLink | MavutilLink, dialect: Any, sysid: int) -> None:
        self.index = index
        self.link = link
        self.mav = dialect.MAVLink(link, srcSystem=sysid, srcComponent=1)
        self.mav.robust_parsing = True
        self.dividers: dict[int, int] = {}  # message id -> base ticks between sends (0: off)
        self.due: dict[int, int] = {}  # message id -> tick at which it is next sent
        self.rx = 0
        self.bad = 0

    def send(self, msg: Any) -> None:
        """Frame and write msg: `vfc.mavlink.wire` for unsigned numeric messages, else pymavlink."""
        mav = self.mav
        enc = encoder(type(msg))
        if enc is None or mav.signing.sign_outgoing or mav.send_callback is not None:
            mav.send(msg)
            return
        seq = mav.seq
        buf = enc.frame(msg, seq, mav.srcSystem, mav.srcComponent)
        mav.file.write(buf)  # the link, or the tlog wrapped around it
        mav.seq = (seq + 1) % 256
        mav.total_packets_sent += 1
        mav.total_bytes_sent += len(buf)
