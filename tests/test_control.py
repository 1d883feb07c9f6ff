"""The control math: odd roots, the NFTSM lambda (both forms), the position law and its inversion, the
attitude law against the plant it inverts, allocation with torque priority, the rotor loop, the filters,
and the whole cascade at the hover equilibrium."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from paper_math import euler_W, paper_R

from vfc import config
from vfc.control.allocation import Allocation, allocate
from vfc.control.attitude import AttitudeGains, attitude_law
from vfc.control.cascade import Cascade, Gains
from vfc.control.filters import first_order, second_order
from vfc.control.nftsm import Axis, Lambda, nftsm, reaching_law, sat_unit, sig, surface
from vfc.control.position import PositionGains, invert_thrust, position_law
from vfc.control.rotor import RotorGains, rotor_law
from vfc.control.setpoint import Setpoint
from vfc.numeric import wrap_pi
from vfc.plant.dynamics import Plant, PlantParams
from vfc.plant.mixer import mix
from vfc.plant.state import Disturbance, State

E3 = np.array([0.0, 0.0, 1.0])


# --- odd roots (PAPER-NOTES 2) ------------------------------------------------------------------


def test_odd_roots_of_negative_numbers_are_real():
    assert sig(-8.0, 1.0 / 3.0) == pytest.approx(-2.0, rel=1e-12)
    assert sig(8.0, 1.0 / 3.0) == pytest.approx(2.0, rel=1e-12)
    assert sig(-32.0, 3.0 / 5.0) == pytest.approx(-8.0, rel=1e-12)  # (-32)^(3/5) = ((-32)^(1/5))^3
    assert sig(0.0, 0.6) == 0.0
    for x in (-8.0, -0.5, -1e-9):
        assert isinstance(sig(x, 0.6), float)  # never complex, as (-8) ** 0.6 would be
    assert isinstance((-8.0) ** 0.6, complex)  # the trap sig avoids


@given(st.floats(min_value=-1e6, max_value=1e6), st.sampled_from([1 / 3, 3 / 5, 0.6, 5 / 7]))
def test_sig_is_odd_monotone_and_the_real_root(x, p):
    y = sig(x, p)
    assert isinstance(y, float)
    assert sig(-x, p) == -y
    assert y * x >= 0.0
    assert abs(y) == pytest.approx(abs(x) ** p, rel=1e-12)
    assert sig(x + 1.0, p) >= y


def test_negative_errors_go_through_the_whole_law_as_real_numbers():
    lam = Lambda.make(1.0, 1, 3, 0.01, "scaled")  # lambda(e) = e^(1/3) for |e| >= e_s
    assert lam.value(-8.0) == pytest.approx(-2.0, rel=1e-12)
    s = surface(-8.0, -1.0, 2.0, lam)
    assert s == pytest.approx(-1.0 - 16.0 - 2.0, rel=1e-12)
    v = reaching_law(-8.0, -1.0, s, 2.0, 3.0, 1.0, 0.6, lam)
    assert isinstance(v, float) and math.isfinite(v)
    expected = -3.0 * s + abs(s) ** 0.6 + 2.0 - lam.slope(-8.0) * -1.0  # -xi sig(s)^mu with s < 0
    assert v == pytest.approx(expected, rel=1e-12)


# --- lambda(e): continuity and slope at e_s (PAPER-NOTES 1) -------------------------------------

ES = 0.01


def _just_inside(e: float) -> float:
    return e * (1.0 - 1e-12)


@pytest.mark.parametrize("beta", [0.5, 1.0, 2.0])
def test_scaled_lambda_is_continuous_and_c1_at_es(beta):
    lam = Lambda.make(beta, 3, 5, ES, "scaled")
    for edge in (ES, -ES):
        inside, outside = _just_inside(edge), edge
        assert lam.value(inside) == pytest.approx(lam.value(outside), rel=1e-9)
        assert lam.slope(inside) == pytest.approx(lam.slope(outside), rel=1e-9)
    assert lam.value(ES) == pytest.approx(beta * ES**0.6, rel=1e-12)


def test_printed_lambda_is_not_continuous_at_es_when_beta_is_half():
    """The finding of PAPER-NOTES 1: with k1, k2 as printed the inner branch meets e_s^(m/n), not
    beta e_s^(m/n); for the attitude loop's beta = 0.5 both value and slope jump by a factor 2."""
    lam = Lambda.make(0.5, 3, 5, ES, "paper")
    v_in, v_out = lam.value(_just_inside(ES)), lam.value(ES)
    d_in, d_out = lam.slope(_just_inside(ES)), lam.slope(ES)
    assert v_in == pytest.approx(ES**0.6, rel=1e-9)
    assert v_out == pytest.approx(0.5 * ES**0.6, rel=1e-12)
    assert v_in / v_out == pytest.approx(2.0, rel=1e-6)  # a jump, not a kink
    assert d_in / d_out == pytest.approx(2.0, rel=1e-6)  # and not C1 either
    # ... while the printed constants are right for beta = 1, where both forms coincide.
    one = Lambda.make(1.0, 3, 5, ES, "paper")
    assert one.value(_just_inside(ES)) == pytest.approx(one.value(ES), rel=1e-9)
    assert one.slope(_just_inside(ES)) == pytest.approx(one.slope(ES), rel=1e-9)


@given(st.floats(min_value=-0.2, max_value=0.2), st.sampled_from([0.5, 1.0]))
def test_scaled_lambda_is_odd_lipschitz_and_its_slope_is_its_derivative(e, beta):
    lam = Lambda.make(beta, 3, 5, ES, "scaled")
    assert lam.value(-e) == -lam.value(e)
    assert lam.slope(-e) == lam.slope(e)
    bound = lam.slope(0.0)  # nonsingular: the slope is largest (and finite) at e = 0
    assert math.isfinite(bound)
    assert lam.slope(e) <= bound * (1.0 + 1e-12)
    h = 1e-7
    assert abs(lam.value(e + h) - lam.value(e)) <= bound * h * (1.0 + 1e-6)  # no jump anywhere
    assume(abs(abs(e) - ES) > 2 * h and abs(e) > 2 * h)
    numeric = (lam.value(e + h) - lam.value(e - h)) / (2 * h)
    assert numeric == pytest.approx(lam.slope(e), rel=1e-5, abs=1e-6)


@given(
    st.floats(min_value=-0.5, max_value=0.5),
    st.floats(min_value=-5.0, max_value=5.0),
    st.sampled_from(["paper", "scaled"]),
    st.sampled_from([0.5, 1.0]),
)
def test_fused_nftsm_agrees_with_surface_and_reaching_law(e, de, form, beta):
    axis = Axis.make(8.0, beta, 10.0, 1.0, 1.0, 3, 5, 0.6, ES, form)
    lam = Lambda.make(beta, 3, 5, ES, form)
    s, v = nftsm(e, de, axis.packed(), 0)
    s_ref = surface(e, de, 8.0, lam)
    assert s == pytest.approx(s_ref, rel=1e-12, abs=1e-15)
    assert v == pytest.approx(reaching_law(e, de, s_ref, 8.0, 10.0, 1.0, 0.6, lam), rel=1e-12, abs=1e-12)


def test_lambda_rejects_an_unknown_form():
    with pytest.raises(ValueError, match="scaled"):
        Lambda.make(0.5, 3, 5, ES, "printed")


@given(st.floats(min_value=-1e3, max_value=1e3), st.sampled_from([0.0, 0.01, 1.0]))
def test_sat_unit_is_sign_or_boundary_layer_and_never_exceeds_one(x, width):
    y = sat_unit(x, width)
    assert -1.0 <= y <= 1.0
    assert y * x >= 0.0
    if width == 0.0:
        assert y == (x > 0) - (x < 0)
    elif abs(x) <= width:
        assert y == pytest.approx(x / width)
    else:
        assert abs(y) == 1.0


# --- position loop and thrust inversion ------------------------------------------------------------


@pytest.fixture(scope="module", params=["paper", "consistent"])
def cfg(request, paper_cfg, consistent_cfg):
    return {"paper": paper_cfg, "consistent": consistent_cfg}[request.param]


@given(st.floats(min_value=-math.pi, max_value=math.pi))
def test_zero_error_commands_hover_thrust_and_zero_tilt(consistent_cfg, yaw):
    g = PositionGains.from_config(consistent_cfg)
    v = consistent_cfg.vehicle
    here = (0.5, 0.8, 1.0)
    u1, s1 = position_law(
        here, (0.0, 0.0, 0.0), here, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), g.packed(), 0
    )
    assert s1 == (0.0, 0.0, 0.0)
    assert u1 == pytest.approx((0.0, 0.0, v.gravity), abs=1e-12)
    thrust, roll_d, pitch_d, limited = invert_thrust(u1, yaw, g.packed(), 0)
    assert thrust == pytest.approx(v.mass * v.gravity, rel=1e-12)
    assert (roll_d, pitch_d) == pytest.approx((0.0, 0.0), abs=1e-12)
    assert not limited


@settings(max_examples=50)
@given(
    st.lists(st.floats(min_value=-3.0, max_value=3.0), min_size=3, max_size=3),
    st.lists(st.floats(min_value=-2.0, max_value=2.0), min_size=3, max_size=3),
    st.lists(st.floats(min_value=-1.0, max_value=1.0), min_size=3, max_size=3),
    st.lists(st.floats(min_value=-2.0, max_value=2.0), min_size=3, max_size=3),
)
def test_position_law_is_the_papers_u1(cfg, err, vel, acc_d, d_hat):
    """u_1,i = -gamma s - xi s^mu + P_d'' - f_1 - d_hat - alpha e' - lambda-dot, f1 = -g e_z - C_d/m |V| V."""
    g = PositionGains.from_config(cfg)
    c, v = cfg.position, cfg.vehicle
    pos_d = (0.5, 0.8, 1.0)
    vel_d = (0.1, -0.2, 0.3)
    pos = tuple(a + b for a, b in zip(pos_d, err))
    u1, s1 = position_law(pos, tuple(vel), pos_d, vel_d, tuple(acc_d), tuple(d_hat), g.packed(), 0)
    speed = math.sqrt(sum(x * x for x in vel))
    axes = (
        (c.alpha_x, c.beta_x, c.gamma_x, c.xi_x),
        (c.alpha_y, c.beta_y, c.gamma_y, c.xi_y),
        (c.alpha_z, c.beta_z, c.gamma_z, c.xi_z),
    )
    for i, (alpha, beta, gamma, xi) in enumerate(axes):
        lam = Lambda.make(beta, c.m, c.n, c.es, cfg.control.lambda_form)
        e, de = pos[i] - pos_d[i], vel[i] - vel_d[i]
        s = de + alpha * e + lam.value(e)
        f1 = -v.cd / v.mass * speed * vel[i] - (v.gravity if i == 2 else 0.0)
        u = -gamma * s - xi * sig(s, c.mu) + acc_d[i] - f1 - d_hat[i] - alpha * de - lam.slope(e) * de
        assert s1[i] == pytest.approx(s, rel=1e-9, abs=1e-12)
        assert u1[i] == pytest.approx(u, rel=1e-9, abs=1e-9)


@pytest.mark.parametrize("axis", [0, 1, 2])
@pytest.mark.parametrize("offset", [-0.5, -0.005, 0.005, 0.5])  # both lambda branches
def test_position_law_pushes_back_towards_the_setpoint(consistent_cfg, axis, offset):
    g = PositionGains.from_config(consistent_cfg)
    pos_d = (0.0, 0.0, 1.0)
    pos = list(pos_d)
    pos[axis] += offset
    zero = (0.0, 0.0, 0.0)
    u1, _ = position_law(tuple(pos), zero, pos_d, zero, zero, zero, g.packed(), 0)
    hover = np.array([0.0, 0.0, consistent_cfg.vehicle.gravity])
    assert (np.array(u1) - hover)[axis] * offset < 0.0


@settings(max_examples=200)
@given(
    st.floats(min_value=-40.0, max_value=40.0),
    st.floats(min_value=-40.0, max_value=40.0),
    st.floats(min_value=-40.0, max_value=40.0),
    st.floats(min_value=-math.pi, max_value=math.pi),
)
def test_thrust_inversion_reproduces_u1_or_limits_it_without_turning_it(ux, uy, uz, yaw):
    cfg = config.build({})
    g = PositionGains.from_config(cfg)
    c, m = cfg.position, cfg.vehicle.mass
    thrust, roll_d, pitch_d, limited = invert_thrust((ux, uy, uz), yaw, g.packed(), 0)
    a = thrust / m * paper_R(roll_d, pitch_d, yaw) @ E3  # what the vehicle will get at that attitude
    tilt = math.acos(max(-1.0, min(1.0, a[2] / np.linalg.norm(a))))
    assert tilt <= c.tilt_max + 1e-9
    assert np.linalg.norm(a) <= c.acc_max * (1 + 1e-9)
    assert a[2] >= c.az_min * (1 - 1e-9)  # the vertical floor
    h_req, h_got = np.array([ux, uy]), a[:2]
    assert abs(h_req[0] * h_got[1] - h_req[1] * h_got[0]) <= 1e-9 * (1 + np.linalg.norm(h_req) ** 2)
    assert h_req @ h_got >= -1e-12  # the horizontal request is scaled, never turned
    within = (
        uz >= c.az_min
        and math.hypot(ux, uy) <= uz * math.tan(c.tilt_max)
        and math.sqrt(ux * ux + uy * uy + uz * uz) <= c.acc_max
    )
    if within:
        np.testing.assert_allclose(a, (ux, uy, uz), rtol=1e-9, atol=1e-9)
        assert not limited
    else:
        assert limited


def test_inversion_signs_follow_enu_flu():
    """A request east (+x) at yaw 0 is a positive pitch; north (+y) a negative roll (ENU/FLU, ZYX)."""
    cfg = config.build({})
    g = PositionGains.from_config(cfg)
    _, roll_d, pitch_d, _ = invert_thrust((2.0, 0.0, 9.8), 0.0, g.packed(), 0)
    assert pitch_d > 0.0 and roll_d == pytest.approx(0.0, abs=1e-12)
    _, roll_d, pitch_d, _ = invert_thrust((0.0, 2.0, 9.8), 0.0, g.packed(), 0)
    assert roll_d < 0.0 and pitch_d == pytest.approx(0.0, abs=1e-12)


# --- attitude loop, checked against the plant it inverts ---------------------------------------


def _attitude_v(cfg, e, de, d_hat):
    """The paper's v_i = -gamma s - xi s^mu + Phi_d'' - d_hat - alpha e' - lambda-dot (without Phi_d'')."""
    a = cfg.attitude
    rows = (
        (a.alpha_roll, a.beta_roll, a.gamma_roll, a.xi_roll),
        (a.alpha_pitch, a.beta_pitch, a.gamma_pitch, a.xi_pitch),
        (a.alpha_yaw, a.beta_yaw, a.gamma_yaw, a.xi_yaw),
    )
    out = []
    for i, (alpha, beta, gamma, xi) in enumerate(rows):
        lam = Lambda.make(beta, a.m, a.n, a.es, cfg.control.lambda_form)
        s = de[i] + alpha * e[i] + lam.value(e[i])
        out.append(-gamma * s - xi * sig(s, a.mu) - d_hat[i] - alpha * de[i] - lam.slope(e[i]) * de[i])
    return np.array(out)


@settings(max_examples=30, deadline=None)
@given(
    st.lists(st.floats(min_value=-0.5, max_value=0.5), min_size=3, max_size=3),
    st.lists(st.floats(min_value=-2.0, max_value=2.0), min_size=3, max_size=3),
    st.lists(st.floats(min_value=-0.3, max_value=0.3), min_size=3, max_size=3),
    st.lists(st.floats(min_value=60.0, max_value=120.0), min_size=4, max_size=4),
    st.sampled_from(["body", "euler"]),
)
def test_attitude_torque_gives_the_plant_the_acceleration_the_law_designs(
    consistent_cfg, euler, rate, ref_off, w, kinematics
):
    """Apply tau_a to the real plant: the Euler-angle acceleration (exact form) or Omega' (body form,
    Phi' = Omega as printed) must equal the reaching law's v plus the reference acceleration."""
    cfg = config.with_value(consistent_cfg, "ATT_KINEMATICS", kinematics)
    cfg = config.with_value(cfg, "SCN_TAU_H", 10.0)
    cfg = config.with_value(cfg, "SCN_GROUND", False)
    g = AttitudeGains.from_config(cfg)
    p = PlantParams.from_config(cfg)
    ref = tuple(a + b for a, b in zip(euler, ref_off))
    dref, ddref, d_hat = (0.2, -0.1, 0.05), (1.0, -2.0, 0.5), (0.3, -0.2, 0.1)
    tau_a, _ = attitude_law(tuple(euler), tuple(rate), tuple(w), ref, dref, ddref, d_hat, g.packed(), 0)
    # The rotors' own torque is M w^2; a body-torque disturbance makes up the rest of tau_a.
    rotor_torque = mix(tuple(x * x for x in w), p.b, p.arm, p.km)[1:]
    extra = Disturbance(torque_body_nm=tuple(t - r for t, r in zip(tau_a, rotor_torque)))
    hold = [p.km * x * x + p.cv * x for x in w]
    start = State((0.0, 0.0, 5.0), (0.0, 0.0, 0.0), tuple(euler), tuple(rate), tuple(w))

    def euler_rates(x):
        return euler_W(x[6], x[7]) @ np.array(x[9:12])

    measured = []
    for h in (1e-6, 2e-6):
        plant = Plant(p, start)
        plant.set_disturbance(extra)
        plant.step(hold, h)
        x1 = plant.state().to_vector()
        if kinematics == "euler":
            measured.append((euler_rates(x1) - euler_rates(start.to_vector())) / h)
        else:
            measured.append((np.array(x1[9:12]) - np.array(rate)) / h)
    acc = 2 * measured[0] - measured[1]
    de = (euler_rates(start.to_vector()) if kinematics == "euler" else np.array(rate)) - dref
    e = np.array(euler) - ref
    expected = _attitude_v(cfg, e, de, d_hat) + ddref
    np.testing.assert_allclose(acc, expected, rtol=1e-4, atol=1e-3)


def test_attitude_law_is_silent_at_zero_error(consistent_cfg):
    for kin in ("body", "euler"):
        g = AttitudeGains.from_config(config.with_value(consistent_cfg, "ATT_KINEMATICS", kin))
        zero = (0.0, 0.0, 0.0)
        w = (87.0,) * 4
        tau_a, s2 = attitude_law((0.0, 0.0, 0.1), zero, w, (0.0, 0.0, 0.1), zero, zero, zero, g.packed(), 0)
        assert tau_a == pytest.approx(zero, abs=1e-15)
        assert s2 == pytest.approx(zero, abs=1e-15)


def test_yaw_error_takes_the_short_way_round(consistent_cfg):
    g = AttitudeGains.from_config(consistent_cfg)
    zero = (0.0, 0.0, 0.0)
    w = (87.0,) * 4
    # At yaw +3.1 asked for -3.1: the short way is +0.083 rad (through pi), so the torque is positive.
    tau_a, _ = attitude_law((0.0, 0.0, 3.1), zero, w, (0.0, 0.0, -3.1), zero, zero, zero, g.packed(), 0)
    assert tau_a[2] > 0.0
    near, _ = attitude_law(
        (0.0, 0.0, 0.0), zero, w, (0.0, 0.0, 2 * math.pi - 6.2), zero, zero, zero, g.packed(), 0
    )
    assert tau_a[2] == pytest.approx(near[2], rel=1e-6)


# --- allocation (inverse mixer with torque priority, PAPER-NOTES 8) -------------------------------


@pytest.fixture(scope="module")
def alloc(consistent_cfg):
    a = Allocation.from_config(consistent_cfg)
    p = PlantParams.from_config(consistent_cfg)
    w_max = allocate(1e4, 0.0, 0.0, 0.0, a.packed(), 0)[0]
    return a, p, w_max


def test_allocation_ceiling_is_a_speed_the_torque_bound_can_hold_and_above_hover(alloc, consistent_cfg):
    a, p, w_max = alloc
    assert allocate(1e4, 0.0, 0.0, 0.0, a.packed(), 0) == (w_max,) * 4
    assert p.km * w_max**2 + p.cv * w_max <= consistent_cfg.scenario.tau_h
    assert w_max > 1.2 * p.hover_speed()


def test_allocation_at_hover_is_four_equal_hover_speeds(alloc):
    a, p, _ = alloc
    w = allocate(p.mass * p.gravity, 0.0, 0.0, 0.0, a.packed(), 0)
    assert w == pytest.approx((p.hover_speed(),) * 4, rel=1e-12)


@given(st.lists(st.floats(min_value=0.05, max_value=0.95), min_size=4, max_size=4))
def test_allocation_inverts_the_mixer_where_feasible(alloc, frac):
    a, p, w_max = alloc
    wsq = [f * w_max**2 for f in frac]
    w = allocate(*mix(tuple(wsq), p.b, p.arm, p.km), a.packed(), 0)
    np.testing.assert_allclose(np.square(w), wsq, rtol=1e-9)


@given(
    st.floats(min_value=-100.0, max_value=100.0),
    st.floats(min_value=-5.0, max_value=5.0),
    st.floats(min_value=-5.0, max_value=5.0),
    st.floats(min_value=-1.0, max_value=1.0),
)
def test_allocation_never_leaves_zero_to_w_max(alloc, thrust, t1, t2, t3):
    a, _, w_max = alloc
    w = allocate(thrust, t1, t2, t3, a.packed(), 0)
    assert all(0.0 <= x <= w_max * (1 + 1e-12) for x in w)
    assert all(math.isfinite(x) for x in w)


@given(
    st.floats(min_value=-0.02, max_value=0.02),
    st.floats(min_value=-0.02, max_value=0.02),
    st.floats(min_value=-1e-3, max_value=1e-3),
)
def test_allocation_keeps_roll_pitch_torque_when_the_collective_saturates(alloc, t1, t2, t3):
    a, p, w_max = alloc
    thrust_max = 4 * p.b * w_max**2
    for thrust in (2.0 * thrust_max, 0.999 * thrust_max, 0.0, -5.0):  # above the top, below zero
        w = allocate(thrust, t1, t2, t3, a.packed(), 0)
        got, r1, r2, r3 = mix(tuple(x * x for x in w), p.b, p.arm, p.km)
        assert r1 == pytest.approx(t1, abs=1e-9)
        assert r2 == pytest.approx(t2, abs=1e-9)
        assert abs(r3) <= abs(t3) + 1e-12 and r3 * t3 >= -1e-18  # yaw is what gives way
        assert got <= thrust_max * (1 + 1e-12)
        if thrust > thrust_max:
            assert got >= 0.5 * thrust_max  # as much collective as roll/pitch leave room for


def test_allocation_scales_roll_and_pitch_together_when_they_alone_do_not_fit(alloc):
    a, p, w_max = alloc
    t1, t2 = 1.0, -0.5  # far beyond what w_max can produce
    w = allocate(p.mass * p.gravity, t1, t2, 0.0, a.packed(), 0)
    _, r1, r2, _ = mix(tuple(x * x for x in w), p.b, p.arm, p.km)
    assert r1 / r2 == pytest.approx(t1 / t2, rel=1e-9)  # the torque direction is kept
    assert r1 > 0.0 and r2 < 0.0
    assert max(w) == pytest.approx(w_max) and min(w) == pytest.approx(0.0, abs=1e-9)


# --- rotor speed loop ---------------------------------------------------------------------------


def test_rotor_law_at_hover_asks_exactly_the_holding_torque(cfg):
    g = RotorGains.from_config(cfg)
    p = PlantParams.from_config(cfg)
    w = p.hover_speed()
    tau, integ, z = rotor_law(w, w, 0.0, 0.0, 0.0, g.packed(), 0, 0.001)
    assert tau == pytest.approx(p.hover_torque(), rel=1e-12)
    assert (integ, z) == (0.0, 0.0)


def test_rotor_law_speeds_up_a_slow_rotor_and_slows_a_fast_one(consistent_cfg):
    g = RotorGains.from_config(consistent_cfg)
    p = PlantParams.from_config(consistent_cfg)
    w = p.hover_speed()
    slow, _, _ = rotor_law(w - 5.0, w, 0.0, 0.0, 0.0, g.packed(), 0, 0.001)
    fast, _, _ = rotor_law(w + 5.0, w, 0.0, 0.0, 0.0, g.packed(), 0, 0.001)
    assert slow > p.km * (w - 5) ** 2 + p.cv * (w - 5)
    assert fast < p.km * (w + 5) ** 2 + p.cv * (w + 5)


def test_antiwindup_stops_the_integral_while_saturated_in_the_asked_direction(consistent_cfg):
    on = RotorGains.from_config(consistent_cfg)
    off = RotorGains.from_config(config.with_value(consistent_cfg, "CTL_ANTIWINDUP", False))
    w, w_d = 20.0, 190.0  # far too slow: the law asks more than tau_h
    tau, integ_on, _ = rotor_law(w, w_d, 0.0, 0.0, 0.0, on.packed(), 0, 0.001)
    assert tau > consistent_cfg.scenario.tau_h
    assert integ_on == 0.0
    _, integ_off, _ = rotor_law(w, w_d, 0.0, 0.0, 0.0, off.packed(), 0, 0.001)
    assert integ_off == pytest.approx((w - w_d) * 0.001)


def _fly_rotors(cfg, w_d: float, seconds: float):
    """The rotor loop alone on the real rotor dynamics (vehicle on the ground, below hover thrust)."""
    p = PlantParams.from_config(cfg)
    g = RotorGains.from_config(cfg)
    w0 = p.hover_speed()
    plant = Plant(p, State((0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (w0,) * 4))
    integ, z = [0.0] * 4, [0.0] * 4
    applied = []
    for _ in range(round(seconds / 0.001)):
        w = plant.state().rotor_rads
        tau = [0.0] * 4
        for i in range(4):
            tau[i], integ[i], z[i] = rotor_law(w[i], w_d, 0.0, integ[i], z[i], g.packed(), 0, 0.001)
        plant.step(tau, 0.001)
        applied.append(plant.tau_applied)
    return p, plant.state().rotor_rads, applied


def test_consistent_rotor_loop_tracks_a_speed_step_within_half_a_second(consistent_cfg):
    _, w, applied = _fly_rotors(consistent_cfg, 70.0, 0.5)
    assert w == pytest.approx((70.0,) * 4, rel=1e-3)
    assert all(0.0 <= t <= 0.1 for row in applied for t in row)


def test_paper_rotor_only_coasts_down_its_torque_bound_holds_it_at_zero(paper_cfg):
    """PAPER-NOTES 10: with j_r = 2.3e-3 and tau_b = 0 the rotor can only coast: the law asks a
    negative torque, sat() applies 0, and the speed follows j_r w' = -k_m w^2 - c_v w (time constant
    ~5 s), far from the 70 rad/s asked after one second."""
    p, w, applied = _fly_rotors(paper_cfg, 70.0, 1.0)
    assert all(t == 0.0 for row in applied for t in row)
    # The coast-down, solved exactly: w(t) = c w0 / ((km w0 + c) e^(c t / jr) - km w0), c = c_v.
    w0, km, cv, jr = p.hover_speed(), p.km, p.cv, p.jr
    coast = cv * w0 / ((km * w0 + cv) * math.exp(cv * 1.0 / jr) - km * w0)
    assert w == pytest.approx((coast,) * 4, rel=1e-6)
    assert min(w) > 75.0


# --- filters ------------------------------------------------------------------------------------


def test_first_order_filter_is_the_exact_exponential():
    x, tau, dt = 0.0, 0.005, 0.001
    k = 1.0 - math.exp(-dt / tau)  # the discretisation constant for a held target
    for _ in range(10):
        x, _ = first_order(x, 1.0, tau, k)
    assert x == pytest.approx(1.0 - math.exp(-10 * dt / tau), rel=1e-12)
    _, rate = first_order(0.25, 1.0, tau, k)
    assert rate == pytest.approx(0.75 / tau)


def test_second_order_command_filter_settles_without_overshoot_when_critically_damped():
    x, v, wn = 0.0, 0.0, 50.0
    peak = 0.0
    for _ in range(400):  # 0.4 s = 20 / wn
        x, v, a = second_order(x, v, 0.3, wn, 1.0, 0.001)
        peak = max(peak, x)
    assert x == pytest.approx(0.3, rel=1e-6)
    assert peak <= 0.3 * (1 + 1e-6)
    assert v == pytest.approx(0.0, abs=1e-4) and a == pytest.approx(0.0, abs=1e-2)


@given(st.floats(min_value=-100.0, max_value=100.0))
def test_wrap_pi_stays_in_range_and_keeps_the_angle(a):
    w = wrap_pi(a)
    assert -math.pi <= w < math.pi
    assert math.cos(w) == pytest.approx(math.cos(a), abs=1e-9)
    assert math.sin(w) == pytest.approx(math.sin(a), abs=1e-9)


# --- the cascade at the hover equilibrium -------------------------------------------------------


def test_cascade_at_zero_error_asks_hover_thrust_equal_rotors_and_the_holding_torque(cfg):
    p = PlantParams.from_config(cfg)
    w = p.hover_speed()
    x = tuple(State((0.5, 0.8, 1.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.1), (0.0, 0.0, 0.0), (w,) * 4).to_vector())
    ctrl = Cascade(Gains.from_config(cfg), x)
    for _ in range(100):
        tau = ctrl.update(x, Setpoint((0.5, 0.8, 1.0), 0.1), 0.001)
        assert tau == pytest.approx((p.hover_torque(),) * 4, rel=1e-9)
    assert ctrl.thrust == pytest.approx(p.mass * p.gravity, rel=1e-12)
    assert ctrl.w_d == pytest.approx((w,) * 4, rel=1e-12)
