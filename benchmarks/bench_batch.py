"""Benchmark of the batch on the compiled flight core: vehicle-steps per second in-process (numba prange
over both cores, and one core) and the whole `vfc montecarlo` command timed from outside.

Run: python benchmarks/bench_batch.py [--config configs/consistent.toml] [--sizes 1,100,1000]
     [--steps 3000] [--repeat 2] [--mc-n 1000,10000] [--mc-duration 10]
In-process: `simulate_batch` (1 kHz tick, RK4 plant, the three-loop cascade, online Table 3 metrics)
over --steps ticks minus the same call for 0 ticks (setup: configs -> arrays), best of --repeat, with
numba's threads at the machine's cores and at 1. Each vehicle has its own mass (uniform +-20 %).
From outside: `vfc montecarlo --n N --duration D --no-plots` as a new process (start-up, sampling,
compiled-cache load, flight, metrics, runs.csv and summary.json included), vehicle-steps = N x (D / dt
+ 1) over its wall time; both cores, then NUMBA_NUM_THREADS=1. A pure-Python reference RK4 step
(_timing.reference_rk4_step) is timed in the same run. The machine may be shared: compare ratios.
"""

from __future__ import annotations

import argparse
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from _timing import best_s, reference_rk4_step

from vfc import config
from vfc.batch import simulate_batch

ROOT = Path(__file__).resolve().parents[1]
TARGET = 3_000_000  # vehicle-steps/s of the whole `vfc montecarlo --n 1000 --duration 10`, both cores


def _configs(path: str, n: int) -> list:
    base = config.load(path)
    mass = base.vehicle.mass
    rng = np.random.default_rng(0)
    return [config.with_value(base, "VEH_MASS", float(m)) for m in mass * (1 + rng.uniform(-0.2, 0.2, n))]


def _timed(cfgs, steps: int, dt: float) -> float:
    t0 = time.perf_counter()
    simulate_batch(cfgs, steps * dt)
    return time.perf_counter() - t0


def _montecarlo_s(path: str, n: int, duration: float, repeat: int, threads: int | None) -> float:
    env = os.environ.copy()
    if threads is not None:
        env["NUMBA_NUM_THREADS"] = str(threads)
    best = float("inf")
    with tempfile.TemporaryDirectory() as tmp:
        cmd = [
            sys.executable,
            "-m",
            "vfc.cli",
            "montecarlo",
            "--config",
            path,
            "--n",
            str(n),
            "--duration",
            str(duration),
            "--out",
            tmp,
            "--no-plots",
            "--vary",
            "VEH_MASS=rel:uniform:-0.2,0.2",
        ]
        for _ in range(repeat):
            t0 = time.perf_counter()
            subprocess.run(cmd, check=True, capture_output=True, env=env)
            best = min(best, time.perf_counter() - t0)
    return best


def main() -> None:
    import numba

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--config", default=str(ROOT / "configs" / "consistent.toml"))
    ap.add_argument("--sizes", default="1,100,1000")
    ap.add_argument("--steps", type=int, default=3000, help="ticks timed per size in-process")
    ap.add_argument("--repeat", type=int, default=2)
    ap.add_argument("--mc-n", default="1000,10000", help="vehicles of the timed vfc montecarlo commands")
    ap.add_argument("--mc-duration", type=float, default=10.0, help="s flown by each vfc montecarlo command")
    args = ap.parse_args()
    cores = numba.config.NUMBA_NUM_THREADS
    print(
        f"interpreter {sys.executable} (Python {platform.python_version()}); numba {numba.__version__}, "
        f"{cores} threads; {os.cpu_count()} cpus, load average {os.getloadavg()[0]:.2f} (shared machine)"
    )
    state = [0.0, 0.0, 1.0, 0.1, 0.0, 0.0, 0.05, -0.03, 0.2, 0.1, 0.2, 0.0]
    ref_us = (
        best_s(
            lambda: [reference_rk4_step(state, (9.9, 0.5, -0.3, 0.1), 0.001) for _ in range(20000)],
            args.repeat,
        )
        / 20000
        * 1e6
    )
    print(
        f"pure-Python reference: {ref_us:.2f} us per RK4 step of a bare rigid body "
        f"({1e6 / ref_us:,.0f} steps/s on one core)"
    )
    simulate_batch(_configs(args.config, 2), 0.01)  # compiled core loaded
    for threads in sorted({cores, 1}, reverse=True):
        numba.set_num_threads(threads)
        for n in (int(s) for s in args.sizes.split(",")):
            cfgs = _configs(args.config, n)
            dt = cfgs[0].sim.dt
            setup = min(_timed(cfgs, 0, dt) for _ in range(args.repeat))
            run = min(_timed(cfgs, args.steps, dt) for _ in range(args.repeat))
            per = max(run - setup, 1e-9)
            rate = n * (args.steps + 1) / per
            print(
                f"  in-process, {threads} thread(s), N = {n:6d}: {args.steps + 1} ticks in {per:7.3f} s "
                f"(setup {setup:.3f} s excluded): {rate:12,.0f} vehicle-steps/s"
            )
    dt = config.load(args.config).sim.dt
    ticks = round(args.mc_duration / dt) + 1
    for n in (int(s) for s in args.mc_n.split(",")):
        for threads in (None, 1):
            repeat = args.repeat if n <= 1000 else 1
            wall = _montecarlo_s(args.config, n, args.mc_duration, repeat, threads)
            rate = n * ticks / wall
            label = f"{cores} threads" if threads is None else "1 thread"
            print(
                f"  vfc montecarlo --n {n} --duration {args.mc_duration:g}, {label}: {wall:7.2f} s wall, "
                f"{rate:12,.0f} vehicle-steps/s ({1e6 / rate:.3f} us a vehicle-step: compare "
                "bench_floor.py's libm floor on all cores)"
            )
            if n == 1000 and threads is None:
                verdict = "met" if rate >= TARGET else "NOT met"
                print(f"  target >= {TARGET:,} vehicle-steps/s (whole command, both cores): {verdict}")


if __name__ == "__main__":
    main()
