"""Clocks, the fixed-rate loop with its dividers, and its statistics."""

from __future__ import annotations

import pytest

from vfc.runtime.clock import FastClock, WallClock
from vfc.runtime.loop import Loop, Task


class FakeTime:
    def __init__(self) -> None:
        self.now = 0.0
        self.slept = 0.0

    def sleep(self, s: float) -> None:
        self.slept += s
        self.now += s


def test_wall_clock_paces_by_deadline_and_catches_up_after_a_late_tick():
    ft = FakeTime()
    c = WallClock(2.0, sleep=ft.sleep, now=lambda: ft.now)
    c.start(0.0)
    assert c.wait_until(0.0) == 0.0
    assert c.wait_until(1.0) == 0.0 and ft.now == pytest.approx(0.5)  # speed 2: 1 s sim in 0.5 s
    ft.now += 0.3  # a slow tick
    assert c.wait_until(1.2) == pytest.approx(0.2)  # late: runs at once
    assert c.wait_until(1.4) == pytest.approx(0.1)  # still catching up, not dropped
    assert c.wait_until(2.0) == 0.0 and ft.now == pytest.approx(1.0)  # back on the deadline grid


def test_tasks_run_on_their_dividers_and_phases():
    seen: dict[str, list[int]] = {"a": [], "b": []}
    ticks = []
    loop = Loop(
        FastClock(),
        0.001,
        lambda: ticks.append(1),
        [Task("a", 4, seen["a"].append), Task("b", 10, seen["b"].append, phase=3)],
    )
    loop.run(40)
    assert len(ticks) == 40
    assert seen["a"] == [4, 8, 12, 16, 20, 24, 28, 32, 36, 40]
    assert seen["b"] == [3, 13, 23, 33]
    loop.run_for(0.01)
    assert loop.k == 50 and loop.stats.ticks == 50 and loop.stats.sim_s == pytest.approx(0.05)
    with pytest.raises(ValueError):
        Loop(FastClock(), 0.001, lambda: None, [Task("bad", 0, print)])


def test_wall_clock_loop_paces_ticks_and_counts_exactly_the_late_ones():
    """A paced loop on an injected clock: each tick takes 0.2 ms, tick 50 takes 3.5 ms. Ticks 51 and 52
    start more than one period (1 ms) late, 53 is 0.9 ms late (not counted), and the loop is back on its
    deadline grid by tick 55. (The real-time factor on a real clock: benchmarks/bench_run.py.)"""
    ft = FakeTime()
    clock = WallClock(1.0, sleep=ft.sleep, now=lambda: ft.now)
    ticks = []

    def tick() -> None:
        ft.now += 0.0035 if len(ticks) == 50 else 0.0002
        ticks.append(ft.now)

    loop = Loop(clock, 0.001, tick)
    loop.run(200)
    st = loop.stats
    assert st.ticks == 200 and st.sim_s == pytest.approx(0.2)
    assert st.late_ticks == 2
    assert st.worst_late_s == pytest.approx(0.0025)
    assert ticks[55] == pytest.approx(0.0552) and ft.now == pytest.approx(0.1992)  # deadline k ms, + 0.2
    assert "2 late, worst lateness 2.50 ms" in st.line()


def test_wall_clock_with_a_lead_sleeps_once_a_burst_and_never_lets_sim_time_lead_by_more():
    """vfc run's pacing (PACE_S): ticks of 0.1 ms at 1 kHz run in bursts, sleeping about once every
    4 ms instead of every tick, simulated time never more than 4 ms ahead of wall time, none late."""
    ft = FakeTime()
    sleeps = []

    def sleep(s: float) -> None:
        sleeps.append(s)
        ft.sleep(s)

    clock = WallClock(1.0, sleep=sleep, now=lambda: ft.now, ahead_s=0.004)
    lead = []

    def tick() -> None:
        lead.append(loop.k * 0.001 - ft.now)  # simulated time of this tick minus wall time
        ft.now += 0.0001

    loop = Loop(clock, 0.001, tick)
    loop.run(1000)
    assert loop.stats.late_ticks == 0 and max(lead) <= 0.004 + 1e-12
    assert 180 <= len(sleeps) <= 260  # about one a burst of 4-5 ticks (per-tick pacing: 1000)
    assert ft.now == pytest.approx(0.9951, abs=0.005)  # 1000 ticks take the wall's second, no less


@pytest.mark.parametrize("wake_s, late", [(0.0, True), (0.003, False)])
def test_a_sleep_that_ends_early_absorbs_late_wake_ups(wake_s, late):
    """vfc run's clock (PACE_S 10 ms, WAKE_S 3 ms): every wake-up comes 2.5 ms after the time asked (a
    loaded machine). Waking at the deadline, the first tick of each burst starts 2.5 ms late; waking
    3 ms before it, none is late and simulated time still leads wall time by at most PACE_S."""
    ft = FakeTime()
    clock = WallClock(1.0, sleep=lambda s: ft.sleep(s + 0.0025), now=lambda: ft.now, ahead_s=0.01,
                      wake_s=wake_s)  # fmt: skip
    lead = []

    def tick() -> None:
        lead.append(loop.k * 0.001 - ft.now)
        ft.now += 0.0001

    loop = Loop(clock, 0.001, tick)
    loop.run(2000)
    assert (loop.stats.late_ticks > 100) == late and (loop.stats.late_ticks == 0) != late
    assert max(lead) <= 0.01 + 1e-12


def test_stop_ends_the_loop():
    holder = {}
    loop = Loop(FastClock(), 0.001, lambda: None, [Task("stop", 25, lambda k: holder["loop"].stop())])
    holder["loop"] = loop
    loop.run()
    assert loop.k == 25
