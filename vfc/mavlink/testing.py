"""An in-process live vehicle on loopback UDP in lockstep, with a real pymavlink client: for tests and
examples. Simulated time passes only in `run()`/`wait()`, so a test decides exactly how much flight time
goes by between its messages, and every timeout is in simulated seconds.
"""

from __future__ import annotations

import math
import socket
from collections import deque
from collections.abc import Callable
from typing import Any

from vfc import config
from vfc.bus.session import BusConfig
from vfc.mavlink import pymav
from vfc.mavlink.autopilot import LinkTap
from vfc.mavlink.streams import Stream
from vfc.runtime.build import RunOptions, build
from vfc.runtime.clock import LockstepClock
from vfc.vehicle import Vehicle

CHUNK_S = 0.02  # the client drains its socket after every 20 ms of simulated time


def free_udp_port() -> int:
    """A loopback UDP port free a moment ago: only a candidate (another process may take it before the
    caller binds it), so the caller binds it and tries another when the bind fails."""
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def listen(source_system: int = 255, source_component: int = 190) -> tuple[Any, int]:
    """A pymavlink `udpin` client on a loopback port the system picks, and that port: the client holds it
    from the start, so a vehicle told to send there (`udpout:127.0.0.1:PORT`) reaches only this client."""
    conn = pymav.mavutil().mavlink_connection(
        "udpin:127.0.0.1:0", source_system=source_system, source_component=source_component
    )
    return conn, conn.port.getsockname()[1]


class TimedOut(AssertionError):
    """A wait ran out of simulated time (a test failure, never a skip)."""


class LiveSim:
    """Vehicle + autopilot (GCS link `udpout` to a free port) + a pymavlink `udpin` client on that port;
    `streams`: telemetry streams added from outside vfc (vfc.mavlink.streams.Stream); `taps`: observers
    of every link and frame (vfc.mavlink.autopilot.LinkTap: signing, a tlog)."""

    def __init__(
        self,
        cfg: config.Config | None = None,
        *,
        sysid: int = 1,
        vehicle: Vehicle | None = None,
        bus: BusConfig | None = None,
        streams: tuple[Stream, ...] = (),
        taps: tuple[LinkTap, ...] = (),
    ) -> None:
        self.cfg = cfg or config.build({})
        self.mavutil = pymav.mavutil()
        self.client, self.port = listen()
        opts = RunOptions((f"udpout:127.0.0.1:{self.port}",), sysid, bus=bus, streams=streams, taps=taps)
        self.running = build(self.cfg, opts, LockstepClock(), vehicle)  # as `vfc run` builds it
        self.vehicle, self.ap, self.loop = self.running.vehicle, self.running.ap, self.running.loop
        self.inbox: deque[Any] = deque(maxlen=200_000)
        self.running.start()
        self.bus = self.running.bus  # the Zenoh bus when `bus` was given, else None
        self.run(0.01)
        self.mav = self.client.mav

    def close(self) -> None:
        """Close the links and the bus (no goodbye: a test may look at the vehicle as it was)."""
        self.ap.close()
        if self.bus is not None:
            self.bus.close()
        self.client.close()

    def __enter__(self) -> LiveSim:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    @property
    def t(self) -> float:
        return self.vehicle.t

    def drain(self) -> None:
        while True:
            m = self.client.recv_match(blocking=False)
            if m is None:
                return
            if m.get_type() != "BAD_DATA":
                self.inbox.append(m)

    def run(self, sim_s: float, each: Callable[[], None] | None = None) -> None:
        """Advance sim_s of simulated time, draining the client as it goes; `each` runs every chunk."""
        end = self.vehicle.k + round(sim_s / self.vehicle.dt)
        chunk = round(CHUNK_S / self.vehicle.dt)
        while self.vehicle.k < end:
            if each is not None:
                each()
            self.loop.run(min(chunk, end - self.vehicle.k))
            self.drain()

    def clear(self) -> None:
        self.drain()
        self.inbox.clear()

    def take(self, mtype: str) -> list[Any]:
        """Remove and return every received message of a type."""
        out = [m for m in self.inbox if m.get_type() == mtype]
        if out:
            self.inbox = deque((m for m in self.inbox if m.get_type() != mtype), maxlen=self.inbox.maxlen)
        return out

    def wait(
        self,
        mtype: str,
        cond: Callable[[Any], bool] = lambda m: True,
        timeout_s: float = 5.0,
        each: Callable[[], None] | None = None,
        old: bool = False,
    ) -> Any:
        """The first message of a type meeting cond that arrives from now on (old: or already arrived)."""
        deadline = self.vehicle.t + timeout_s
        self.drain()
        seen = 0 if old else len(self.inbox)
        while True:
            box = self.inbox
            for i in range(seen, len(box)):
                m = box[i]
                if m.get_type() == mtype and cond(m):
                    del box[i]
                    return m
            seen = len(box)
            if self.vehicle.t >= deadline:
                raise TimedOut(
                    f"no {mtype} as wanted within {timeout_s} s of simulated time (t={self.t:.2f})"
                )
            self.run(CHUNK_S, each)

    def until(
        self, cond: Callable[[], bool], timeout_s: float, each: Callable[[], None] | None = None
    ) -> None:
        """Run until cond() holds (checked every chunk), or fail after timeout_s simulated seconds."""
        deadline = self.vehicle.t + timeout_s
        while not cond():
            if self.vehicle.t >= deadline:
                raise TimedOut(f"condition not met within {timeout_s} s of simulated time (t={self.t:.2f})")
            self.run(CHUNK_S, each)

    # ---- client-side actions ------------------------------------------------------------------------
    def command(self, cmd: int, *params: float, timeout_s: float = 2.0) -> Any:
        """Send a COMMAND_LONG and return its COMMAND_ACK."""
        p = [*params, *([0.0] * (7 - len(params)))]
        self.mav.command_long_send(self.ap.sysid, 1, cmd, 0, *p)
        return self.wait("COMMAND_ACK", lambda m: m.command == cmd, timeout_s)

    def setpoint_ned(
        self, n: float, e: float, d: float, yaw: float = math.nan, mask: int | None = None
    ) -> None:
        """SET_POSITION_TARGET_LOCAL_NED with a position (and a yaw when given)."""
        if mask is None:
            mask = 0x0DF8 if math.isnan(yaw) else 0x09F8
        self.mav.set_position_target_local_ned_send(
            self._ms(), self.ap.sysid, 1, 1, mask, n, e, d, 0, 0, 0, 0, 0, 0, 0 if math.isnan(yaw) else yaw, 0
        )

    def _ms(self) -> int:
        return round(self.vehicle.t * 1000) & 0xFFFFFFFF

    def local_ned(self) -> tuple[float, float, float]:
        """The next LOCAL_POSITION_NED (north, east, down), m."""
        self.take("LOCAL_POSITION_NED")
        m = self.wait("LOCAL_POSITION_NED", timeout_s=1.0)
        return m.x, m.y, m.z
