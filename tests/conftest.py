"""Shared fixtures: the repository root, the presets, the real CLI as a subprocess, and an independent
implementation of the Table 3 metrics (numpy, written from the issue's definitions, not from vfc.metrics).
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import settings

from vfc import config

# No per-example deadline: on a loaded 2-core CI machine a GC pause is not a failure of the math.
settings.register_profile("vfc", deadline=None)
settings.load_profile("vfc")

ROOT = Path(__file__).resolve().parents[1]
CONFIGS = ROOT / "configs"
BAND = 0.02  # Table 3: "within 2 % of desired"
TABLE3_LIMITS = {"settling_time_s": 2.0, "overshoot_pct": 5.0, "recovery_time_s": 0.5}


@pytest.fixture(scope="session", autouse=True)
def flight_core_compiled() -> None:
    """Compile (or load) the flight core once, first: the vfc processes the tests start then find numba's
    cache warm (no compile line on their stderr, no compile time inside their timeouts)."""
    from vfc.core.entry import warm

    warm(batch=True)


@pytest.fixture(scope="session")
def root() -> Path:
    return ROOT


@pytest.fixture(scope="session")
def consistent_cfg() -> config.Config:
    return config.load(CONFIGS / "consistent.toml")


@pytest.fixture
def sim(consistent_cfg: config.Config):
    """A live vehicle on the consistent preset, in lockstep, with a pymavlink client (vfc.mavlink.testing)."""
    from vfc.mavlink.testing import LiveSim

    s = LiveSim(consistent_cfg)
    yield s
    s.close()


@pytest.fixture(scope="session")
def paper_cfg() -> config.Config:
    return config.load(CONFIGS / "paper.toml")


def _run_vfc(args: list[str], cwd: Path | None = None, timeout: float = 120.0) -> subprocess.CompletedProcess:
    """`python -m vfc ARGS` in a fresh interpreter, with this checkout importable from any cwd."""
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join(filter(None, (env.get("PYTHONPATH"), str(ROOT))))
    env.pop("MPLBACKEND", None)
    return subprocess.run(
        [sys.executable, "-m", "vfc", *args],
        cwd=cwd,
        env=env,
        capture_output=True,
        text=True,
        timeout=timeout,  # a hang fails the test (TimeoutExpired), it never skips
        check=False,
    )


@pytest.fixture(scope="session")
def run_vfc():
    return _run_vfc


def read_telemetry(path: Path) -> dict[str, np.ndarray]:
    """telemetry.csv as columns, parsed by numpy (not by vfc)."""
    with path.open() as fh:
        header = fh.readline().strip().split(",")
    data = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    return {name: data[:, i] for i, name in enumerate(header)}


def _last_run_start(outside: np.ndarray) -> int | None:
    """Index where the final run of in-band samples starts (0 if never outside, None if it ends outside)."""
    idx = np.flatnonzero(outside)
    if idx.size == 0:
        return 0
    if idx[-1] == outside.size - 1:
        return None
    return int(idx[-1]) + 1


def independent_metrics(cols: dict, pulse_s: float, tau_h: float, tau_b: float) -> dict:
    """Table 3 metrics from telemetry columns, from the issue's definitions.

    Step = setpoint - initial value; band = 2 % of |step|; settling: time from t0 to the start of the
    last in-band stretch before the pulse; overshoot: largest excursion past the setpoint before the
    pulse, % of |step|; recovery: from the pulse start to re-entering the band for good (0 if it never
    leaves). Torques: peaks of commanded and applied, time with any command outside the bounds.
    """
    t = np.asarray(cols["t"], dtype=float)
    out: dict = {}
    pre = t < pulse_s
    post = ~pre
    for axis, target_col in (("x", "x_d"), ("y", "y_d"), ("z", "z_d"), ("yaw", "yaw_d")):
        y = np.asarray(cols[axis], dtype=float)
        target = float(np.asarray(cols[target_col])[0])
        step = target - y[0]
        if step == 0.0:
            out[axis] = {"settling_time_s": None, "overshoot_pct": None, "recovery_time_s": None}
            continue
        outside = np.abs(y - target) > BAND * abs(step)
        i0 = _last_run_start(outside[pre]) if pre.any() else None
        settle = None if i0 is None else float(t[pre][i0] - t[0])
        past = (y[pre] - target) * np.sign(step)
        over = float(max(0.0, past.max(initial=0.0)) / abs(step) * 100.0)
        recovery = None
        if post.any():
            j0 = _last_run_start(outside[post])
            recovery = None if j0 is None else float(t[post][j0] - t[post][0])
        out[axis] = {"settling_time_s": settle, "overshoot_pct": over, "recovery_time_s": recovery}
    cmd = np.stack([np.asarray(cols[f"tau_cmd{i}"], dtype=float) for i in range(1, 5)])
    app = np.stack([np.asarray(cols[f"tau{i}"], dtype=float) for i in range(1, 5)])
    dt = float(np.median(np.diff(t))) if t.size > 1 else 0.0
    saturated = np.any((cmd > tau_h) | (cmd < tau_b), axis=0)
    within = bool(np.all((app >= tau_b) & (app <= tau_h)))
    out["torque"] = {
        "tau_h": tau_h,
        "tau_b": tau_b,
        "peak_commanded_nm": float(cmd.max()),
        "min_commanded_nm": float(cmd.min()),
        "peak_applied_nm": float(app.max()),
        "min_applied_nm": float(app.min()),
        "saturated_time_s": float(saturated[:-1].sum() * dt),  # the last row's command acts over no time
        "applied_within_bounds": within,
    }
    rows = {}
    for key, limit in TABLE3_LIMITS.items():
        for axis in ("x", "y", "z"):
            v = out[axis][key]
            rows[f"{key}:{axis}"] = v is not None and v < limit
    rows["torque_bounded"] = within
    out["table3"] = rows
    out["pass"] = all(rows.values())
    return out


@pytest.fixture(scope="session")
def metrics_of():
    """The independent metrics function (tests compare it with vfc's metrics.json)."""
    return independent_metrics


@pytest.fixture(scope="session")
def telemetry_of():
    return read_telemetry
