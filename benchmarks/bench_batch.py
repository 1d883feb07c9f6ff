"""Benchmark of the batch simulator: vehicle-steps per second at N = 1, 100, 1000, 10000.

Run: python benchmarks/bench_batch.py [--config configs/consistent.toml] [--sizes 1,100,1000,10000]
     [--steps 300] [--repeat 3] [--workers 2]
What is timed: `simulate_batch` (1 kHz tick, RK4 plant, the full three-loop cascade, online Table 3
metrics) over --steps ticks, minus the same call for 0 ticks (setup: configs -> arrays), best of
--repeat, with time.perf_counter, in one process. Each vehicle has its own mass (uniform +-20 %), so
the masks of every branch differ across the batch. With --workers K the batch is also split into K
chunks flown by K processes at once (what `vfc montecarlo --workers K` does); that line includes the
process start-up cost. The machine is shared: compare ratios measured in one run.
"""

from __future__ import annotations

import argparse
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


def _chunk(args) -> float:
    path, n, steps, controller = args
    cfgs = _configs(path, n, controller)
    return _timed(cfgs, steps, cfgs[0].sim.dt)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--config", default=str(ROOT / "configs" / "consistent.toml"))
    ap.add_argument("--sizes", default="1,100,1000,10000")
    ap.add_argument("--steps", type=int, default=300, help="ticks timed per size (fewer for N >= 10000)")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--workers", type=int, default=2, help="also time N split over this many processes")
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
    if args.workers > 1:
        for n in [s for s in sizes if s >= 1000]:
            steps = max(20, args.steps // 10) if n >= 10000 else args.steps
            k = args.workers
            chunk = n // k
            with ProcessPoolExecutor(k) as ex:
                list(ex.map(_chunk, [(args.config, 1, 1, args.controller)] * k))  # warm the workers
                t0 = time.perf_counter()
                list(ex.map(_chunk, [(args.config, chunk, steps, args.controller)] * k))
                wall = time.perf_counter() - t0
            rate = chunk * k * (steps + 1) / wall
            print(
                f"  N = {n:6d} as {k} processes x {chunk}: {wall:7.3f} s wall (setup included): "
                f"{rate:12,.0f} vehicle-steps/s"
            )
    target = 1_000_000
    if 1000 in results:
        verdict = "met" if results[1000] >= target else "NOT met"
        print(
            f"target >= {target:,} vehicle-steps/s at N = 1000 in one process: {verdict} "
            f"({results[1000]:,.0f})"
        )


if __name__ == "__main__":
    main()
