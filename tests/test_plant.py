"""The plant against the paper's equations: mixer, rotation matrix, translational/rotational/rotor
dynamics (checked by differencing real RK4 steps, so any integrator layout passes), saturation, rotors
that never reverse, ground contact, and the divergence guard."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from paper_math import euler_W, paper_R

from vfc import config
from vfc.plant.dynamics import Plant, PlantParams
from vfc.plant.mixer import mix, unmix
from vfc.plant.state import Disturbance, State

angles = st.floats(min_value=-1.2, max_value=1.2)


def paper_M(p: PlantParams) -> np.ndarray:
    """The mixing matrix as printed: [T, tau_1a, tau_2a, tau_3a] = M w^2."""
    b, lb, km = p.b, p.arm * p.b, p.km
    return np.array([[b, b, b, b], [0, -lb, 0, lb], [-lb, 0, lb, 0], [-km, km, -km, km]])


def params(cfg, **over) -> PlantParams:
    for name, value in over.items():
        cfg = config.with_value(cfg, name, value)
    return PlantParams.from_config(cfg)


def holding_torque(p: PlantParams, w: float) -> float:
    """Motor torque that keeps a rotor at speed w: k_m w^2 + c_v w."""
    return p.km * w * w + p.cv * w


def rates(p: PlantParams, start: State, tau, h: float, dist: Disturbance | None = None) -> np.ndarray:
    """State derivative at `start`, measured from real plant steps of h and 2h (Richardson: O(h^2))."""
    x0 = np.array(start.to_vector())
    diffs = []
    for dt in (h, 2.0 * h):
        plant = Plant(p, start)
        if dist is not None:
            plant.set_disturbance(dist)
        plant.step(tau, dt)
        diffs.append((np.array(plant.state().to_vector()) - x0) / dt)
    return 2.0 * diffs[0] - diffs[1]


# --- mixer -------------------------------------------------------------------------------------------


@given(st.lists(st.floats(min_value=0.0, max_value=5e4), min_size=4, max_size=4))
def test_mixer_is_the_papers_matrix_and_unmix_inverts_it(wsq):
    p = PlantParams.from_config(config.build({}))
    out = mix(tuple(wsq), p.b, p.arm, p.km)
    np.testing.assert_allclose(out, paper_M(p) @ np.array(wsq), rtol=1e-12, atol=1e-15)
    back = unmix(*out, p.b, p.arm, p.km)
    np.testing.assert_allclose(back, wsq, rtol=1e-9, atol=1e-6)


@given(
    st.floats(min_value=0.0, max_value=30.0),
    st.floats(min_value=-0.5, max_value=0.5),
    st.floats(min_value=-0.5, max_value=0.5),
    st.floats(min_value=-0.05, max_value=0.05),
)
def test_unmix_then_mix_returns_thrust_and_torques(thrust, t1, t2, t3):
    p = PlantParams.from_config(config.build({}))
    np.testing.assert_allclose(
        mix(unmix(thrust, t1, t2, t3, p.b, p.arm, p.km), p.b, p.arm, p.km),
        (thrust, t1, t2, t3),
        rtol=1e-9,
        atol=1e-12,
    )


def test_hover_numbers_of_paper_notes_11(paper_cfg):
    p = PlantParams.from_config(paper_cfg)
    w = p.hover_speed()
    assert w == pytest.approx(87.15, abs=0.01)
    assert p.b * w * w == pytest.approx(1.60, abs=0.005)
    assert mix((w * w,) * 4, p.b, p.arm, p.km)[0] == pytest.approx(p.mass * p.gravity, rel=1e-12)
    assert p.hover_torque() == pytest.approx(0.0211, abs=1e-4)
    assert p.hover_torque() == pytest.approx(holding_torque(p, w), rel=1e-12)


# --- rotation matrix and the equations of motion ------------------------------------------------


@given(angles, angles, st.floats(min_value=-math.pi, max_value=math.pi))
def test_papers_rotation_matrix_is_orthonormal(phi, theta, psi):
    R = paper_R(phi, theta, psi)
    np.testing.assert_allclose(R @ R.T, np.eye(3), atol=1e-12)
    assert np.linalg.det(R) == pytest.approx(1.0, abs=1e-12)


@settings(max_examples=40, deadline=None)
@given(
    angles,
    angles,
    st.floats(min_value=-math.pi, max_value=math.pi),
    st.lists(st.floats(min_value=40.0, max_value=140.0), min_size=4, max_size=4),
)
def test_translational_acceleration_is_thrust_along_R_e3_minus_gravity(consistent_cfg, phi, theta, psi, w):
    """At zero velocity (no drag) V' = T/m R e3 - g e3 with T = b sum w_i^2 (paper, translational)."""
    p = params(consistent_cfg, SCN_TAU_H=10.0, SCN_TAU_B=-10.0, SCN_GROUND=False)
    start = State((0.0, 0.0, 5.0), (0.0, 0.0, 0.0), (phi, theta, psi), (0.0, 0.0, 0.0), tuple(w))
    xdot = rates(p, start, [holding_torque(p, wi) for wi in w], 1e-6)
    thrust = p.b * sum(wi * wi for wi in w)
    expected = thrust / p.mass * paper_R(phi, theta, psi) @ np.array([0.0, 0.0, 1.0]) - [0, 0, p.gravity]
    np.testing.assert_allclose(xdot[3:6], expected, rtol=1e-5, atol=1e-5)
    np.testing.assert_allclose(xdot[12:16], 0.0, atol=1e-6)  # the holding torque holds the rotors


def test_quadratic_drag_opposes_air_relative_velocity(consistent_cfg):
    p = params(consistent_cfg, SCN_GROUND=False)
    w = p.hover_speed()
    v = np.array([3.0, -4.0, 0.0])  # |v| = 5 m/s
    start = State((0.0, 0.0, 5.0), tuple(v), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (w,) * 4)
    acc = rates(p, start, [p.hover_torque()] * 4, 1e-6)[3:6]
    np.testing.assert_allclose(acc, -p.cd / p.mass * 5.0 * v, rtol=1e-4, atol=1e-7)
    # The same air-relative velocity made of ground speed and wind: no drag when moving with the wind.
    calm = rates(p, start, [p.hover_torque()] * 4, 1e-6, Disturbance(wind_enu_mps=tuple(v)))
    np.testing.assert_allclose(calm[3:6], 0.0, atol=1e-7)


@settings(max_examples=30, deadline=None)
@given(
    st.lists(st.floats(min_value=-0.6, max_value=0.6), min_size=2, max_size=2),
    st.lists(st.floats(min_value=-3.0, max_value=3.0), min_size=3, max_size=3),
    st.lists(st.floats(min_value=50.0, max_value=130.0), min_size=4, max_size=4),
)
def test_rotational_dynamics_and_euler_kinematics_follow_the_paper(consistent_cfg, att, omega, w):
    """J Omega' = -Omega x J Omega + sum((-1)^i w_i j_r) Omega x e3 + tau_a, Phi' = W(Phi) Omega."""
    p = params(consistent_cfg, SCN_TAU_H=10.0, SCN_TAU_B=-10.0, SCN_GROUND=False)
    phi, theta = att
    start = State((0.0, 0.0, 5.0), (0.0, 0.0, 0.0), (phi, theta, 0.3), tuple(omega), tuple(w))
    xdot = rates(p, start, [holding_torque(p, wi) for wi in w], 1e-6)
    J = np.diag([p.jx, p.jy, p.jz])
    Om = np.array(omega)
    tau_a = paper_M(p)[1:] @ np.square(w)
    gyro = sum((-1) ** i * w[i - 1] * p.jr for i in range(1, 5)) * np.cross(Om, [0.0, 0.0, 1.0])
    expected = np.linalg.solve(J, -np.cross(Om, J @ Om) + gyro + tau_a)
    np.testing.assert_allclose(xdot[9:12], expected, rtol=1e-5, atol=1e-3)
    np.testing.assert_allclose(xdot[6:9], euler_W(phi, theta) @ Om, rtol=1e-5, atol=1e-6)


def test_gyroscopic_term_has_the_papers_sign(consistent_cfg):
    """Only rotors 2 and 4 spinning faster (same speed): zero net rotor torque, so the only torque on
    a pitching vehicle is the gyroscopic one, (w2 + w4 - w1 - w3) j_r Omega x e3."""
    p = params(consistent_cfg, SCN_TAU_H=10.0, SCN_GROUND=False)
    w = (80.0, 100.0, 80.0, 100.0)
    q = 2.0
    start = State((0.0, 0.0, 5.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (0.0, q, 0.0), w)
    dp = rates(p, start, [holding_torque(p, wi) for wi in w], 1e-6)[9]
    expected = (w[1] + w[3] - w[0] - w[2]) * p.jr * q / p.jx  # (Omega x e3)_x = q
    assert dp == pytest.approx(expected, rel=1e-4)
    assert dp > 0.0


@pytest.mark.parametrize("tau", [0.0, 0.01, 0.05, 0.1])
def test_rotor_dynamics_with_saturation(consistent_cfg, tau):
    """j_r w' = sat(tau) - k_m w^2 - c_v w + d_i, with a rotor torque disturbance d_i."""
    p = params(consistent_cfg, SCN_GROUND=False)
    w = (60.0, 80.0, 100.0, 120.0)
    d = (0.001, -0.002, 0.0, 0.003)
    start = State((0.0, 0.0, 5.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), w)
    # commanded above tau_h: sat() applies tau_h
    wdot = rates(p, start, [tau + 1.0] * 4, 1e-6, Disturbance(rotor_torque_nm=d))[12:16]
    expected = [(p.tau_h - holding_torque(p, wi) + di) / p.jr for wi, di in zip(w, d)]
    np.testing.assert_allclose(wdot, expected, rtol=1e-4)
    wdot = rates(p, start, [tau] * 4, 1e-6)[12:16]
    np.testing.assert_allclose(wdot, [(tau - holding_torque(p, wi)) / p.jr for wi in w], rtol=1e-4)


def test_open_loop_hover_is_an_equilibrium(paper_cfg, consistent_cfg):
    for cfg in (paper_cfg, consistent_cfg):
        p = params(cfg, SCN_GROUND=False)
        w = p.hover_speed()
        start = State((0.5, 0.8, 1.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.1), (0.0, 0.0, 0.0), (w,) * 4)
        plant = Plant(p, start)
        for _ in range(1000):
            plant.step([p.hover_torque()] * 4, 0.001)
        np.testing.assert_allclose(plant.state().to_vector(), start.to_vector(), atol=1e-9)
        assert plant.t == pytest.approx(1.0)


# --- saturation and one-way rotors --------------------------------------------------------------


torques = st.one_of(st.floats(-1e6, 1e6), st.sampled_from([math.inf, -math.inf]))


@given(st.lists(torques, min_size=4, max_size=4))
def test_applied_torque_is_the_commanded_one_clipped_to_the_bounds(consistent_cfg, cmd):
    p = PlantParams.from_config(consistent_cfg)
    w = p.hover_speed()
    plant = Plant(p, State((0.0, 0.0, 1.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (w,) * 4))
    plant.step(cmd, 0.001)
    assert plant.tau_applied == tuple(min(max(c, p.tau_b), p.tau_h) for c in cmd)
    assert all(p.tau_b <= t <= p.tau_h for t in plant.tau_applied)


def test_rotors_never_reverse_under_full_reverse_torque(consistent_cfg):
    p = params(consistent_cfg, SCN_TAU_B=-1.0, SCN_GROUND=False)
    w = p.hover_speed()
    plant = Plant(p, State((0.0, 0.0, 50.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (w,) * 4))
    speeds = []
    for _ in range(500):
        plant.step([-1.0] * 4, 0.001)
        speeds.append(plant.state().rotor_rads)
    assert min(min(s) for s in speeds) >= 0.0
    assert max(plant.state().rotor_rads) == 0.0  # it did brake all the way down
    assert plant.lost_at is None


# --- ground contact -----------------------------------------------------------------------------


@pytest.mark.parametrize("tau", [0.0, 0.01, 0.02])  # zero, half and just under the hover torque
def test_ground_holds_a_vehicle_with_too_little_thrust(consistent_cfg, tau):
    p = PlantParams.from_config(consistent_cfg)
    assert tau < p.hover_torque()
    w = p.hover_speed()
    plant = Plant(p, State((0.2, -0.3, 0.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.4), (0.0, 0.0, 0.0), (w,) * 4))
    lowest = 0.0
    for _ in range(3000):  # 3 s
        plant.step([tau] * 4, 0.001)
        lowest = min(lowest, plant.state().pos_enu_m[2])
    s = plant.state()
    assert lowest == 0.0  # never below the ground, not even for one step
    assert s.pos_enu_m == (0.2, -0.3, 0.0)  # did not slide either
    assert s.vel_enu_mps == (0.0, 0.0, 0.0)
    assert s.euler_rad[:2] == (0.0, 0.0)
    assert plant.on_ground
    assert max(s.rotor_rads) < w  # the rotors did spin down below hover


def test_vehicle_lifts_off_with_enough_thrust(consistent_cfg):
    p = PlantParams.from_config(consistent_cfg)
    w = p.hover_speed()
    plant = Plant(p, State((0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (w,) * 4))
    tau = 1.5 * p.hover_torque()
    assert tau < p.tau_h
    heights = []
    for _ in range(1000):
        plant.step([tau] * 4, 0.001)
        heights.append(plant.state().pos_enu_m[2])
    assert heights[-1] > 0.1
    assert all(b >= a for a, b in itertools.pairwise(heights))  # straight up, never back down
    assert not plant.on_ground
    assert plant.state().euler_rad == pytest.approx((0.0, 0.0, 0.0), abs=1e-12)  # equal rotors: level


def test_without_ground_contact_the_vehicle_falls_through_z0(consistent_cfg):
    p = params(consistent_cfg, SCN_GROUND=False)
    plant = Plant(p, State((0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (0.0,) * 4))
    for _ in range(500):
        plant.step([0.0] * 4, 0.001)
    z = plant.state().pos_enu_m[2]
    assert z == pytest.approx(-0.5 * p.gravity * 0.5**2, rel=1e-2)  # free fall (drag is tiny)


# --- divergence and non-finite values -----------------------------------------------------------


def test_a_diverging_plant_freezes_its_last_finite_state_and_reports_when(consistent_cfg):
    p = params(consistent_cfg, SCN_GROUND=False)
    w = p.hover_speed()
    plant = Plant(p, State((0.0, 0.0, 1.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (w,) * 4))
    for _ in range(10):
        plant.step([p.hover_torque()] * 4, 0.001)
    # A body torque of 1e6 N m on 1e-4 kg m^2 inertia: Omega' = 1e10 rad/s^2.
    plant.set_disturbance(Disturbance(torque_body_nm=(1e6, 0.0, 0.0)))
    for _ in range(200):
        plant.step([p.hover_torque()] * 4, 0.001)
    assert plant.lost_at is not None
    assert 0.01 <= plant.lost_at < 0.21
    frozen = plant.state().to_vector()
    assert all(math.isfinite(v) for v in frozen)
    plant.step([p.hover_torque()] * 4, 0.001)
    assert plant.state().to_vector() == frozen
