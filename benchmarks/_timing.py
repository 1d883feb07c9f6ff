"""The benchmarks' shared timing rule and the header every benchmark prints (issue 14, "Must show").

- `best_s(fn, repeat)`, `best_us(fn, n, repeat)`: the best of several runs (the least disturbed by load).
- `header(title)`: prints the title, the interpreter (implementation, version, build, executable), the
  machine (CPU model from /proc/cpuinfo, cores, cores this process may use, load average at start) and
  the pure-Python reference step timed now; returns that step's microseconds, so a benchmark can print
  its figures also as multiples of it, figures that compare across machines and interpreters.
- `reference_step_us()`: that reference alone: one classic RK4 step (four derivative evaluations) of a
  bare rigid body in plain Python floats (12 states: ENU position, velocity, ZYX Euler angles, body rates;
  thrust along body z, gravity, constant body torques, Euler's equations), best of `repeat` runs.
- `machine_lines()`: the interpreter and machine lines of the header, as text.
Usage, in a benchmark of this folder: `from _timing import header; ref_us = header("bench_x: ...")`.
"""

from __future__ import annotations

import math
import os
import platform
import sys
import time
from collections.abc import Callable
from pathlib import Path

State = tuple[float, ...]
_MASS, _JX, _JY, _JZ, _G = 1.0, 0.01, 0.012, 0.02, 9.81  # kg, kg m^2, m/s^2: a small quadrotor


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


def _deriv(s: State, thrust: float, tx: float, ty: float, tz: float) -> State:
    """d/dt of (x, y, z, vx, vy, vz, roll, pitch, yaw, p, q, r): a rigid body, thrust on body z."""
    _, _, _, vx, vy, vz, ph, th, ps, p, q, r = s
    sph, cph, sth, cth = math.sin(ph), math.cos(ph), math.sin(th), math.cos(th)
    sps, cps = math.sin(ps), math.cos(ps)
    a = thrust / _MASS
    qr = q * sph + r * cph
    return (
        vx, vy, vz,
        a * (cph * sth * cps + sph * sps), a * (cph * sth * sps - sph * cps), a * cph * cth - _G,
        p + qr * sth / cth, q * cph - r * sph, qr / cth,
        ((_JY - _JZ) * q * r + tx) / _JX, ((_JZ - _JX) * p * r + ty) / _JY, ((_JX - _JY) * p * q + tz) / _JZ,
    )  # fmt: skip


def reference_step(s: State, dt: float, thrust: float, tx: float, ty: float, tz: float) -> State:
    """One classic RK4 step of the bare rigid body (plain Python: the reference of every benchmark)."""
    k1 = _deriv(s, thrust, tx, ty, tz)
    k2 = _deriv(tuple(a + 0.5 * dt * b for a, b in zip(s, k1)), thrust, tx, ty, tz)
    k3 = _deriv(tuple(a + 0.5 * dt * b for a, b in zip(s, k2)), thrust, tx, ty, tz)
    k4 = _deriv(tuple(a + dt * b for a, b in zip(s, k3)), thrust, tx, ty, tz)
    return tuple(a + dt / 6.0 * (b + 2.0 * c + 2.0 * d + e) for a, b, c, d, e in zip(s, k1, k2, k3, k4))


def reference_step_us(n: int = 20000, repeat: int = 5) -> float:
    """Microseconds of one reference_step at 1 kHz near hover, n steps in a row, the best of `repeat`."""

    def fly() -> None:
        s: State = (0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.01, -0.02, 0.3, 0.0, 0.0, 0.0)
        for _ in range(n):
            s = reference_step(s, 1e-3, _MASS * _G * 1.001, 1e-5, -1e-5, 2e-6)

    return best_s(fly, repeat) / n * 1e6


def _cpu_model() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def machine_lines() -> list[str]:
    """The interpreter and machine, as printed by header() (the load average is the one of now)."""
    impl = sys.implementation.name
    build = platform.python_build()[1]
    usable = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    load = os.getloadavg() if hasattr(os, "getloadavg") else (float("nan"),) * 3
    return [
        f"interpreter: {impl} {platform.python_version()} ({platform.python_compiler()}, built {build}), "
        f"{sys.executable}",
        f"machine: {_cpu_model()}, {os.cpu_count()} cores ({usable} usable), load average at start "
        f"{load[0]:.2f} {load[1]:.2f} {load[2]:.2f} (1, 5, 15 min; other jobs share this machine)",
    ]


def header(title: str, out: Callable[[str], object] = print) -> float:
    """Print the title, interpreter, machine and the reference step timed now; its microseconds."""
    lines = [title, *machine_lines()]
    ref = reference_step_us()
    lines.append(
        f"reference: a bare rigid-body RK4 step in plain Python (12 states, benchmarks/_timing.py) "
        f"{ref:.2f} us, best of 5 x 20000 steps; 'ref' below = figure / this step"
    )
    for line in lines:
        out(line)
    return ref
