"""The paper's quadrotor model as one derivative function, and a fixed-step RK4 plant around it.

Phases of one step (STYLE 4): disturbance in -> saturate motor torque -> RK4 over rigid body and rotors
(forces, rotor dynamics, rigid body inside the derivative) -> ground contact -> rotors never reverse.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from vfc.config import Config
from vfc.plant.state import NO_DISTURBANCE, STATE_SIZE, Disturbance, State

_sin = math.sin
_cos = math.cos
_sqrt = math.sqrt
_RUNAWAY = 1e9  # a state whose entries sum past this has diverged (non-finite included)


@dataclass(frozen=True, slots=True)
class PlantParams:
    """Physical constants of Table 1 plus the torque bounds, in SI units."""

    mass: float  # m, kg
    gravity: float  # g, m/s^2
    jx: float  # J_x, kg m^2
    jy: float  # J_y, kg m^2
    jz: float  # J_z, kg m^2
    jr: float  # j_r, kg m^2
    b: float  # thrust coefficient, N/(rad/s)^2
    km: float  # torque coefficient, N m/(rad/s)^2
    cv: float  # viscous friction, N m/(rad/s)
    arm: float  # l, m
    cd: float  # quadratic drag C_d, kg/m
    tau_h: float  # upper motor torque bound, N m
    tau_b: float  # lower motor torque bound, N m
    ground: bool  # ground contact at z = 0

    @classmethod
    def from_config(cls, cfg: Config) -> PlantParams:
        v, s = cfg.vehicle, cfg.scenario
        return cls(
            v.mass,
            v.gravity,
            v.jx,
            v.jy,
            v.jz,
            v.jr,
            v.b,
            v.km,
            v.cv,
            v.arm,
            v.cd,
            s.tau_h,
            s.tau_b,
            s.ground,
        )

    def hover_speed(self) -> float:
        """Rotor speed at which four rotors carry the weight: b * 4 w^2 = m g (PAPER-NOTES 11)."""
        return _sqrt(self.mass * self.gravity / (4.0 * self.b))

    def hover_torque(self) -> float:
        """Motor torque that holds the hover speed: k_m w^2 + c_v w."""
        w = self.hover_speed()
        return self.km * w * w + self.cv * w


def saturate(tau: float, lo: float, hi: float) -> float:
    """sat(tau_i) of the rotor model: clip to [tau_b, tau_h]."""
    return hi if tau > hi else lo if tau < lo else tau


def make_derivative(p: PlantParams):
    """Build f(x, inputs) -> x' for the paper's model with every constant bound once (hot path).

    inputs = (tau1..tau4 applied motor torques N m, ax, ay, az disturbance acceleration D1 m/s^2,
    tx, ty, tz body torque N m, d1..d4 rotor torque N m, wx, wy, wz wind m/s).
    """
    m, g, jx, jy, jz, jr = p.mass, p.gravity, p.jx, p.jy, p.jz, p.jr
    b, km, cv, lb = p.b, p.km, p.cv, p.arm * p.b
    cdm = p.cd / m
    inv_m = 1.0 / m
    inv_jx, inv_jy, inv_jz, inv_jr = 1.0 / jx, 1.0 / jy, 1.0 / jz, 1.0 / jr
    jyz, jzx, jxy = jy - jz, jz - jx, jx - jy

    def f(x, u):
        _, _, _, vx, vy, vz, ph, th, ps, pr, qr, rr, w1, w2, w3, w4 = x
        t1, t2, t3, t4, dax, day, daz, dtx, dty, dtz, d1, d2, d3, d4, wx, wy, wz = u
        sph, cph, sth, cth, sps, cps = _sin(ph), _cos(ph), _sin(th), _cos(th), _sin(ps), _cos(ps)
        q1, q2, q3, q4 = w1 * w1, w2 * w2, w3 * w3, w4 * w4
        # Thrust and torques from the mixing matrix (paper, [T; tau_a] = M w^2).
        tm = b * (q1 + q2 + q3 + q4) * inv_m
        # Translational dynamics V' = -g e_z - C_d/m |V| V + T/m R e_z + D1, drag on air-relative V.
        rx, ry, rz = vx - wx, vy - wy, vz - wz
        kd = cdm * _sqrt(rx * rx + ry * ry + rz * rz)
        csc = cph * sth
        ax = tm * (csc * cps + sph * sps) - kd * rx + dax
        ay = tm * (csc * sps - sph * cps) - kd * ry + day
        az = tm * (cph * cth) - g - kd * rz + daz
        # Exact ZYX Euler kinematics Phi' = W(Phi) Omega (PAPER-NOTES 6).
        a = qr * sph + rr * cph
        icth = 1.0 / cth
        dph = pr + a * sth * icth
        dth = qr * cph - rr * sph
        dps = a * icth
        # Rotational dynamics J Omega' = -Omega x J Omega + sum((-1)^i w_i j_r) Omega x e3 + tau_a.
        wg = jr * (w2 + w4 - w1 - w3)
        dp = (jyz * qr * rr + wg * qr + lb * (q4 - q2) + dtx) * inv_jx
        dq = (jzx * pr * rr - wg * pr + lb * (q3 - q1) + dty) * inv_jy
        dr = (jxy * pr * qr + km * (q2 + q4 - q1 - q3) + dtz) * inv_jz
        # Rotor dynamics j_r w_i' = sat(tau_i) - k_m w_i^2 - c_v w_i + d_i (tau_i already saturated).
        return (
            vx,
            vy,
            vz,
            ax,
            ay,
            az,
            dph,
            dth,
            dps,
            dp,
            dq,
            dr,
            (t1 - km * q1 - cv * w1 + d1) * inv_jr,
            (t2 - km * q2 - cv * w2 + d2) * inv_jr,
            (t3 - km * q3 - cv * w3 + d3) * inv_jr,
            (t4 - km * q4 - cv * w4 + d4) * inv_jr,
        )

    return f


class Plant:
    """The integrating plant: holds the state vector, advances it by fixed RK4 steps."""

    def __init__(self, params: PlantParams, state: State) -> None:
        self.params = params
        self._f = make_derivative(params)
        self.x: tuple[float, ...] = tuple(state.to_vector())
        self.tau_applied: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0)
        self.on_ground = False
        self.t = 0.0  # simulated time of the state, s
        self.lost_at: float | None = None  # time the integration diverged (vehicle lost), s
        self._u = [0.0] * 17
        self.set_disturbance(NO_DISTURBANCE)

    def set_disturbance(self, d: Disturbance) -> None:
        """Hold a disturbance constant from the next step on (zero-order hold)."""
        inv_m = 1.0 / self.params.mass
        u = self._u
        u[4:7] = [c * inv_m for c in d.force_enu_n]
        u[7:10] = d.torque_body_nm
        u[10:14] = d.rotor_torque_nm
        u[14:17] = d.wind_enu_mps

    def state(self) -> State:
        return State.from_vector(self.x)

    def set_state(self, state: State) -> None:
        self.x = tuple(state.to_vector())

    def step(self, tau_cmd: tuple[float, float, float, float] | list[float], dt: float) -> None:
        """Advance dt seconds with the commanded motor torques held (saturated by sat(.))."""
        p = self.params
        lo, hi = p.tau_b, p.tau_h
        u = self._u
        t1, t2, t3, t4 = tau_cmd
        t1 = hi if t1 > hi else lo if t1 < lo else t1
        t2 = hi if t2 > hi else lo if t2 < lo else t2
        t3 = hi if t3 > hi else lo if t3 < lo else t3
        t4 = hi if t4 > hi else lo if t4 < lo else t4
        u[0], u[1], u[2], u[3] = t1, t2, t3, t4
        self.tau_applied = (t1, t2, t3, t4)
        f = self._f
        x = self.x
        if self.lost_at is not None:
            return
        h2 = 0.5 * dt
        try:
            k1 = f(x, u)
            k2 = f(tuple([a + h2 * b for a, b in zip(x, k1)]), u)
            k3 = f(tuple([a + h2 * b for a, b in zip(x, k2)]), u)
            k4 = f(tuple([a + dt * b for a, b in zip(x, k3)]), u)
            h6 = dt / 6.0
            n = [a + h6 * (b1 + 2.0 * (b2 + b3) + b4) for a, b1, b2, b3, b4 in zip(x, k1, k2, k3, k4)]
            total = sum(n)
        except (ValueError, OverflowError, ZeroDivisionError):
            total = math.inf
        if not (-_RUNAWAY < total < _RUNAWAY):  # diverged: freeze the last finite state, report it
            self.lost_at = self.t
            return
        self.t += dt
        # Rotors are driven one way only (ESC), so a speed never reverses through zero.
        for i in range(12, STATE_SIZE):
            if n[i] < 0.0:
                n[i] = 0.0
        # Ground contact at z = 0: the ground pushes back, holds the vehicle level and still.
        if p.ground and n[2] <= 0.0:
            n[2] = 0.0
            n[3] = n[4] = n[5] = 0.0
            n[6] = n[7] = 0.0
            n[9] = n[10] = n[11] = 0.0
            self.on_ground = True
        else:
            self.on_ground = False
        self.x = tuple(n)
