"""The batch simulator equals sequential `simulate()` vehicle by vehicle, and its metrics flight_metrics
(collected through test_batch.py, which holds numpy at its baseline CPU dispatch for these)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from vfc import config
from vfc.batch import simulate_batch
from vfc.batch.metrics import MetricsAccumulator, arrival_dict, vehicle_dict
from vfc.metrics import arrival_metrics, flight_metrics
from vfc.sim import simulate

ROOT = Path(__file__).resolve().parents[1]
DURATION = 2.5  # s: take-off, settling and the whole pulse (moved to 1.5 s) with its recovery


def _with(cfg, **values):
    for name, v in values.items():
        cfg = config.with_value(cfg, name, v)
    return cfg


def _fleet() -> list:
    paper = _with(config.load(ROOT / "configs" / "paper.toml"), SCN_PULSE_T=1.5)
    cons = _with(config.load(ROOT / "configs" / "consistent.toml"), SCN_PULSE_T=1.5)
    return [
        _with(cons, CTL_FF=False, CTL_ALLOC="clip", SCN_TAU_H=0.04),  # gaps 7 and 8 options
        paper,  # body kinematics, no anti-windup, pure sgn
        cons,  # exact kinematics, anti-windup
        _with(cons, VEH_MASS=0.85, SCN_TAU_H=0.03, VEH_JX=1.7e-4),  # torque-saturating, heavier
        _with(
            paper,
            CTL_LAMBDA="paper",
            CTL_BLAYER=0.5,
            POS_TILT_MAX=0.2,
            POS_ACC_MAX=12.0,
            SCN_WIND_X=2.0,
            SCN_PULSE_TX=0.002,
            SCN_PULSE_T=1.2,
        ),  # printed lambda, boundary layer, limits
        _with(cons, SCN_TAU_H=1000.0, SCN_PULSE_ROTOR=10.0, SCN_PULSE_T=1.0),  # diverges: vehicle lost
        _with(
            cons, SCN_Z0=1.0, SCN_Z_D=1.0, SCN_PULSE_DUR=0.3, POS_M=1, POS_N=3
        ),  # z step 0, other exponents
        *_shaped(cons),
    ]


def _shaped(base) -> list:
    """SCN_SHAPE: from a hover (climbing and moving at once), from the ground (the horizontal held until
    airborne), a step so small its reference settles within the flight, a descent."""
    return [
        _with(base, SCN_SHAPE=True, SCN_Z0=3.0, SCN_X_D=4.0, SCN_Y_D=-2.0, SCN_Z_D=3.5),
        _with(base, SCN_SHAPE=True),
        _with(base, SCN_SHAPE=True, SCN_Z0=2.0, SCN_X_D=0.05, SCN_Y_D=0.0, SCN_Z_D=2.0),
        _with(base, SCN_SHAPE=True, SCN_Z0=5.0, SCN_X_D=-3.0, SCN_Y_D=2.0, SCN_Z_D=1.0),
    ]


@pytest.fixture(scope="module")
def flown():
    cfgs = _fleet()
    batch = simulate_batch(cfgs, DURATION, record=True)
    seq = [simulate(c, DURATION) for c in cfgs]
    return cfgs, batch, seq


def test_batch_telemetry_equals_sequential(flown):
    _, batch, seq = flown
    for i, r in enumerate(seq):
        a = np.array(r.rows)
        b = batch.history[:, :, i]
        assert a.shape == b.shape
        err = np.max(np.abs(a - b))
        assert err <= 1e-9, f"vehicle {i}: max |batch - sequential| = {err:g}"


def test_batch_loss_and_gate_equal_sequential(flown):
    cfgs, batch, seq = flown
    lost = [r.lost_at_s for r in seq]
    lost_ids = [j for j, v in enumerate(lost) if v is not None]
    assert len(lost_ids) == 1 and cfgs[lost_ids[0]].scenario.tau_h == 1000.0
    for i, r in enumerate(seq):
        if r.lost_at_s is None:
            assert math.isnan(batch.lost_at_s[i])
        else:
            assert batch.lost_at_s[i] == pytest.approx(r.lost_at_s, abs=1e-12)
        assert batch.nonfinite_ticks[i] == r.nonfinite_ticks


def test_batch_metrics_equal_flight_metrics(flown):
    cfgs, batch, seq = flown
    for i, (c, r) in enumerate(zip(cfgs, seq)):
        cols = {n: r.column(n) for n in r.columns}
        want = flight_metrics(cols, c.scenario.pulse_time, c.scenario.tau_h, c.scenario.tau_b)
        assert vehicle_dict(batch.metrics, i) == want, f"vehicle {i}"
        assert arrival_dict(batch.metrics, i) == arrival_metrics(cols, r.lost_at_s), f"vehicle {i}"
    survived = batch.metrics["survived"]
    assert not survived.all() and survived.any()  # the diverged vehicle did not survive


def test_shaped_pid_batch_equals_sequential():
    """The PID baseline's shaped steps (and a raw one in the same batch), batch == sequential."""
    pid = _with(config.load(ROOT / "configs" / "consistent.toml"), CTL_CONTROLLER="pid", SCN_PULSE_T=1.5)
    cfgs = [pid, *_shaped(pid)]
    batch = simulate_batch(cfgs, DURATION, record=True)
    for i, c in enumerate(cfgs):
        r = simulate(c, DURATION)
        assert np.array_equal(np.array(r.rows), batch.history[:, :, i]), f"vehicle {i}"
        cols = {n: r.column(n) for n in r.columns}
        want = flight_metrics(cols, c.scenario.pulse_time, c.scenario.tau_h, c.scenario.tau_b)
        assert vehicle_dict(batch.metrics, i) == want, f"vehicle {i}"
        assert arrival_dict(batch.metrics, i) == arrival_metrics(cols, r.lost_at_s), f"vehicle {i}"


def test_accumulator_agrees_on_synthetic_series():
    """Edge cases of the definitions: never settles, never leaves the band, step 0, pulse after the end,
    a flip; rows scored one by one by the compiled scorer the batch's flight loop calls."""
    rng = np.random.default_rng(3)
    n_rows, dt = 400, 0.01
    t = [k * dt for k in range(n_rows)]
    cases = []
    for j in range(40):
        target = [1.0, 0.0, -2.0, 0.5][j % 4]
        y0 = [0.0, 0.0, 1.0, 0.5][(j // 4) % 4]
        tau = 1.0 / (0.2 + 2.0 * rng.random())
        y = [target + (y0 - target) * math.exp(-tk * tau) * math.cos(tk * rng.uniform(0, 8)) for tk in t]
        y = [v + rng.normal(0, 0.03) * (tk > 2.5) for v, tk in zip(y, t)]
        pulse = [2.5, 1.0, 9.0, 0.0][j % 4]
        cases.append((target, y, pulse))
    target = np.array([[c[0]] * 4 for c in cases]).T
    ys = np.array([[c[1]] * 4 for c in cases]).transpose(2, 1, 0)  # (rows, 4, N)
    pulse = np.array([c[2] for c in cases])
    tau_h, tau_b = 0.1, 0.0
    cmd = rng.uniform(-0.05, 0.15, (n_rows, 4, len(cases)))
    app = np.clip(cmd, tau_b, tau_h)
    tilt = np.zeros((n_rows, 2, len(cases)))
    tilt[300:, 1, 5] = 2.0  # vehicle 5 flips at row 300: control lost
    acc = MetricsAccumulator(target, pulse, np.full(len(cases), tau_h), np.full(len(cases), tau_b))
    for k in range(n_rows):
        acc.add(t[k], ys[k], cmd[k], app[k], tilt[k])
    res = acc.finish()
    for i, (tg, y, ps) in enumerate(cases):
        cols = {
            "t": t,
            "x": y,
            "y": y,
            "z": y,
            "yaw": y,
            "x_d": [tg] * n_rows,
            "y_d": [tg] * n_rows,
            "z_d": [tg] * n_rows,
            "yaw_d": [tg] * n_rows,
            "roll": tilt[:, 0, i].tolist(),
            "pitch": tilt[:, 1, i].tolist(),
        }
        for m in range(4):
            cols[f"tau_cmd{m + 1}"] = cmd[:, m, i].tolist()
            cols[f"tau{m + 1}"] = app[:, m, i].tolist()
        assert vehicle_dict(res, i) == flight_metrics(cols, ps, tau_h, tau_b), f"case {i}"
        assert arrival_dict(res, i) == arrival_metrics(cols), f"case {i}"


def test_batch_with_a_nominal_model_equals_sequential_and_differs_from_a_known_vehicle():
    """A controller built from the nominal vehicle flying another one (model error), both ways."""
    from vfc.montecarlo import nominal_model

    base = _with(config.load(ROOT / "configs" / "consistent.toml"), SCN_PULSE_T=1.5)
    cfgs = [
        _with(base, VEH_MASS=0.9 * base.vehicle.mass * 1.2, VEH_JX=base.vehicle.jx * 1.3),
        _with(base, VEH_KM=base.vehicle.km * 0.8, SCN_TAU_H=base.scenario.tau_h * 0.6),
        base,
    ]
    models = [nominal_model(c, base) for c in cfgs]
    assert models[0].vehicle == base.vehicle and models[0].scenario.tau_h == base.scenario.tau_h
    assert models[1].scenario.pulse_time == 1.5  # the world (scenario) stays the drawn one
    batch = simulate_batch(cfgs, DURATION, record=True, models=models)
    known = simulate_batch(cfgs, DURATION, record=True)
    for i, (c, m) in enumerate(zip(cfgs, models)):
        r = simulate(c, DURATION, model=m)
        err = np.max(np.abs(np.array(r.rows) - batch.history[:, :, i]))
        assert err <= 1e-9, f"vehicle {i}: max |batch - sequential| = {err:g}"
        cols = {n: r.column(n) for n in r.columns}
        assert vehicle_dict(batch.metrics, i) == flight_metrics(
            cols, c.scenario.pulse_time, c.scenario.tau_h, c.scenario.tau_b
        )
    # The nominal vehicle flies the same either way; the others do not.
    assert np.array_equal(batch.history[:, :, 2], known.history[:, :, 2])
    for i in (0, 1):
        assert np.max(np.abs(batch.history[:, 1:4, i] - known.history[:, 1:4, i])) > 1e-4
