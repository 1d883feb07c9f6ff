"""The benchmarks' one timing rule: the best of several runs (the least disturbed by other load)."""

from __future__ import annotations

import time
from collections.abc import Callable


def best_s(fn: Callable[[], object], repeat: int) -> float:
    """Wall seconds of one call of fn, the best of `repeat` calls (time.perf_counter)."""
    best = float("inf")
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def best_us(fn: Callable[[], object], n: int, repeat: int) -> float:
    """Microseconds per call of fn, called n times in a row, the best of `repeat` such runs."""

    def loop() -> None:
        for _ in range(n):
            fn()

    return best_s(loop, repeat) / n * 1e6
