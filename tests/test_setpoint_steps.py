"""SCN_SHAPE (the scenario's step shaped as the live vehicle shapes an OFFBOARD position step) and the
setpoint-sweep metrics (vfc.metrics.arrival_metrics, the batch accumulator's mirror of them)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from vfc import config
from vfc.batch.metrics import MetricsAccumulator, arrival_dict
from vfc.flight_types import Mode, OffboardTarget
from vfc.metrics import ARRIVE_HOLD_S, arrival_metrics
from vfc.scenario import AIRBORNE_Z_M, Scenario
from vfc.sim import simulate
from vfc.vehicle import Vehicle

ROOT = Path(__file__).resolve().parents[1]
CONS = config.load(ROOT / "configs" / "consistent.toml")


def _with(cfg, **values):
    for name, v in values.items():
        cfg = config.with_value(cfg, name, v)
    return cfg


def _live_offboard(cfg, seconds: float) -> list[tuple[float, ...]]:
    """The live vehicle from the scenario's initial state (in the air), armed, OFFBOARD on the scenario's
    setpoint sent once (position and yaw): its state at every base tick."""
    s = cfg.scenario
    v = Vehicle(cfg, Scenario.from_config(cfg).initial)
    assert v.arm(force=True).ok  # in the air: a forced arm
    assert v.offboard_setpoint(OffboardTarget((s.x_d, s.y_d, s.z_d), yaw_rad=s.yaw_d)).ok
    assert v.set_mode(Mode.OFFBOARD).ok
    xs = []
    for _ in range(round(seconds / cfg.sim.dt)):
        xs.append(v.plant.x)
        v.tick()
    assert v.crashed_at is None
    return xs


def test_shaped_step_is_the_live_vehicles_offboard_step_and_raw_is_not():
    """From a hover at 3 m, 4.5 m sideways and 0.5 m up: SCN_SHAPE flies bit for bit what the live
    vehicle flies for that OFFBOARD setpoint (NAV_SP_SHAPE); the raw step (the default) does not."""
    cfg = _with(CONS, SCN_Z0=3.0, SCN_X_D=4.0, SCN_Y_D=-2.0, SCN_Z_D=3.5, COM_OF_LOSS_T=60.0)
    assert cfg.scenario.shape is False and cfg.flight.sp_shape is True  # the shipped defaults
    live = _live_offboard(cfg, 2.0)
    shaped = simulate(_with(cfg, SCN_SHAPE=True), 2.0)
    raw = simulate(cfg, 2.0)
    for k, x in enumerate(live):
        row = shaped.rows[k]
        assert (row[1], row[2], row[3], row[7], row[8], row[9]) == (x[0], x[1], x[2], x[6], x[7], x[8]), k
    assert shaped.rows[0][4:7] == raw.rows[0][4:7] == (4.0, -2.0, 3.5)  # the rows give the goal either way
    gap = max(abs(a[1] - b[1]) for a, b in zip(shaped.rows, raw.rows))
    assert gap > 0.5  # the raw step is asked at once: it is ahead by more than half a metre


def test_shaped_from_the_ground_moves_sideways_only_once_airborne():
    cfg = _with(CONS, SCN_SHAPE=True, SCN_X_D=3.0, SCN_Y_D=3.0, SCN_Z_D=2.0)
    r = simulate(cfg, 2.0)
    x, y, z = (r.column(c) for c in ("x", "y", "z"))
    up = next(k for k in range(len(z)) if z[k] > AIRBORNE_Z_M)
    assert max(math.hypot(a, b) for a, b in zip(x[:up], y[:up])) < 0.01
    assert math.hypot(x[-1], y[-1]) > 0.3  # then it goes
    raw = simulate(_with(cfg, SCN_SHAPE=False), 2.0)
    assert math.hypot(raw.column("x")[up], raw.column("y")[up]) > 0.05  # raw: sideways at once


# Constructed flights: 10 s at 100 Hz toward the target (1, 2, 3) m.
T = [k * 0.01 for k in range(1001)]
TARGET = (1.0, 2.0, 3.0)


def _cols(path, roll=None, pitch=None) -> dict:
    """Telemetry columns of a flight whose distance to the target along x is path(t)."""
    n = len(T)
    return {
        "t": T,
        "x": [TARGET[0] + path(t) for t in T],
        "y": [TARGET[1]] * n,
        "z": [TARGET[2]] * n,
        "x_d": [TARGET[0]] * n,
        "y_d": [TARGET[1]] * n,
        "z_d": [TARGET[2]] * n,
        "roll": roll or [0.0] * n,
        "pitch": pitch or [0.0] * n,
    }


def _cases() -> dict:
    tilted = [0.0] * len(T)
    tilted[300] = 0.3
    pitch = [0.0] * len(T)
    pitch[300] = 0.4
    flip = [0.0] * len(T)
    flip[200:230] = [2.0] * 30  # past 90 deg for 0.3 s, then level again
    return {
        # (columns, diverged_at_s), then what arrival_metrics must say
        "arrives": ((_cols(lambda t: max(0.0, 2.0025 - 0.5 * t), tilted, pitch), None), (True, True, 3.81)),
        "passes through": ((_cols(lambda t: 4.0 - 0.5 * t), None), (True, False, None)),
        "in for the last 0.34 s only": ((_cols(lambda t: max(0.05, 9.7525 - t)), None), (True, False, 9.66)),
        "flips, then arrives": ((_cols(lambda t: 0.0, flip), None), (False, False, 0.0)),
        "diverged": ((_cols(lambda t: 0.0), 6.0), (False, False, 0.0)),
    }


@pytest.mark.parametrize("name", list(_cases()))
def test_arrival_metrics_on_constructed_flights(name):
    (cols, diverged), (survived, arrived, arrival) = _cases()[name]
    m = arrival_metrics(cols, diverged)
    assert (m["survived"], m["arrived"]) == (survived, arrived)
    assert m["arrival_time_s"] == (None if arrival is None else pytest.approx(arrival, abs=1e-9))
    want_tilt = math.acos(math.cos(0.3) * math.cos(0.4)) if name == "arrives" else 0.0
    if name == "flips, then arrives":
        want_tilt = 2.0
    assert m["peak_tilt_rad"] == pytest.approx(want_tilt, abs=1e-12)


def test_arrival_needs_the_hold_and_the_batch_accumulator_agrees():
    """The batch accumulator gives what arrival_metrics gives for every constructed flight (survived
    before the caller adds the divergence: the accumulator knows no plant)."""
    cases = list(_cases().values())
    n = len(cases)
    acc = MetricsAccumulator(np.array([[*TARGET, 0.0]] * n).T, np.full(n, 1e6), np.full(n, 0.1), np.zeros(n))
    for k, t in enumerate(T):
        y = np.array([[c[0][0]["x"][k], c[0][0]["y"][k], c[0][0]["z"][k], 0.0] for c in cases]).T
        tilt = np.array([[c[0][0]["roll"][k], c[0][0]["pitch"][k]] for c in cases]).T
        acc.add(t, y, np.zeros((4, n)), np.zeros((4, n)), tilt)
    res = acc.finish()
    for i, ((cols, _), _) in enumerate(cases):
        got, want = arrival_dict(res, i), arrival_metrics(cols)
        assert got["peak_tilt_rad"] == pytest.approx(want.pop("peak_tilt_rad"), abs=1e-12)
        got.pop("peak_tilt_rad")
        assert got == want, i
    assert ARRIVE_HOLD_S == 0.5  # (the "last 0.34 s" case relies on it)
