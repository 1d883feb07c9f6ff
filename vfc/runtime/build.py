"""The one builder of a live vehicle: a config and frozen run options -> vehicle, autopilot, loop, crash
safety and (optionally) the Zenoh bus, wired. `vfc run` (vfc/cli.py), `vfc.mavlink.testing.LiveSim` and
the bus tests build through here, so what they fly is what `vfc run` flies.

No network I/O here: `Running.start()` opens the bus and the links, `Running.close()` says goodbye
(disarm, last STATUSTEXT/HEARTBEAT, signing state, tlog) and closes them.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from vfc.bus.session import BusConfig
from vfc.bus.zenoh_backend import ZenohBus
from vfc.config import Config
from vfc.crash_safety import RunSafety, SafetyOptions
from vfc.mavlink.autopilot import Autopilot, LinkTap
from vfc.mavlink.streams import Stream
from vfc.runtime.clock import Clock
from vfc.runtime.live import live_loop
from vfc.runtime.loop import Loop
from vfc.scenario import Scenario
from vfc.vehicle import Vehicle


@dataclass(frozen=True, slots=True)
class RunOptions:
    """What a live vehicle is asked to be, apart from its config (vfc/cli.py makes it from `vfc run`'s
    arguments; tests make it directly)."""

    urls: tuple[str, ...] = ()  # MAVLink links, pymavlink connection strings (GCS, API, others)
    sysid: int = 1  # MAVLink system id, 1..255
    scenario: bool = False  # fly the config's scenario as `vfc sim` does
    safety: SafetyOptions = field(default_factory=SafetyOptions)  # --params, --tlog, --signing-*
    bus: BusConfig | None = None  # the Zenoh bus; None: no session at all
    streams: tuple[Stream, ...] = ()  # telemetry streams added from outside vfc (vfc.mavlink.streams)
    taps: tuple[LinkTap, ...] = ()  # more observers of every link and frame (vfc.mavlink.autopilot)


@dataclass(slots=True)
class Running:
    """A built live vehicle: run `loop` between `start()` and `close()`."""

    vehicle: Vehicle
    ap: Autopilot
    loop: Loop
    safety: RunSafety
    bus_config: BusConfig | None
    bus: ZenohBus | None = None

    def start(self) -> None:
        """Open the bus (when configured) and the links; the first HEARTBEAT goes out now."""
        if self.bus_config is not None:
            from vfc.bus.link import attach_bus

            self.bus = attach_bus(self.bus_config, self.vehicle, self.ap, self.loop)
        self.ap.start()

    def close(self) -> None:
        """Disarm and say goodbye on every link, then close the logs, the links and the bus."""
        self.safety.shutdown(self.vehicle, self.ap)
        self.ap.close()
        if self.bus is not None:
            self.bus.close()


def build(cfg: Config, opts: RunOptions, clock: Clock, vehicle: Vehicle | None = None) -> Running:
    """Wire a live vehicle of cfg (with --params' persisted values applied) behind its autopilot and loop.
    `vehicle`: one built by the caller instead (a test's own vehicle); persisted parameters then do not
    apply to it."""
    safety = RunSafety(opts.safety, cfg)  # parameter persistence, tlog, signing (docs/reliability.md)
    if vehicle is None:
        cfg = safety.cfg
        initial = Scenario.from_config(cfg).initial if opts.scenario else None
        vehicle = Vehicle(cfg, initial, on_config=safety.persist)
        if opts.scenario:
            vehicle.fly_scenario()
    taps = safety.taps + opts.taps
    ap = Autopilot(vehicle, list(opts.urls), sysid=opts.sysid, streams=opts.streams, taps=taps)
    return Running(vehicle, ap, live_loop(clock, vehicle, ap), safety, opts.bus)
