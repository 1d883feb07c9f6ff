"""Closed-loop flights through vfc.sim.simulate: hover holds, `consistent` meets Table 3, `paper` is
reported honestly with a realistic bound and with unbounded torque, saturation holds in flights that
saturate hard, and no non-finite command ever reaches the plant."""

from __future__ import annotations

import math

import numpy as np
import pytest

from vfc import config
from vfc.metrics import flight_metrics
from vfc.plant.dynamics import Plant, PlantParams
from vfc.scenario import Scenario
from vfc.sim import simulate

BAND = 0.02


def _with(cfg, **values):
    for name, value in values.items():
        cfg = config.with_value(cfg, name, value)
    return cfg


def _columns(result) -> dict[str, np.ndarray]:
    return {name: np.asarray(result.column(name), dtype=float) for name in result.columns}


def _metrics(cfg, cols):
    s = cfg.scenario
    return flight_metrics({k: list(v) for k, v in cols.items()}, s.pulse_time, s.tau_h, s.tau_b)


@pytest.fixture(scope="module")
def consistent_flight(consistent_cfg):
    r = simulate(consistent_cfg)
    return r, _columns(r)


@pytest.fixture(scope="module")
def paper_flight(paper_cfg):
    r = simulate(paper_cfg)
    return r, _columns(r)


@pytest.fixture(scope="module")
def unbounded_cfg(paper_cfg):
    return _with(paper_cfg, SCN_TAU_H=1e6, SCN_TAU_B=-1e6)


@pytest.fixture(scope="module")
def unbounded_flight(unbounded_cfg):
    r = simulate(unbounded_cfg)
    return r, _columns(r)


# --- hover --------------------------------------------------------------------------------------


@pytest.mark.parametrize("preset", ["consistent", "paper"])
def test_hover_at_the_setpoint_stays_put_for_ten_seconds(preset, consistent_cfg, paper_cfg):
    """Start in the air at the setpoint, at rest, rotors at hover speed, no pulse: nothing moves."""
    base = {"consistent": consistent_cfg, "paper": paper_cfg}[preset]
    s = base.scenario
    cfg = _with(
        base,
        SCN_X0=s.x_d,
        SCN_Y0=s.y_d,
        SCN_Z0=s.z_d,
        SCN_YAW0=s.yaw_d,
        SCN_PULSE_FX=0.0,
        SCN_PULSE_FY=0.0,
        SCN_PULSE_FZ=0.0,
    )
    r = simulate(cfg, 10.0)
    c = _columns(r)
    p = PlantParams.from_config(cfg)
    assert c["t"][-1] == pytest.approx(10.0)
    for axis, target in (("x", s.x_d), ("y", s.y_d), ("z", s.z_d), ("yaw", s.yaw_d)):
        assert np.max(np.abs(c[axis] - target)) < 1e-9, axis
    assert np.max(np.abs(c["roll"])) < 1e-9 and np.max(np.abs(c["pitch"])) < 1e-9
    for i in range(1, 5):
        np.testing.assert_allclose(c[f"w{i}"], p.hover_speed(), rtol=1e-9)
        np.testing.assert_allclose(c[f"tau_cmd{i}"], p.hover_torque(), rtol=1e-6)
    assert r.lost_at_s is None and r.nonfinite_ticks == 0


# --- consistent: Table 3 ------------------------------------------------------------------------


def test_consistent_meets_every_table3_row(consistent_cfg, consistent_flight, metrics_of):
    r, c = consistent_flight
    s = consistent_cfg.scenario
    assert r.lost_at_s is None and r.nonfinite_ticks == 0
    mine = metrics_of(c, s.pulse_time, s.tau_h, s.tau_b)  # the independent implementation
    theirs = _metrics(consistent_cfg, c)
    for m in (mine, theirs):
        for axis in ("x", "y", "z"):
            assert m[axis]["settling_time_s"] is not None and m[axis]["settling_time_s"] < 2.0, axis
            assert m[axis]["overshoot_pct"] < 5.0, axis
            assert m[axis]["recovery_time_s"] is not None and m[axis]["recovery_time_s"] < 0.5, axis
        assert m["torque"]["applied_within_bounds"]
        assert m["pass"] is True
        assert all(m["table3"].values())


def test_consistent_flight_is_a_real_test_of_table3(consistent_cfg, consistent_flight):
    """The step is flown from the ground, the pulse does push the vehicle out of the band, the torque
    bound is hit, and everything is back at the setpoint by the end."""
    _, c = consistent_flight
    s = consistent_cfg.scenario
    t = c["t"]
    assert c["z"][0] == 0.0 and np.min(c["z"]) >= 0.0  # starts on the ground, never goes through it
    after = (t >= s.pulse_time) & (t < s.pulse_time + 0.5)
    before = (t >= s.pulse_time - 0.5) & (t < s.pulse_time)
    dev_after = np.max(np.abs(c["x"][after] - s.x_d))
    dev_before = np.max(np.abs(c["x"][before] - s.x_d))
    assert dev_after > BAND * abs(s.x_d - s.x0) > dev_before  # the pulse leaves the band, and is felt
    cmd = np.stack([c[f"tau_cmd{i}"] for i in range(1, 5)])
    assert cmd.max() > s.tau_h  # the controller asks more than the motors give ...
    end = t > t[-1] - 0.5
    axes = (("x", s.x_d, s.x0), ("y", s.y_d, s.y0), ("z", s.z_d, s.z0), ("yaw", s.yaw_d, s.yaw0))
    for axis, target, start in axes:
        assert np.max(np.abs(c[axis][end] - target)) <= BAND * abs(target - start), axis


def test_applied_torque_equals_the_saturated_command_every_row(consistent_cfg, consistent_flight):
    _, c = consistent_flight
    s = consistent_cfg.scenario
    for i in range(1, 5):
        np.testing.assert_array_equal(c[f"tau{i}"], np.clip(c[f"tau_cmd{i}"], s.tau_b, s.tau_h))
        assert np.all((c[f"tau{i}"] >= s.tau_b) & (c[f"tau{i}"] <= s.tau_h))
        assert np.all(c[f"w{i}"] >= 0.0)


def test_rows_start_at_zero_and_reach_the_duration_one_per_tick(consistent_cfg, consistent_flight):
    r, c = consistent_flight
    dt = consistent_cfg.sim.dt
    assert c["t"][0] == 0.0
    assert c["t"][-1] == pytest.approx(consistent_cfg.sim.duration)
    np.testing.assert_allclose(np.diff(c["t"]), dt, rtol=1e-6)
    assert len(r.rows) == round(consistent_cfg.sim.duration / dt) + 1
    short = simulate(consistent_cfg, 0.25)
    assert short.rows[0][0] == 0.0 and short.rows[-1][0] == pytest.approx(0.25)


# --- saturation in a flight that saturates hard -------------------------------------------------


def test_applied_torque_never_leaves_the_bounds_while_the_command_is_far_outside(paper_cfg):
    """The paper's gains command tens of N m against tau_h = 0.1: the plant applies only [tau_b, tau_h]
    (the compiled flight loop's rows: commanded and applied torques of every tick)."""
    r = simulate(paper_cfg, 3.0)
    s = paper_cfg.scenario
    assert len(r.rows) == 3001
    cmd = np.array([r.column(f"tau_cmd{i}") for i in range(1, 5)]).T
    assert cmd.max() > 100 * s.tau_h and cmd.min() < -100 * s.tau_h  # it saturates hard, both ways
    applied = np.array([r.column(f"tau{i}") for i in range(1, 5)]).T
    assert applied.max() <= s.tau_h and applied.min() >= s.tau_b
    np.testing.assert_array_equal(applied, np.clip(cmd, s.tau_b, s.tau_h))
    # and the live plant, stepped on its own, saturates the same way
    plant = Plant(PlantParams.from_config(paper_cfg), Scenario.from_config(paper_cfg).initial)
    for tau in cmd[:200]:
        plant.step(tuple(tau), paper_cfg.sim.dt)
        assert s.tau_b <= min(plant.tau_applied) and max(plant.tau_applied) <= s.tau_h


# --- paper preset, realistic bound: runs and reports honestly -----------------------------------


def test_paper_preset_at_a_realistic_bound_runs_and_fails_table3_honestly(paper_cfg, paper_flight):
    r, c = paper_flight
    s = paper_cfg.scenario
    assert s.tau_h == 0.1
    assert all(math.isfinite(v) for row in r.rows for v in row)
    m = _metrics(paper_cfg, c)
    assert m["pass"] is False
    assert m["torque"]["applied_within_bounds"]  # the plant never exceeds the bound ...
    assert m["torque"]["peak_commanded_nm"] > 100 * s.tau_h  # ... the controller asks far beyond it
    assert m["torque"]["saturated_time_s"] > 0.5 * c["t"][-1]  # for most of the flight
    # PAPER-NOTES: with a realistic bound the paper's numbers lose the vehicle.
    horizontal = np.hypot(c["x"] - s.x_d, c["y"] - s.y_d)
    assert r.lost_at_s is not None or horizontal.max() > 1.0
    assert not m["table3"]["settling_time_s:x"]


# --- paper preset with unbounded torque ---------------------------------------------------------


def test_paper_with_unbounded_torque_flies_but_its_gains_overshoot_in_the_plane(
    paper_cfg, unbounded_cfg, unbounded_flight, metrics_of
):
    """Issue 2 asks for Table 3 with unbounded torque. Measured: no saturation and no divergence; z meets
    every row and all axes settle at the setpoint, but the horizontal step overshoots past 5 %. The
    failing rows are overshoot rows only; this is a documented finding, not a pass."""
    r, c = unbounded_flight
    s = unbounded_cfg.scenario
    assert r.lost_at_s is None and r.nonfinite_ticks == 0
    m = _metrics(unbounded_cfg, c)
    assert all(math.isfinite(v) for row in r.rows for v in row)
    assert m["torque"]["saturated_time_s"] == 0.0
    hover = PlantParams.from_config(paper_cfg).hover_torque()
    early = c["t"] < 0.1
    cmd = np.stack([c[f"tau_cmd{i}"][early] for i in range(1, 5)])
    assert cmd.max() > 100 * hover  # tens of N m at t = 0 against 0.02 N m at hover
    for i in range(1, 5):
        assert np.all(c[f"w{i}"] >= 0.0)
    rows = m["table3"]
    assert rows["settling_time_s:z"] and rows["overshoot_pct:z"] and rows["recovery_time_s:z"]
    failing = {k for k, ok in rows.items() if not ok}
    assert "overshoot_pct:x" in failing
    assert failing <= {"overshoot_pct:x", "overshoot_pct:y"}
    assert m["pass"] is False
    assert m["x"]["overshoot_pct"] > 5.0
    end = c["t"] > c["t"][-1] - 0.5
    for axis, target, start in (("x", s.x_d, s.x0), ("y", s.y_d, s.y0), ("z", s.z_d, s.z0)):
        assert np.max(np.abs(c[axis][end] - target)) <= BAND * abs(target - start), axis
    assert metrics_of(c, s.pulse_time, s.tau_h, s.tau_b)["table3"] == rows


# --- non-finite commands never reach the plant --------------------------------------------------


def test_a_non_finite_command_is_replaced_before_the_plant(consistent_cfg):
    """The compiled flight loop's gate: a tick whose command is not finite (here: a NaN setpoint for
    that tick, the controller's state put back afterwards) hands the plant the last good command."""
    from vfc.core.entry import ARGS, FLY_ROWS, flight_arrays, fly
    from vfc.core.layout import ROW_EULER_D, ROW_TAU_CMD, S_BAD, S_LOST_AT, SP_POS
    from vfc.sim import load_vehicle

    bad_ticks = {100: math.nan, 101: math.inf, 102: -math.inf, 250: math.nan}
    dt, steps = consistent_cfg.sim.dt, 500
    a = flight_arrays(1, steps + 1)
    load_vehicle(a, 0, consistent_cfg)
    args = [a[k] for k in ARGS]
    nav = a["sps"][0, 0]
    for k in range(steps + 1):
        if k in bad_ticks:
            good_sp, good_c = nav.copy(), a["cs"].copy()
            nav[SP_POS] = bad_ticks[k]
            fly(k, k + 1, 0, steps, dt, FLY_ROWS, *args)
            nav[:], a["cs"][:] = good_sp, good_c
        else:
            fly(k, k + 1, 0, steps, dt, FLY_ROWS, *args)
    rows = a["out"][0, :, :ROW_EULER_D]  # (the telemetry columns)
    cmd = rows[:, ROW_TAU_CMD : ROW_TAU_CMD + 4]  # the command handed to the plant
    assert a["st"][0, S_BAD] == len(bad_ticks)
    assert math.isnan(a["st"][0, S_LOST_AT])
    assert np.isfinite(rows).all()
    # the replacement is the last good command
    assert (cmd[100] == cmd[99]).all() and (cmd[101] == cmd[99]).all() and (cmd[102] == cmd[99]).all()
    assert (cmd[250] == cmd[249]).all()
    assert not (cmd[99] == cmd[98]).all() and not (cmd[103] == cmd[99]).all()  # (the others are fresh)


def test_the_printed_rotor_inertia_is_what_makes_the_unbounded_paper_overshoot(
    unbounded_cfg, unbounded_flight
):
    """PAPER-NOTES 10: j_r = 2.3e-3 (larger than J_z) makes rotors that lag the attitude loop. With the
    exponent typo fixed (2.3e-5) and everything else as printed, the horizontal overshoot shrinks a lot."""
    _, c = unbounded_flight
    fixed = _with(unbounded_cfg, VEH_JR=2.3e-5)
    r = simulate(fixed)
    m_fixed = _metrics(fixed, _columns(r))
    m_printed = _metrics(unbounded_cfg, c)
    assert r.lost_at_s is None
    for axis in ("x", "y"):
        assert m_fixed[axis]["overshoot_pct"] < 0.5 * m_printed[axis]["overshoot_pct"], axis
