"""The benchmarks' shared timing rule and the header every benchmark prints (issue 14, "Must show").

- `best_s(fn, repeat)`, `best_us(fn, n, repeat)`: the best of several runs (the least disturbed by load).
- `header(title)`: prints the title, the interpreter (implementation, version, build, executable), the
  machine (CPU model from /proc/cpuinfo, cores, cores this process may use, load average at start) and
  the pure-Python reference step timed now; returns that step's microseconds, so a benchmark can print
  its figures also as multiples of it, figures that compare across machines and interpreters.
- `reference_step_us()`: that reference alone, timed: `reference_rk4_step(s, u, dt)`, one classic RK4
  step (four derivative evaluations) of a bare rigid body in plain Python floats (12 states: ENU position,
  velocity, ZYX Euler angles, body rates; u = thrust / m and body torques / J held, gravity, Euler's
  equations), from REF_STATE under REF_U at 1 kHz, best of `repeat` runs of 20000 steps.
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
_JX, _JY, _JZ, _G = 1.3e-4, 1.3e-4, 2.3e-4, 9.81  # kg m^2, m/s^2: a Crazyflie-sized body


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


def _deriv(s: State, u: tuple[float, float, float, float]) -> State:
    """d/dt of (x, y, z, vx, vy, vz, roll, pitch, yaw, p, q, r): a rigid body, ENU, ZYX Euler angles,
    u = (thrust / m, tau_x / J_x, tau_y / J_y, tau_z / J_z) held."""
    _, _, _, vx, vy, vz, ph, th, ps, p, q, r = s
    sph, cph, sth, cth = math.sin(ph), math.cos(ph), math.sin(th), math.cos(th)
    sps, cps = math.sin(ps), math.cos(ps)
    a, qr = u[0], q * sph + r * cph
    return (
        vx, vy, vz,
        a * (cph * sth * cps + sph * sps), a * (cph * sth * sps - sph * cps), a * cph * cth - _G,
        p + qr * sth / cth, q * cph - r * sph, qr / cth,
        (_JY - _JZ) / _JX * q * r + u[1], (_JZ - _JX) / _JY * p * r + u[2], (_JX - _JY) / _JZ * p * q + u[3],
    )  # fmt: skip


def reference_rk4_step(s: State, u: tuple[float, float, float, float], dt: float) -> State:
    """One classic RK4 step of the bare rigid body (plain Python floats: every benchmark's reference)."""
    k1 = _deriv(s, u)
    k2 = _deriv(tuple(a + 0.5 * dt * b for a, b in zip(s, k1)), u)
    k3 = _deriv(tuple(a + 0.5 * dt * b for a, b in zip(s, k2)), u)
    k4 = _deriv(tuple(a + dt * b for a, b in zip(s, k3)), u)
    return tuple(a + dt / 6.0 * (b + 2.0 * c + 2.0 * d + e) for a, b, c, d, e in zip(s, k1, k2, k3, k4))


REF_STATE: State = (0.0, 0.0, 1.0, 0.1, 0.0, 0.0, 0.05, -0.03, 0.2, 0.1, 0.2, 0.0)  # in flight, tilted
REF_U = (9.9, 0.5, -0.3, 0.1)  # m/s^2, rad/s^2


def reference_step_us(n: int = 20000, repeat: int = 5) -> float:
    """Microseconds of one reference_rk4_step (1 kHz, from REF_STATE under REF_U), n calls in a row,
    the best of `repeat`."""
    return best_s(lambda: [reference_rk4_step(REF_STATE, REF_U, 1e-3) for _ in range(n)], repeat) / n * 1e6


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
