"""How fast can one 1 kHz tick be in this interpreter? The arithmetic floor of the plant and the cascade.

Run: python benchmarks/bench_floor.py [--config configs/consistent.toml] [--repeat 5]
What it does, in one process:
1. counts the bytecode instructions one tick of `Plant.step` and of `Cascade.update` executes (a trace
   with opcode events over a tick in flight), and among them the float arithmetic (BINARY_OP) and the
   calls of math functions (sin, cos, sqrt, pow by `**`...);
2. builds straight-line functions with exactly those numbers of float operations on local variables
   (no calls, attributes, tuples or branches: the least any Python implementation of the same
   arithmetic can execute) and times them, with the real `Plant.step` and `Cascade.update`;
3. prints the real-time factor each bound allows: the floor is what a fully fused, generated tick could
   reach at best; the target of issue 2 (40) needs 25 us a tick.
"""

from __future__ import annotations

import argparse
import dis
import platform
import sys
from pathlib import Path

from _timing import best_us  # benchmarks/_timing.py (this folder is on sys.path)

from vfc import config
from vfc.control.cascade import Cascade, Gains
from vfc.plant.dynamics import Plant, PlantParams
from vfc.scenario import Scenario

ROOT = Path(__file__).resolve().parents[1]


def count(fn) -> dict[str, int]:
    """Executed instructions of one call of fn, by kind."""
    seen = {"instructions": 0, "float_ops": 0, "calls": 0, "pow": 0}
    code_ops = dis.opmap

    def trace(frame, event, arg):
        frame.f_trace_opcodes = True
        if event == "opcode":
            op = frame.f_code.co_code[frame.f_lasti]
            seen["instructions"] += 1
            if op == code_ops["BINARY_OP"]:
                seen["float_ops"] += 1
                if frame.f_code.co_code[frame.f_lasti + 1] == 8:  # NB_POWER
                    seen["pow"] += 1
            elif op == code_ops["CALL"]:
                seen["calls"] += 1
        return trace

    sys.settrace(trace)
    try:
        fn()
    finally:
        sys.settrace(None)
    return seen


def straight_line(n_ops: int, n_pow: int):
    """A function doing n_ops float operations on locals, n_pow of them x ** p, in straight-line code.

    Each operation is one instruction of arithmetic on two fast locals, its result stored in a new local
    (values stay near 1: no overflow, no subnormals).
    """
    lines = ["def f(v, a, b, p):"]
    prev = "v"
    for i in range(n_ops):
        if i < n_pow:
            expr = f"{prev} ** p"
        else:
            expr = (f"{prev} + a", f"{prev} * a", f"{prev} - b")[i % 3]
        lines.append(f"    v{i} = {expr}")
        prev = f"v{i}"
    lines.append(f"    return {prev}")
    ns: dict = {}
    exec("\n".join(lines), ns)  # the benchmark's own generated code, nothing from outside
    return ns["f"]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--config", default=str(ROOT / "configs" / "consistent.toml"))
    ap.add_argument("--repeat", type=int, default=5)
    args = ap.parse_args()
    cfg = config.load(args.config)
    dt = cfg.sim.dt
    scn = Scenario.from_config(cfg)
    plant = Plant(PlantParams.from_config(cfg), scn.initial)
    ctrl = Cascade(Gains.from_config(cfg), plant.x)
    for _ in range(1500):  # in flight, off the ground
        plant.step(ctrl.update(plant.x, scn.setpoint, dt), dt)
    x, sp, tau = plant.x, scn.setpoint, ctrl.tau_cmd

    def plant_tick() -> None:
        plant.x = x
        plant.step(tau, dt)

    def ctrl_tick() -> None:
        ctrl.update(x, sp, dt)

    n = 5000
    print(f"interpreter {sys.executable} (Python {platform.python_version()}); best of {args.repeat}")
    total_real = total_floor = 0.0
    for name, fn in (("Plant.step (RK4)", plant_tick), ("Cascade.update", ctrl_tick)):
        c = count(fn)
        line = straight_line(c["float_ops"], c["pow"])
        real = best_us(fn, n, args.repeat)
        floor = best_us(lambda f=line: f(0.3, 0.9, 0.45, 0.75), n, args.repeat)
        total_real += real
        total_floor += floor
        print(
            f"{name:18s}: {real:5.1f} us a tick; executes {c['instructions']} instructions, "
            f"{c['float_ops']} float operations ({c['pow']} powers), {c['calls']} calls; "
            f"the same float operations in straight-line code: {floor:5.1f} us ({floor / real:.0%})"
        )
    print(
        f"plant + cascade: {total_real:.1f} us a tick as written (real-time factor at most "
        f"{1e3 / total_real:.0f}); arithmetic floor {total_floor:.1f} us (real-time factor at most "
        f"{1e3 / total_floor:.0f}, before any math call, state update or the sim loop itself)"
    )
    print("target of issue 2: real-time factor >= 40, i.e. <= 25 us a tick for everything")


if __name__ == "__main__":
    main()
