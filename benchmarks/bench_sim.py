"""Benchmark of the offline simulator on the compiled flight core.

Run: python benchmarks/bench_sim.py [--config configs/consistent.toml] [--duration 10] [--repeat 3]
Measures, in one process and one run, best of --repeat (time.perf_counter):
(1) the compiled flight loop alone (vfc.core.entry.fly over --duration s, arrays prepared): real-time
    factor and cost per tick (plant RK4 + the three-loop cascade + the telemetry row);
(2) the whole `simulate()` call in-process (setup, the loop, the rows as Python tuples);
(3) a pure-Python reference: one RK4 step of a bare rigid body (12 states: position, velocity, ZYX Euler
    angles, body rates; thrust and torques held), floats only, the same integrator the plant uses,
    so the compiled tick's cost compares across machines and interpreters (ratio printed);
(4) the live drivers' calls: Plant.step and Cascade.update from Python (one compiled call each), and
    the live vehicle's one call a flying tick, vfc.core.live.LiveCore.fly (setting plant.x included);
(5) the whole `vfc sim --no-plots` command from outside (a new process each time), telemetry.csv
    included: the marginal cost, (time of a 22 s run - time of a 2 s run) / 20 s, as a real-time factor.
The reference RK4 step is benchmarks/_timing.py's (every benchmark's reference).
The machine may be shared: compare the ratios of one run.
"""

from __future__ import annotations

import argparse
import math
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from _timing import best_s, reference_rk4_step  # benchmarks/_timing.py (this folder is on sys.path)

from vfc import config
from vfc.control.cascade import Cascade, Gains
from vfc.core.entry import ARGS, FLY_ROWS, flight_arrays, fly, warm
from vfc.core.live import LiveCore
from vfc.plant.dynamics import Plant, PlantParams
from vfc.scenario import Scenario
from vfc.sim import load_vehicle, simulate

ROOT = Path(__file__).resolve().parents[1]


def _vfc_sim_s(cfg_path: str, duration: float, repeat: int) -> float:
    """Wall seconds of the whole `vfc sim --no-plots` command (a new process), best of repeat."""
    best = math.inf
    with tempfile.TemporaryDirectory() as tmp:
        cmd = [
            sys.executable,
            "-m",
            "vfc.cli",
            "sim",
            "--config",
            cfg_path,
            "--out",
            tmp,
            "--no-plots",
            "--duration",
            str(duration),
        ]
        for _ in range(repeat):
            t0 = time.perf_counter()
            subprocess.run(cmd, check=True, capture_output=True, env=os.environ.copy())
            best = min(best, time.perf_counter() - t0)
    return best


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--config", default=str(ROOT / "configs" / "consistent.toml"))
    ap.add_argument("--duration", type=float, default=10.0)
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    cfg = config.load(args.config)
    dt = cfg.sim.dt
    steps = round(args.duration / dt)
    warm()

    def loop() -> None:
        a = flight_arrays(1, steps + 1)
        load_vehicle(a, 0, cfg)
        t0 = time.perf_counter()
        fly(0, steps + 1, 0, steps, dt, FLY_ROWS, *(a[k] for k in ARGS))
        times.append(time.perf_counter() - t0)

    times: list[float] = []
    for _ in range(args.repeat):
        loop()
    loop_s = min(times)
    sim_s = best_s(lambda: simulate(cfg, args.duration), args.repeat)

    state = [0.0, 0.0, 1.0, 0.1, 0.0, 0.0, 0.05, -0.03, 0.2, 0.1, 0.2, 0.0]
    u = (9.9, 0.5, -0.3, 0.1)
    n_ref = 20000
    ref_us = (
        best_s(lambda: [reference_rk4_step(state, u, dt) for _ in range(n_ref)], args.repeat) / n_ref * 1e6
    )

    scn = Scenario.from_config(cfg)
    plant = Plant(PlantParams.from_config(cfg), scn.initial)
    ctrl = Cascade(Gains.from_config(cfg), plant.x)
    for _ in range(1500):  # a state in flight, off the ground, loops busy
        plant.step(ctrl.update(plant.x, scn.setpoint, dt), dt)
    x, sp, tau = plant.x, scn.setpoint, ctrl.tau_cmd
    n = 20000

    def run_plant() -> None:
        for _ in range(n):
            plant.x = x
            plant.step(tau, dt)

    plant_us = best_s(run_plant, args.repeat) / n * 1e6
    ctrl_us = best_s(lambda: [ctrl.update(x, sp, dt) for _ in range(n)], args.repeat) / n * 1e6
    core = LiveCore()

    def run_live() -> None:
        for _ in range(n):
            plant.x = x
            core.fly(plant, ctrl, sp, None, 0, dt)

    live_us = best_s(run_live, args.repeat) / n * 1e6

    short, long_ = 2.0, 22.0
    t_short = _vfc_sim_s(args.config, short, args.repeat)
    t_long = _vfc_sim_s(args.config, long_, args.repeat)
    marginal = (t_long - t_short) / (long_ - short)

    tick_us = loop_s / (steps + 1) * 1e6
    print(f"interpreter {sys.executable} (Python {platform.python_version()})")
    print(
        f"machine {platform.machine()} {platform.processor() or ''}, {os.cpu_count()} cpus; "
        f"load average {os.getloadavg()[0]:.2f} (shared machine: compare ratios)"
    )
    print(f"config {args.config}, dt {dt * 1e3:g} ms, {args.duration:g} s simulated, best of {args.repeat}")
    print(
        f"compiled flight loop : {loop_s * 1e3:.1f} ms, real-time factor {args.duration / loop_s:.0f}, "
        f"{tick_us:.2f} us per tick"
    )
    print(f"simulate() in-process: {sim_s * 1e3:.1f} ms, real-time factor {args.duration / sim_s:.0f}")
    print(
        f"pure-Python reference: {ref_us:.1f} us per RK4 step of a bare rigid body "
        f"({ref_us / tick_us:.1f}x the compiled tick)"
    )
    print(
        f"live drivers         : Plant.step {plant_us:.2f} us, Cascade.update {ctrl_us:.2f} us per call; "
        f"the vehicle's one call a flying tick (LiveCore.fly: both and the NaN gate) {live_us:.2f} us"
    )
    print(
        f"vfc sim --no-plots   : {t_short:.2f} s for {short:g} s, {t_long:.2f} s for {long_:g} s: marginal "
        f"{marginal * 1e3:.1f} ms per simulated s, real-time factor {1 / marginal:.0f}"
    )
    print(
        f"targets: loop >= 500x real time: {'met' if args.duration / loop_s >= 500 else 'NOT met'}; "
        f"tick >= 10x cheaper than the reference: {'met' if ref_us / tick_us >= 10 else 'NOT met'}; "
        f"vfc sim marginal >= 100x: {'met' if 1 / marginal >= 100 else 'NOT met'}"
    )


if __name__ == "__main__":
    main()
