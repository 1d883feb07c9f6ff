"""Benchmark of the batch simulator: vehicle-steps per second at N = 1, 100, 1000, 10000, one process,
and at N = 1000 on both cores (2 processes x 500, what `vfc montecarlo --workers 2` does).

Run: python benchmarks/bench_batch.py [--config configs/consistent.toml] [--sizes 1,100,1000,10000]
     [--steps 3000] [--repeat 2] [--workers 2] [--mc-n 1000] [--mc-steps 0]
What is timed, one process: `simulate_batch` (1 kHz tick, RK4 plant, the full three-loop cascade, online
Table 3 metrics) over --steps ticks (a tenth of them for N >= 10000), minus the same call for 0 ticks
(setup: configs -> arrays), best of --repeat, with time.perf_counter. Each vehicle has its own mass
(uniform +-20 %), so the masks of every branch differ across the batch.
What is timed, --workers K processes (the figure the target is about, "on this 2-core machine"): the
--mc-n vehicles are split into K chunks and flown at once for --mc-steps ticks (0: the scenario's whole
flight, 10 s) by a pool of K forked processes, as `vfc montecarlo --workers K` does. Each worker times
its own `simulate_batch` call (setup included) on the system-wide monotonic clock; the figure is
vehicle-steps over the span from the earliest start to the latest end, so process start-up, sending the
configs and collecting the results are excluded there and reported on the next line: the same run
through `vfc.montecarlo.run` (a new pool, configs pickled to it, metrics back), timed whole. Best of
--repeat. The machine is shared: compare ratios measured in one run.
"""

from __future__ import annotations

import argparse
import multiprocessing as mp
import os
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

from vfc import config
from vfc.batch import simulate_batch

ROOT = Path(__file__).resolve().parents[1]


def _configs(path: str, n: int, controller: str = "nftsm") -> list:
    base = config.load(path)
    if controller != "nftsm":
        base = config.with_value(base, "CTL_CONTROLLER", controller)
    mass = base.vehicle.mass
    rng = np.random.default_rng(0)
    return [config.with_value(base, "VEH_MASS", float(m)) for m in mass * (1 + rng.uniform(-0.2, 0.2, n))]


def _timed(cfgs, steps: int, dt: float) -> float:
    t0 = time.perf_counter()
    simulate_batch(cfgs, steps * dt)
    return time.perf_counter() - t0


def _flight(args) -> tuple[float, float]:
    """One worker's chunk: its own simulate_batch call, (start, end) on the system-wide monotonic clock."""
    cfgs, duration = args
    t0 = time.perf_counter()
    simulate_batch(cfgs, duration)
    return t0, time.perf_counter()


def _both_cores(path: str, n: int, steps: int, k: int, repeat: int, controller: str) -> float:
    """N vehicles as k processes x n / k at once: in-worker span, then the whole montecarlo.run."""
    from vfc import montecarlo

    cfgs = _configs(path, n, controller)
    dt = cfgs[0].sim.dt
    duration = cfgs[0].sim.duration if steps <= 0 else steps * dt
    ticks = round(duration / dt) + 1
    size = -(-n // k)
    chunks = [cfgs[i : i + size] for i in range(0, n, size)]
    ctx = mp.get_context("fork")
    spans = []
    with ProcessPoolExecutor(len(chunks), mp_context=ctx) as ex:
        list(ex.map(_flight, [(c[:1], 10 * dt) for c in chunks]))  # every worker started and warm
        for _ in range(repeat):
            times = list(ex.map(_flight, [(c, duration) for c in chunks]))
            spans.append(max(e for _, e in times) - min(s for s, _ in times))
    span = min(spans)
    rate = n * ticks / span
    print(
        f"  N = {n:6d} as {len(chunks)} processes x {size}, {ticks} ticks ({duration:g} s flown): "
        f"{span:7.3f} s (timed in the workers, earliest start to latest end; start-up excluded): "
        f"{span / ticks * 1e6:7.1f} us/tick, {rate:12,.0f} vehicle-steps/s"
    )
    walls = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        montecarlo.run(cfgs, duration, chunk=size, workers=k)
        walls.append(time.perf_counter() - t0)
    wall = min(walls)
    print(
        f"  N = {n:6d} through vfc.montecarlo.run(workers={k}): {wall:7.3f} s wall incl. start-up "
        f"(pool, configs sent, metrics back; {wall - span:.3f} s more): {n * ticks / wall:12,.0f} "
        f"vehicle-steps/s"
    )
    return rate


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--config", default=str(ROOT / "configs" / "consistent.toml"))
    ap.add_argument("--sizes", default="1,100,1000,10000")
    ap.add_argument("--steps", type=int, default=3000, help="ticks timed per size (a tenth for N >= 10000)")
    ap.add_argument("--repeat", type=int, default=2)
    ap.add_argument("--workers", type=int, default=2, help="also fly --mc-n vehicles on this many processes")
    ap.add_argument("--mc-n", type=int, default=1000, help="vehicles flown by the --workers processes")
    ap.add_argument("--mc-steps", type=int, default=0, help="ticks the workers fly (0: whole flight)")
    ap.add_argument("--controller", default="nftsm", choices=("nftsm", "pid"))
    args = ap.parse_args()
    sizes = [int(s) for s in args.sizes.split(",")]
    print(
        f"bench_batch: {args.config}, controller {args.controller}, 1 kHz, RK4, three loops + metrics; "
        f"{os.cpu_count()} cores; best of {args.repeat}"
    )
    results = {}
    for n in sizes:
        cfgs = _configs(args.config, n, args.controller)
        dt = cfgs[0].sim.dt
        steps = max(20, args.steps // 10) if n >= 10000 else args.steps
        setup = min(_timed(cfgs, 0, dt) for _ in range(args.repeat))
        run = min(_timed(cfgs, steps, dt) for _ in range(args.repeat))
        per = max(run - setup, 1e-9)
        rate = n * (steps + 1) / per
        results[n] = rate
        print(
            f"  N = {n:6d}: {steps + 1:4d} ticks in {per:7.3f} s (setup {setup:.3f} s excluded): "
            f"{per / (steps + 1) * 1e6:9.1f} us/tick, {rate:12,.0f} vehicle-steps/s"
        )
    target = 1_000_000
    if 1000 in results:
        rate1 = results[1000]
        print(
            f"one process alone (for reference; the target is about the whole machine): N = 1000 at "
            f"{rate1:,.0f} vehicle-steps/s, {rate1 / target:.2f}x of {target:,}"
        )
    if args.workers > 1:
        rate = _both_cores(args.config, args.mc_n, args.mc_steps, args.workers, args.repeat, args.controller)
        if args.mc_n == 1000:
            verdict = "met" if rate >= target else "NOT met"
            print(
                f"target >= {target:,} vehicle-steps/s at N = 1000 on this {os.cpu_count()}-core machine "
                f"({args.workers} processes): {verdict} ({rate:,.0f})"
            )


if __name__ == "__main__":
    main()
