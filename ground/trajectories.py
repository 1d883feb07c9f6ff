"""Reference trajectories for offboard flight: position, velocity and acceleration feed-forward over time.

Each trajectory starts at its `origin` (where the vehicle holds when it begins) and is sampled at t >= 0
seconds from its start; world ENU, SI. Curves (circle, figure-8) are parametrised by a phase whose rate
ramps up smoothly over `ramp_s` (smoothstep on the rate) and back down at the end, so the velocity
starts and ends at zero and the acceleration is continuous:
v = p'(phi) phi', a = p''(phi) phi'^2 + p'(phi) phi''.
"""

from __future__ import annotations

import bisect
import csv
import itertools
import math
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from ground.client import Setpoint
from ground.errors import FileFormatError

Vec = tuple[float, float, float]


@dataclass(frozen=True, slots=True)
class Trajectory:
    """A named reference: `sample(t)` for 0 <= t <= duration_s (held at the end after that)."""

    name: str
    duration_s: float
    sample_fn: Callable[[float], Setpoint]
    feedforward: bool = True  # velocity/acceleration fed forward (False: a pure position step)

    def sample(self, t: float) -> Setpoint:
        return self.sample_fn(min(max(t, 0.0), self.duration_s))


def _add(a: Vec, b: Vec) -> Vec:
    return (a[0] + b[0], a[1] + b[1], a[2] + b[2])


def step(origin: Vec, offset: Vec, yaw0: float, yaw_step: float, hold_s: float) -> Trajectory:
    """A setpoint step of `offset` (and yaw_step) at t = 0, held hold_s: the paper's scenario."""
    sp = Setpoint(_add(origin, offset), None, None, yaw0 + yaw_step)
    return Trajectory("step", hold_s, lambda _t: sp, feedforward=False)


def _phase(t: float, omega: float, ramp_s: float) -> tuple[float, float, float]:
    """(phi, phi', phi'') with phi' rising from 0 to omega as smoothstep(t / ramp_s)."""
    if ramp_s <= 0.0 or t >= ramp_s:
        off = 0.5 * omega * ramp_s if ramp_s > 0.0 else 0.0
        return off + omega * (t - max(ramp_s, 0.0)), omega, 0.0
    u = t / ramp_s
    phi = omega * ramp_s * (u**3 - 0.5 * u**4)
    return phi, omega * (3 * u * u - 2 * u**3), omega * (6 * u - 6 * u * u) / ramp_s


def _curve(
    name: str,
    origin: Vec,
    yaw: float,
    period_s: float,
    laps: float,
    ramp_s: float,
    p: Callable[[float], tuple[Vec, Vec, Vec]],
) -> Trajectory:
    if not period_s > 0.0 or not laps > 0.0:
        raise ValueError(f"{name}: period and laps must be positive")
    omega = 2.0 * math.pi / period_s
    total = 2.0 * math.pi * laps
    ramp_s = min(ramp_s, laps * period_s)  # the ramps (up and down) each cover omega ramp / 2 of phase
    duration = laps * period_s + ramp_s

    def sample(t: float) -> Setpoint:
        if t <= duration - ramp_s:
            phi, dphi, ddphi = _phase(t, omega, ramp_s)
        else:  # the mirror image of the ramp-up brings the rate back to zero at the end
            phi, dphi, ddphi = _phase(duration - t, omega, ramp_s)
            phi, ddphi = total - phi, -ddphi
        pos, d1, d2 = p(phi)
        vel = (d1[0] * dphi, d1[1] * dphi, d1[2] * dphi)
        acc = tuple(d2[i] * dphi * dphi + d1[i] * ddphi for i in range(3))
        return Setpoint(_add(origin, pos), vel, acc, yaw)  # type: ignore[arg-type]

    return Trajectory(name, duration, sample)


def circle(origin: Vec, radius: float, period_s: float, laps: float = 1.0, yaw: float = 0.0,
           ramp_s: float = 2.0) -> Trajectory:  # fmt: skip
    """A horizontal circle through the origin, centred radius metres west of it, counter-clockwise."""
    r = radius

    def p(phi: float) -> tuple[Vec, Vec, Vec]:
        c, s = math.cos(phi), math.sin(phi)
        return (r * (c - 1.0), r * s, 0.0), (-r * s, r * c, 0.0), (-r * c, -r * s, 0.0)

    return _curve("circle", origin, yaw, period_s, laps, ramp_s, p)


def figure8(origin: Vec, size: float, period_s: float, laps: float = 1.0, yaw: float = 0.0,
            ramp_s: float = 2.0) -> Trajectory:  # fmt: skip
    """The lemniscate of Gerono through the origin: x = a sin(phi), y = a/2 sin(2 phi), a = size / 2
    (size: its east-west extent, m); one lap per period_s."""
    a = size / 2.0

    def p(phi: float) -> tuple[Vec, Vec, Vec]:
        s, c = math.sin(phi), math.cos(phi)
        s2, c2 = math.sin(2 * phi), math.cos(2 * phi)
        return (a * s, 0.5 * a * s2, 0.0), (a * c, a * c2, 0.0), (-a * s, -2.0 * a * s2, 0.0)

    return _curve("figure8", origin, yaw, period_s, laps, ramp_s, p)


def waypoints(name: str, origin: Vec, times: list[float], points: list[Vec], yaws: list[float]) -> Trajectory:
    """Piecewise-linear through points (offsets from origin) at times; the segment's velocity fed forward."""
    if len(times) < 1 or len(times) != len(points) or len(points) != len(yaws):
        raise ValueError("waypoints: need matching times, points and yaws")
    if times[0] != 0.0 or any(b <= a for a, b in itertools.pairwise(times)):
        raise ValueError("waypoints: times must start at 0 and increase")

    def sample(t: float) -> Setpoint:
        i = max(0, bisect.bisect_right(times, t) - 1)
        if i >= len(times) - 1:
            return Setpoint(_add(origin, points[-1]), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), yaws[-1])
        t0, t1 = times[i], times[i + 1]
        a, b = points[i], points[i + 1]
        u = (t - t0) / (t1 - t0)
        vel = tuple((b[k] - a[k]) / (t1 - t0) for k in range(3))
        pos = tuple(a[k] + (b[k] - a[k]) * u for k in range(3))
        yaw = yaws[i] + math.remainder(yaws[i + 1] - yaws[i], 2 * math.pi) * u
        return Setpoint(_add(origin, pos), vel, (0.0, 0.0, 0.0), yaw)  # type: ignore[arg-type]

    return Trajectory(name, times[-1], sample)


def square(origin: Vec, side: float, speed: float, yaw: float = 0.0) -> Trajectory:
    """A horizontal square from the origin: east, north, west, south, side metres at speed m/s."""
    if not side > 0.0 or not speed > 0.0:
        raise ValueError("square: side and speed must be positive")
    leg = side / speed
    pts = [(0.0, 0.0, 0.0), (side, 0.0, 0.0), (side, side, 0.0), (0.0, side, 0.0), (0.0, 0.0, 0.0)]
    return waypoints("square", origin, [i * leg for i in range(5)], pts, [yaw] * 5)


def read_csv(path: str | Path, origin: Vec, relative: bool = True) -> Trajectory:
    """Waypoints from a CSV with a header `t,x,y,z[,yaw]` (s, m ENU, rad); relative: offsets from origin
    (the first point then starts at the origin when it is 0, 0, 0)."""
    path = Path(path)
    try:
        with path.open(newline="") as fh:
            rows = list(csv.DictReader(fh))
    except FileNotFoundError:
        raise FileFormatError(f"{path}: file not found") from None
    if not rows or not {"t", "x", "y", "z"} <= set(rows[0]):
        raise FileFormatError(f"{path}: need a header with t,x,y,z (and optional yaw)")
    try:
        times = [float(r["t"]) for r in rows]
        pts = [(float(r["x"]), float(r["y"]), float(r["z"])) for r in rows]
        yaws = [float(r.get("yaw") or 0.0) for r in rows]
    except ValueError as exc:
        raise FileFormatError(f"{path}: {exc}") from None
    base = origin if relative else (0.0, 0.0, 0.0)
    try:
        return waypoints(path.stem, base, [t - times[0] for t in times], pts, yaws)
    except ValueError as exc:
        raise FileFormatError(f"{path}: {exc}") from None
