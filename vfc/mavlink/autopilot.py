"""The autopilot face: channels (links with their codecs), dispatch of incoming messages to the
services, telemetry on dividers, STATUSTEXT for refusals and the vehicle's notices.

Runs inside the loop's thread: `poll(k)` reads every link (non-blocking, batched) and answers; `emit(k)`
sends the streams due at tick k. Nothing here blocks and nothing opens sockets before `start()`.
"""

from __future__ import annotations

import logging
import math
import select
import time
from collections.abc import Callable
from typing import Any, Protocol

from vfc.config import Config
from vfc.errors import VfcError
from vfc.flight_types import AttitudeTarget, OffboardTarget, Severity
from vfc.mavlink import commands, offboard, pymav
from vfc.mavlink.convert import Geo, decode_sticks, thrust_max_n
from vfc.mavlink.links import Channel, open_link
from vfc.mavlink.missions import MissionService
from vfc.mavlink.params import ParamService
from vfc.mavlink.ports import Message, Ports
from vfc.mavlink.scheduler import Scheduler
from vfc.mavlink.streams import Stream, Telemetry
from vfc.vehicle import Vehicle

log = logging.getLogger("vfc.mavlink")
MAV_TYPE_GCS = 6
STATUSTEXT_LEN = 50  # characters of one STATUSTEXT; longer texts go in chunks (MAVLink 2 id, chunk_seq)
STATUSTEXT_CHUNKS = 256  # chunk_seq is one byte
FTP_NAK, FTP_FILE_NOT_FOUND = 129, 10


Handler = Callable[[Channel, Message], None]
Say = Callable[..., None]  # statustext(severity, text, throttle_s=0.0): a STATUSTEXT on every link


class LinkTap(Protocol):
    """What sees every link an Autopilot opens and every frame it parses (the tlog, signing). Given to
    the Autopilot when it is made (vfc.runtime.build); the Autopilot binds it once."""

    def bind(self, say: Say) -> dict[str, Handler]:
        """How the tap speaks to the links; returns the message types it answers (e.g. SETUP_SIGNING)."""
        ...

    def open_channel(self, ch: Channel) -> None:
        """A link is open; nothing has been sent on it yet."""
        ...

    def received(self, ch: Channel, m: Message) -> None:
        """A frame parsed on ch (BAD_DATA included), before it is handled."""
        ...


class Autopilot:
    """A PX4-looking MAVLink autopilot in front of a Vehicle, on any number of links; `taps` see every
    link and frame (LinkTap)."""

    def __init__(
        self,
        vehicle: Vehicle,
        urls: list[str],
        sysid: int = 1,
        streams: tuple[Stream, ...] = (),
        taps: tuple[LinkTap, ...] = (),
    ) -> None:
        if not 1 <= sysid <= 255:
            raise VfcError(f"--sysid {sysid}: must be 1..255")
        self.vehicle = vehicle
        self.sysid = sysid
        self.urls = list(urls)
        self.d = pymav.dialect()
        self._cfg = vehicle.cfg  # the config the home position was last read from
        f = vehicle.cfg.flight
        self.geo = Geo(f.home_lat, f.home_lon, f.home_alt)
        self.telemetry = Telemetry(self.d, vehicle, self.geo, round(time.time() * 1e6), streams)
        self._text_id = 0  # id of the last chunked STATUSTEXT (1..65535; 0 marks a single chunk)
        self.scheduler = Scheduler(self.telemetry, vehicle.dt)
        streams = _StreamPort(self.telemetry, self.scheduler, vehicle)
        self.ports = Ports(vehicle, lambda: self.geo, streams, self)  # what the services may touch
        self.params = ParamService(self.ports)
        self.missions = MissionService(self.ports)
        self.commands = commands.CommandService(self.ports)
        self.channels: list[Channel] = []
        self._readable = select.poll()  # the UDP links' sockets: one syscall tells which have data
        self._polled: dict[int, int] = {}  # channel index -> fd of its UDP socket
        self._after: list[tuple[Channel, Message]] = []
        self._throttle: dict[str, float] = {}
        self._taps = taps
        self._dispatch: dict[str, Handler] = {
            "HEARTBEAT": self._heartbeat,
            "COMMAND_LONG": self.commands.handle,
            "COMMAND_INT": self.commands.handle,
            "SET_MODE": self._set_mode,
            "PARAM_REQUEST_LIST": lambda ch, m: self.params.request_list(ch),
            "PARAM_REQUEST_READ": lambda ch, m: self.params.request_read(
                ch, _name(m.param_id), m.param_index
            ),
            "PARAM_SET": lambda ch, m: self.params.set(ch, _name(m.param_id), m.param_value, m.param_type),
            "MISSION_REQUEST_LIST": self.missions.request_list,
            "MISSION_REQUEST_INT": lambda ch, m: self.missions.request_item(ch, m, True),
            "MISSION_REQUEST": lambda ch, m: self.missions.request_item(ch, m, False),
            "MISSION_COUNT": self.missions.count,
            "MISSION_ITEM_INT": self.missions.item,
            "MISSION_ITEM": self.missions.item,
            "MISSION_CLEAR_ALL": self.missions.clear,
            "MISSION_SET_CURRENT": self.missions.set_current,
            "SET_POSITION_TARGET_LOCAL_NED": self._setpoint_local,
            "SET_POSITION_TARGET_GLOBAL_INT": self._setpoint_global,
            "SET_ATTITUDE_TARGET": self._attitude_target,
            "MANUAL_CONTROL": self._manual_control,
            "TIMESYNC": self._timesync,
            "PING": self._ping,
            "FILE_TRANSFER_PROTOCOL": self._ftp,
        }

        for tap in taps:
            self._dispatch.update(tap.bind(self.statustext))

    def add_stream(self, stream: Stream) -> None:
        """Send a stream from outside vfc (vfc.mavlink.streams.Stream) from now on, on every link."""
        self.telemetry.register(stream)
        for ch in self.channels:
            self.scheduler.set_interval(ch, stream.msgid, None, self.vehicle.k)

    # ---- lifecycle --------------------------------------------------------------------------------
    def start(self) -> None:
        """Open the links and send the first HEARTBEAT at once."""
        for i, url in enumerate(self.urls):
            link = open_link(url)
            link.open()
            ch = Channel(i, link, self.d, self.sysid)
            for tap in self._taps:
                tap.open_channel(ch)
            self.scheduler.add_channel(ch, self.vehicle.k)
            self.channels.append(ch)
            fd = link.fileno()
            if fd is not None:
                self._readable.register(fd, select.POLLIN)
                self._polled[i] = fd
            log.info(
                "link %d: %s",
                i,
                url + (f" (local port {link.local_port})" if hasattr(link, "local_port") else ""),
            )
        self.emit(self.vehicle.k)

    def close(self) -> None:
        for ch in self.channels:
            ch.link.close()  # sends what is still queued first
        self.channels = []
        self._readable, self._polled = select.poll(), {}

    # ---- per tick ---------------------------------------------------------------------------------
    def emit(self, k: int) -> None:
        """Send the streams due at tick k, and everything written this tick, one datagram a link."""
        self.scheduler.emit(self.channels, k)
        for ch in self.channels:
            ch.link.flush()

    def poll(self, k: int) -> None:
        """Read and answer everything waiting on every link, then the vehicle's notices."""
        own = (self.sysid, 1)
        polled = self._polled
        ready = {fd for fd, _ in self._readable.poll(0)} if polled else ()
        for ch in self.channels:
            if ch.index in polled and polled[ch.index] not in ready:
                continue  # nothing waiting on this socket
            signed_only = ch.mav.signing.secret_key is not None
            for i, data in enumerate(ch.link.read()):
                try:
                    msgs = ch.mav.parse_buffer(data) or ()
                except Exception as exc:  # pymavlink raises many kinds on malformed input
                    ch.bad += 1
                    log.debug("link %d: unparsable frame: %s", ch.index, exc)
                    continue
                peer = False
                for m in msgs:
                    for tap in self._taps:
                        tap.received(ch, m)
                    if not peer and _valid(m, signed_only):
                        ch.link.heard(i)  # replies go to senders of valid (signing on: signed) frames
                        peer = True
                    if (m.get_srcSystem(), m.get_srcComponent()) == own:
                        continue
                    ch.rx += 1
                    handler = self._dispatch.get(m.get_type())
                    if handler is None or not self._for_me(m):
                        continue
                    try:
                        handler(ch, m)
                    except Exception:  # a bug in a handler must not stop the vehicle
                        log.exception("link %d: handling %s failed", ch.index, m.get_type())
        self.params.pump()
        self.missions.poll()
        v = self.vehicle
        if v.cfg is not self._cfg:
            self._config_changed(v.cfg)
        if v.notices:
            for sev, text in v.drain_notices():
                self.statustext(sev, text)
        if v.reached:
            for seq in v.drain_reached():
                self.broadcast(self.d.MAVLink_mission_item_reached_message(seq))
                self.broadcast(self.telemetry.mission_current())
        for ch in self.channels:
            ch.link.flush()  # replies leave now, not a tick later

    def _for_me(self, m: Message) -> bool:
        ts = getattr(m, "target_system", 0)
        if ts not in (0, self.sysid):
            return False
        tc = getattr(m, "target_component", 0)
        return tc in (0, 1) or m.get_type() in ("PING", "TIMESYNC")

    # ---- helpers for the services -----------------------------------------------------------------
    def broadcast(self, msg: Message) -> None:
        for ch in self.channels:
            ch.send(msg)

    def statustext(self, severity: Severity, text: str, throttle_s: float = 0.0) -> None:
        """Send a text to every link: one STATUSTEXT (id 0) up to 50 characters, else chunks of 50 that
        share a nonzero id, chunk_seq 0, 1, ..., the last one shorter than 50 (NUL-padded), as PX4's
        STATUSTEXT stream sends them and QGC's StatusTextHandler joins them."""
        if throttle_s:
            t = self.vehicle.t
            if t - self._throttle.get(text, -math.inf) < throttle_s:
                return
            self._throttle[text] = t
        log.info("statustext: %s", text)
        raw = text.encode("utf-8", "replace")[: STATUSTEXT_LEN * STATUSTEXT_CHUNKS - 1]
        if len(raw) <= STATUSTEXT_LEN:
            self.broadcast(self.d.MAVLink_statustext_message(severity, raw, 0, 0))
            return
        if len(raw) % STATUSTEXT_LEN == 0:
            raw += b" "  # a full last chunk would leave the receiver waiting for one more
        self._text_id = self._text_id % 0xFFFF + 1
        for seq, i in enumerate(range(0, len(raw), STATUSTEXT_LEN)):
            chunk = raw[i : i + STATUSTEXT_LEN]
            self.broadcast(self.d.MAVLink_statustext_message(severity, chunk, self._text_id, seq))

    def after_ack(self, ch: Channel, msg: Message) -> None:
        """Queue a message to go out right after the COMMAND_ACK being prepared."""
        self._after.append((ch, msg))

    def flush_after_ack(self, ch: Channel) -> None:
        for c, m in self._after:
            c.send(m)
        self._after.clear()

    def _config_changed(self, cfg: Config) -> None:
        """A new config was accepted (PARAM_SET, the bus): the home position follows HOME_*."""
        self._cfg = cfg
        f = cfg.flight
        if (f.home_lat, f.home_lon, f.home_alt) != (self.geo.lat0, self.geo.lon0, self.geo.alt0):
            self.geo = self.telemetry.geo = Geo(f.home_lat, f.home_lon, f.home_alt)
            self.broadcast(self.telemetry.home_position())

    # ---- handlers ---------------------------------------------------------------------------------
    def _heartbeat(self, ch: Channel, m: Message) -> None:
        if m.type == MAV_TYPE_GCS:
            self.vehicle.gcs_heartbeat()

    def _set_mode(self, ch: Channel, m: Message) -> None:
        cm = m.custom_mode
        reply = commands.set_mode(self.ports, m.base_mode, (cm >> 16) & 0xFF, (cm >> 24) & 0xFF)
        if reply.text:
            self.statustext(Severity.WARNING, reply.text)

    def _setpoint_local(self, ch: Channel, m: Message) -> None:
        self._setpoint(offboard.decode_local(m, self.vehicle.status()))

    def _setpoint_global(self, ch: Channel, m: Message) -> None:
        self._setpoint(offboard.decode_global(m, self.geo))

    def _attitude_target(self, ch: Channel, m: Message) -> None:
        p = self.vehicle.plant.params
        target = offboard.decode_attitude(m, thrust_max_n(p.b, p.km, p.cv, p.tau_h))
        if target is not None:  # None: neither attitude nor body rates asked (PX4 ignores it too)
            self._setpoint(target)

    def _setpoint(self, target: OffboardTarget | AttitudeTarget | str) -> None:
        if isinstance(target, str):
            self.statustext(Severity.WARNING, f"Setpoint ignored: {target}", throttle_s=1.0)
            return
        self.vehicle.offboard_setpoint(target)  # refusals come back as (throttled) notices

    def _manual_control(self, ch: Channel, m: Message) -> None:
        if m.target in (0, self.sysid):  # PX4: target 0 or this system
            self.vehicle.manual_input(decode_sticks(m.x, m.y, m.z, m.r))

    def _timesync(self, ch: Channel, m: Message) -> None:
        if m.tc1 == 0:
            ch.send(self.d.MAVLink_timesync_message(round(self.vehicle.t * 1e9), m.ts1))

    def _ping(self, ch: Channel, m: Message) -> None:
        if m.target_system == 0:
            ch.send(self.d.MAVLink_ping_message(m.time_usec, m.seq, m.get_srcSystem(), m.get_srcComponent()))

    def _ftp(self, ch: Channel, m: Message) -> None:
        """MAVFTP is not offered: NAK every request with FileNotFound (MAVProxy then lists parameters)."""
        p = bytes(m.payload)
        seq = int.from_bytes(p[0:2], "little")
        session, opcode = p[2], p[3]
        reply = bytearray(251)
        reply[0:2] = ((seq + 1) & 0xFFFF).to_bytes(2, "little")
        reply[2], reply[3], reply[4], reply[5] = session, FTP_NAK, 1, opcode
        reply[12] = FTP_FILE_NOT_FOUND
        ch.send(
            self.d.MAVLink_file_transfer_protocol_message(
                0, m.get_srcSystem(), m.get_srcComponent(), list(reply)
            )
        )


class _StreamPort:
    """The streams as the services see them (vfc.mavlink.ports.Streams): telemetry and its scheduler."""

    def __init__(self, telemetry: Telemetry, scheduler: Scheduler, vehicle: Vehicle) -> None:
        self._tm, self._sched, self._v = telemetry, scheduler, vehicle

    def build(self, msgid: int) -> Message | None:
        return self._tm.build(msgid)

    def sends(self, msgid: int) -> bool:
        return msgid in self._tm.builders

    def available_modes(self, index: int) -> list[Message]:
        return self._tm.available_modes(index)

    def home_position(self) -> Message:
        return self._tm.home_position()

    def autopilot_version(self) -> Message:
        return self._tm.autopilot_version()

    def mission_current(self) -> Message:
        return self._tm.mission_current()

    def set_interval(self, ch: Channel, msgid: int, interval_s: float | None) -> bool:
        return self._sched.set_interval(ch, msgid, interval_s, self._v.k)

    def interval_s(self, ch: Channel, msgid: int) -> float:
        return self._sched.interval_s(ch, msgid)


def _valid(m: Message, signed_only: bool) -> bool:
    """A frame that CRC-checked as a known message (and, signing on, carried a good signature)."""
    t = m.get_type()
    if t == "BAD_DATA" or t.startswith("UNKNOWN_"):
        return False
    return m.get_signed() or not signed_only


def _name(param_id: Any) -> str:
    if isinstance(param_id, bytes):
        param_id = param_id.decode("ascii", "replace")
    return param_id.split("\0", 1)[0]
