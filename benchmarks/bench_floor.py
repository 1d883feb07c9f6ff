"""How fast can one 1 kHz tick of the compiled flight core be? Its own floor: the libm calls and the
arithmetic it executes, alone, as straight-line compiled code.

Run: python benchmarks/bench_floor.py [--config configs/consistent.toml] [--repeat 5]
What it does:
1. in a child interpreter with VFC_JIT=0 (the same source, run as Python), one tick in flight of the
   plant step (vfc.plant.dynamics.plant_step) and of the controller (vfc.core.entry.control_tick) is
   traced: the binary operations it executes (BINARY_OP: the float arithmetic, plus the index
   arithmetic of the packed vectors, so an upper bound of the float operations), among them the powers
   (x ** p), and the libm calls by name (math.sin, cos, sqrt, asin, atan2, exp: counted by wrapping the
   `math` module's functions in that child);
2. builds straight-line functions with exactly those libm calls (and, the second, those operations too)
   as one dependent chain, compiles them with numba (no fastmath, as the core) and times them in a
   compiled loop;
3. times the real compiled tick: the flight loop over a 10 s flight (vfc.core.entry.fly), per tick,
   which also writes the telemetry row and runs the scenario's bookkeeping;
and prints the tick against both floors; then the libm floor on every core at once (one chain a
core, numba prange: what a batch of vehicles could reach at best, against which
benchmarks/bench_batch.py's vehicle-steps/s compare). The machine may be shared: compare the ratios
of one run.
"""

from __future__ import annotations

import argparse
import dis
import json
import os
import platform
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
LIBM = ("sin", "cos", "sqrt", "asin", "atan2", "exp")


def count(fn) -> dict[str, int]:
    """Executed binary operations and powers of one call of fn (a sys.settrace opcode trace)."""
    seen = {"instructions": 0, "binary_ops": 0, "pow": 0}
    op_binary = dis.opmap["BINARY_OP"]

    def trace(frame, event, arg):
        frame.f_trace_opcodes = True
        if event == "opcode":
            code = frame.f_code.co_code
            seen["instructions"] += 1
            if code[frame.f_lasti] == op_binary:
                seen["binary_ops"] += 1
                if code[frame.f_lasti + 1] in (8, 21):  # NB_POWER, NB_INPLACE_POWER
                    seen["pow"] += 1
        return trace

    sys.settrace(trace)
    try:
        fn()
    finally:
        sys.settrace(None)
    return seen


def child_counts(cfg_path: str) -> dict:
    """(VFC_JIT=0) the counts of one tick in flight, plant step and controller."""
    import math

    from vfc import config
    from vfc.core.entry import ARGS, FLY_ROWS, control_tick, flight_arrays, fly
    from vfc.plant.dynamics import plant_step
    from vfc.sim import load_vehicle

    cfg = config.load(cfg_path)
    dt = cfg.sim.dt
    a = flight_arrays(1, 1600)
    load_vehicle(a, 0, cfg)
    fly(0, 1500, 0, 10**9, dt, FLY_ROWS, *(a[k] for k in ARGS))  # in flight, off the ground
    x, c, g, sp, ta, k = a["xs"][0], a["cs"][0], a["gs"][0], a["sps"][0, 0], a["tas"][0], a["calm"][0]
    calls = dict.fromkeys(LIBM, 0)
    for name in LIBM:
        real = getattr(math, name)

        def counted(*v, _f=real, _n=name):
            calls[_n] += 1
            return _f(*v)

        setattr(math, name, counted)
    out = {}
    for what, fn in (
        ("plant", lambda: plant_step(x.copy(), a["last"][0], ta, k, dt)),
        ("controller", lambda: control_tick(x, sp, c.copy(), g, dt)),
    ):
        for name in LIBM:
            calls[name] = 0
        out[what] = {**count(fn), "libm": dict(calls)}
    return out


def straight_line(libm: dict[str, int], n_pow: int, n_ops: int):
    """Compiled: m times a dependent chain of the given libm calls, powers and n_ops arithmetic
    operations on locals (values kept near 1); returns the function f(v, a, b, p, m)."""
    from numba import njit

    lines = ["def f(v, a, b, p, m):", "    for _ in range(m):"]
    chain = [f"math.{n}" for n, k in libm.items() for _ in range(k)] + ["pow"] * n_pow
    prev = "v"
    for i, fn in enumerate(chain):
        if fn == "pow":
            expr = f"abs({prev}) ** p"
        elif fn in ("math.sqrt",):
            expr = f"math.sqrt(abs({prev}))"
        elif fn == "math.asin":
            expr = f"math.asin({prev} * 0.4)"
        elif fn == "math.atan2":
            expr = f"math.atan2({prev}, a)"
        else:
            expr = f"{fn}({prev} * 0.5)" if fn == "math.exp" else f"{fn}({prev})"
        lines.append(f"        v{i} = {expr}")
        prev = f"v{i}"
    for j in range(max(0, n_ops - n_pow)):
        i = len(chain) + j
        lines.append(f"        v{i} = {(f'{prev} + a', f'{prev} * a', f'{prev} - b')[j % 3]}")
        prev = f"v{i}"
    lines.append(f"        v = {prev}")
    lines.append("    return v")
    ns: dict = {"math": __import__("math")}
    exec("\n".join(lines), ns)  # the benchmark's own generated code, nothing from outside
    return njit(error_model="numpy")(ns["f"])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--config", default=str(ROOT / "configs" / "consistent.toml"))
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.child:
        print(json.dumps(child_counts(args.config)))
        return
    env = {**os.environ, "VFC_JIT": "0"}
    r = subprocess.run(
        [sys.executable, __file__, "--child", "--config", args.config],
        env=env,
        capture_output=True,
        text=True,
        check=True,
    )
    counts = json.loads(r.stdout)

    from vfc import config
    from vfc.core.entry import ARGS, FLY_ROWS, flight_arrays, fly, warm
    from vfc.sim import load_vehicle

    warm()
    cfg = config.load(args.config)
    dt, steps = cfg.sim.dt, 10000
    best = float("inf")
    for _ in range(args.repeat):
        a = flight_arrays(1, steps + 1)
        load_vehicle(a, 0, cfg)
        t0 = time.perf_counter()
        fly(0, steps + 1, 0, steps, dt, FLY_ROWS, *(a[k] for k in ARGS))
        best = min(best, time.perf_counter() - t0)
    tick_us = best / (steps + 1) * 1e6
    libm = {n: counts["plant"]["libm"][n] + counts["controller"]["libm"][n] for n in LIBM}
    n_pow = counts["plant"]["pow"] + counts["controller"]["pow"]
    n_ops = counts["plant"]["binary_ops"] + counts["controller"]["binary_ops"]
    m = 20000
    floors = {}
    for label, ops in (
        ("libm calls and powers alone", 0),
        ("libm, powers and every binary operation", n_ops),
    ):
        f = straight_line(libm, n_pow, ops)
        f(0.3, 0.9, 0.45, 0.75, 1)
        t = float("inf")
        for _ in range(args.repeat):
            t0 = time.perf_counter()
            f(0.3, 0.9, 0.45, 0.75, m)
            t = min(t, time.perf_counter() - t0)
        floors[label] = t / m * 1e6
    print(
        f"interpreter {sys.executable} (Python {platform.python_version()}); {os.cpu_count()} cpus, "
        f"load average {os.getloadavg()[0]:.2f} (shared machine); best of {args.repeat}"
    )
    for what in ("plant", "controller"):
        c = counts[what]
        calls = ", ".join(f"{k} {v}" for k, v in c["libm"].items() if v)
        print(f"{what:10s}: {c['binary_ops']} binary operations ({c['pow']} powers), libm: {calls}")
    print(
        f"compiled tick (flight loop, row included): {tick_us:.3f} us (real-time factor {1e3 / tick_us:.0f})"
    )
    for label, us in floors.items():
        print(f"floor, {label}: {us:.3f} us; the tick is {tick_us / us:.2f}x of it")
    cores, par_us = parallel_floor(straight_line(libm, n_pow, 0), m, args.repeat)
    print(
        f"libm floor on all {cores} cores at once (one chain a core): {par_us:.3f} us a vehicle-step, "
        f"{1.0 / par_us:.2f}M vehicle-steps/s at most (compare bench_batch.py's figures)"
    )


def parallel_floor(f, m: int, repeat: int) -> tuple[int, float]:
    """The chain f run m times on each of numba's threads at once: (threads, us per chain run over
    all of them, i.e. per vehicle-step of a batch at that floor)."""
    import numba
    from numba import njit, prange

    @njit(parallel=True)
    def spread(n, m):
        out = 0.0
        for i in prange(n):
            out += f(0.3 + 0.01 * i, 0.9, 0.45, 0.75, m)
        return out

    n = numba.config.NUMBA_NUM_THREADS
    spread(n, 1)
    best = float("inf")
    for _ in range(repeat):
        t0 = time.perf_counter()
        spread(n, m)
        best = min(best, time.perf_counter() - t0)
    return n, best / (n * m) * 1e6


if __name__ == "__main__":
    main()
