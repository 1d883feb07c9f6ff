"""Clocks: when may the tick of simulated time t run? One protocol, three pacings.

- `WallClock(speed, ahead_s, wake_s)`: deadline-paced; tick t runs at wall start + t / speed, or up to
  ahead_s of wall time before (`vfc run`: PACE_S, so ticks run in bursts of a few with one sleep a
  burst, not a thousand sleeps a second); a sleep ends wake_s before the deadline of the tick it waits
  for (`vfc run`: WAKE_S), so a wake-up that comes late by less than that (a loaded machine, many
  vehicles on few cores) still starts the tick on time. A late tick runs at once and the following
  ones catch up (never dropped), so simulated time does not drift from wall time for long.
- `FastClock`: never waits (`--speed max`).
- `LockstepClock`: never waits either, but the loop only advances when its owner asks it to
  (`Loop.run_for`), so a test decides exactly how much simulated time passes between its messages.
"""

from __future__ import annotations

import time
from typing import Protocol

RESYNC_S = 1.0  # more than this behind (a suspended process): re-anchor instead of racing to catch up
# `vfc run`'s pacing: simulated time may lead wall time by up to this; each wake-up then runs about this
# much (ten ticks, two or three link polls of vfc.runtime.live.POLL_S). A wake-up costs more than a tick
# here: per-tick sleeps took 5.3 % of a core, 4 ms bursts 3.0-3.5 %, 10 ms bursts 2.0 % (docs/performance.md).
PACE_S = 0.01
# A sleep ends this long before the deadline of the tick it waits for: the tick is late only when the
# process is woken more than WAKE_S + one tick after it asked (bursts of PACE_S - WAKE_S, about 7 ticks).
WAKE_S = 0.003


class Clock(Protocol):
    """Paces the loop; returns how late (wall seconds) tick t started, 0.0 when on time."""

    paced: bool  # True when the clock follows the wall clock

    def start(self, t_sim: float) -> None: ...

    def wait_until(self, t_sim: float) -> float: ...


class WallClock:
    """Real time at `speed` times wall speed (1.0: real time)."""

    paced = True

    def __init__(
        self,
        speed: float = 1.0,
        sleep=time.sleep,
        now=time.perf_counter,
        ahead_s: float = 0.0,
        wake_s: float = 0.0,
    ) -> None:
        if not speed > 0.0:
            raise ValueError(f"speed {speed}: must be positive")
        if not 0.0 <= wake_s <= ahead_s:
            raise ValueError(f"wake_s {wake_s}: must be in [0, ahead_s = {ahead_s}]")
        self.speed = speed
        self.ahead_s = ahead_s  # wall seconds a tick may start before its deadline
        self.wake_s = wake_s  # wall seconds before its deadline a sleep for a tick ends
        self._sleep = sleep
        self._now = now
        self._wall0 = 0.0
        self._sim0 = 0.0
        self.resyncs = 0

    def start(self, t_sim: float) -> None:
        self._wall0 = self._now()
        self._sim0 = t_sim

    def wait_until(self, t_sim: float) -> float:
        deadline = self._wall0 + (t_sim - self._sim0) / self.speed
        now = self._now()
        if now < deadline:
            if deadline - now > self.ahead_s:
                self._sleep(deadline - now - self.wake_s)
            return 0.0
        late = now - deadline
        if late > RESYNC_S:
            self.resyncs += 1
            self.start(t_sim)
        return late


class FastClock:
    """As fast as the machine goes."""

    paced = False

    def start(self, t_sim: float) -> None:
        pass

    def wait_until(self, t_sim: float) -> float:
        return 0.0


class LockstepClock(FastClock):
    """Advances only when told (`Loop.run_for` / `Loop.step`), then as fast as the machine goes."""


def make_clock(speed: str | float) -> Clock:
    """`--speed`: a number (1 = real time), 'max' or 'lockstep'."""
    if speed == "max":
        return FastClock()
    if speed == "lockstep":
        return LockstepClock()
    return WallClock(float(speed), ahead_s=PACE_S, wake_s=WAKE_S)
