"""The fixed-rate loop: one base tick of the vehicle, and tasks on integer dividers of it.

A task with divider n and phase p runs after the vehicle tick whenever k % n == p (k: ticks done), so
rates are exact in simulated time at any pacing. The loop allocates nothing per tick.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Callable
from dataclasses import dataclass

from vfc.runtime.clock import Clock, WallClock
from vfc.runtime.stats import LoopStats

log = logging.getLogger("vfc.runtime")


@dataclass(frozen=True, slots=True)
class Task:
    """A callable run every `divider` base ticks (with `phase` to spread tasks over ticks)."""

    name: str
    divider: int
    fn: Callable[[int], None]  # called with k, the number of ticks done (state time k * dt)
    phase: int = 0


def _check(t: Task) -> None:
    if t.divider < 1 or not 0 <= t.phase < t.divider:
        raise ValueError(f"task {t.name}: divider {t.divider}, phase {t.phase}")


class Loop:
    """Runs `tick()` at the base rate under a Clock, plus the tasks; stops on `stop()` or a tick budget."""

    def __init__(
        self,
        clock: Clock,
        dt: float,
        tick: Callable[[], None],
        tasks: list[Task] | tuple[Task, ...] = (),
        log_every_s: float = 10.0,
    ) -> None:
        for t in tasks:
            _check(t)
        self.clock = clock
        self.dt = dt
        self._tick = tick
        self._tasks = tuple(tasks)
        self.k = 0
        self.stats = LoopStats()
        self._running = False
        self._in_run = False  # inside run(): the task tuple is in use
        self._log_every_s = log_every_s
        self._started = False

    def add_tasks(self, tasks: list[Task] | tuple[Task, ...]) -> None:
        """Add tasks (a backend attaching itself) before or between runs, never during one."""
        if self._in_run:
            raise RuntimeError("tasks cannot be added while the loop runs")
        for t in tasks:
            _check(t)
        self._tasks = (*self._tasks, *tasks)

    def stop(self) -> None:
        """Ask the loop to return after the current tick (safe from a signal handler)."""
        self._running = False

    def run_for(self, sim_s: float) -> None:
        """Advance sim_s seconds of simulated time (rounded to whole ticks), paced by the clock."""
        self.run(max(0, round(sim_s / self.dt)))

    def run(self, n_ticks: int | None = None) -> None:
        """Run n_ticks (None: until stop())."""
        clock, dt, tick, tasks, st = self.clock, self.dt, self._tick, self._tasks, self.stats
        end = None if n_ticks is None else self.k + n_ticks
        if not self._started:
            clock.start(self.k * dt)
            self._started = True
        elif getattr(clock, "paced", False):
            clock.start(self.k * dt)  # resumed: do not count the pause as lateness
        late_limit = dt / getattr(clock, "speed", 1.0)
        wait = clock.wait_until
        perf = time.perf_counter
        wall0 = perf()
        next_log = wall0 + self._log_every_s
        k = self.k
        self._running = True
        self._in_run = True
        late_n, worst = 0, st.worst_late_s
        try:
            while self._running and (end is None or k < end):
                late = wait(k * dt)
                if late > late_limit:
                    late_n += 1
                    if late > worst:
                        worst = late
                tick()
                k += 1
                self.k = k
                for t in tasks:
                    if k % t.divider == t.phase:
                        t.fn(k)
                if not k & 1023 and perf() > next_log:
                    next_log += self._log_every_s
                    self._fold(k, wall0, late_n, worst)
                    wall0, late_n = perf(), 0
                    log.info("loop: %s", st.line())
        finally:
            self._in_run = False
            self._fold(k, wall0, late_n, worst)

    def _fold(self, k: int, wall0: float, late_n: int, worst: float) -> None:
        st = self.stats
        st.sim_s += (k - st.ticks) * self.dt
        st.ticks = k
        st.wall_s += time.perf_counter() - wall0
        st.late_ticks += late_n
        st.worst_late_s = max(st.worst_late_s, worst)
        if isinstance(self.clock, WallClock):
            st.resyncs = self.clock.resyncs
