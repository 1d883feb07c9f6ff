"""Benchmark of the offline simulator: real-time factor and per-step cost of plant and controller.

Run: python benchmarks/bench_sim.py [--config configs/consistent.toml] [--duration 10] [--repeat 3]
Measures, in one process and one run: (1) the full `simulate()` loop at the config's tick (1 kHz),
(2) the same loop plus writing telemetry.csv (what `vfc sim --no-plots` does), (3) plant.step alone and
(4) Cascade.update alone, each timed with time.perf_counter over many ticks of a real flight state.
Reports the best of --repeat runs (the least disturbed by other load) and the ratios between them.
"""

from __future__ import annotations

import argparse
import platform
import sys
import tempfile
from pathlib import Path

from _timing import best_s  # benchmarks/_timing.py (this folder is on sys.path)

from vfc import config
from vfc.control.cascade import Cascade, Gains
from vfc.plant.dynamics import Plant, PlantParams
from vfc.scenario import Scenario
from vfc.sim import simulate

ROOT = Path(__file__).resolve().parents[1]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--config", default=str(ROOT / "configs" / "consistent.toml"))
    ap.add_argument("--duration", type=float, default=10.0)
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    cfg = config.load(args.config)
    dt = cfg.sim.dt
    steps = round(args.duration / dt)

    sim_wall = best_s(lambda: simulate(cfg, args.duration), args.repeat)
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "telemetry.csv"
        csv_wall = best_s(lambda: simulate(cfg, args.duration).write_csv(out), args.repeat)

    scn = Scenario.from_config(cfg)
    plant = Plant(PlantParams.from_config(cfg), scn.initial)
    ctrl = Cascade(Gains.from_config(cfg), plant.x)
    for _ in range(1500):  # a state in flight, off the ground, loops busy
        plant.step(ctrl.update(plant.x, scn.setpoint, dt), dt)
    x, sp, tau = plant.x, scn.setpoint, ctrl.tau_cmd
    n = 5000

    def run_plant() -> None:
        for _ in range(n):
            plant.x = x
            plant.step(tau, dt)

    def run_ctrl() -> None:
        for _ in range(n):
            ctrl.update(x, sp, dt)

    plant_us = best_s(run_plant, args.repeat) / n * 1e6
    ctrl_us = best_s(run_ctrl, args.repeat) / n * 1e6
    step_us = sim_wall / (steps + 1) * 1e6
    print(f"config {args.config}, dt {dt * 1e3:g} ms, {args.duration:g} s simulated, best of {args.repeat}")
    print(f"interpreter {sys.executable} (Python {platform.python_version()})")
    print(
        f"full sim loop        : {sim_wall:.3f} s wall, real-time factor {args.duration / sim_wall:.1f}, "
        f"{step_us:.1f} us per tick"
    )
    print(f"sim + telemetry.csv  : {csv_wall:.3f} s wall, real-time factor {args.duration / csv_wall:.1f}")
    print(f"plant.step (RK4)     : {plant_us:.1f} us per step ({plant_us / step_us:.0%} of a tick)")
    print(f"Cascade.update       : {ctrl_us:.1f} us per step ({ctrl_us / step_us:.0%} of a tick)")
    print(
        f"target: real-time factor >= 40 (<= 25 us per tick): "
        f"{'met' if args.duration / sim_wall >= 40 else 'NOT met'}"
    )


if __name__ == "__main__":
    main()
