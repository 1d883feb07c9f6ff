"""The paper's quadrotor model as one derivative function, and a fixed-step RK4 plant around it.

Phases of one step: disturbance in -> saturate motor torque -> RK4 over rigid body and rotors
(forces, rotor dynamics, rigid body inside the derivative) -> ground contact -> rotors never reverse.
`kernel`, `rk4` and `plant_step` are compiled (vfc.jit) over the constants vector of `plant_constants`;
`Plant` is the live driver around them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from vfc.config import Config
from vfc.core.layout import (
    K_BM,
    K_CDM,
    K_CVJ,
    K_DAX,
    K_DAY,
    K_DAZ,
    K_DTX,
    K_DTY,
    K_DTZ,
    K_G,
    K_GROUND,
    K_GX,
    K_GY,
    K_INV_JR,
    K_JXY,
    K_JYZ,
    K_JZX,
    K_KMJ,
    K_KZ,
    K_LX,
    K_LY,
    K_ROTOR_D,
    K_SIZE,
    K_TAU_B,
    K_TAU_H,
    K_WX,
    K_WY,
    K_WZ,
    STEP_LOST,
    STEP_NONFINITE,
    STEP_ON_GROUND,
)  # fmt: skip
from vfc.errors import NonFiniteInput
from vfc.jit import jit
from vfc.numeric import finite
from vfc.plant.state import NO_DISTURBANCE, STATE_SIZE, Disturbance, State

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


def plant_constants(p: PlantParams, d: Disturbance = NO_DISTURBANCE) -> np.ndarray:
    """The constants vector (vfc.core.layout K_*) of the model with disturbance d held: Table 1
    pre-divided once, the disturbance's accelerations, the torque bounds."""
    m, jx, jy, jz, jr = p.mass, p.jx, p.jy, p.jz, p.jr
    lb = p.arm * p.b
    fx, fy, fz = d.force_enu_n
    tx, ty, tz = d.torque_body_nm
    k = np.zeros(K_SIZE)
    k[K_BM], k[K_CDM], k[K_G] = p.b / m, p.cd / m, p.gravity
    k[K_JYZ], k[K_JZX], k[K_JXY] = (jy - jz) / jx, (jz - jx) / jy, (jx - jy) / jz
    k[K_GX], k[K_GY], k[K_LX], k[K_LY], k[K_KZ] = jr / jx, jr / jy, lb / jx, lb / jy, p.km / jz
    k[K_DAX], k[K_DAY], k[K_DAZ] = fx / m, fy / m, fz / m
    k[K_DTX], k[K_DTY], k[K_DTZ] = tx / jx, ty / jy, tz / jz
    k[K_KMJ], k[K_CVJ] = p.km / jr, p.cv / jr
    k[K_WX], k[K_WY], k[K_WZ] = d.wind_enu_mps
    k[K_TAU_B], k[K_TAU_H], k[K_INV_JR] = p.tau_b, p.tau_h, 1.0 / jr
    k[K_ROTOR_D : K_ROTOR_D + 4] = d.rotor_torque_nm
    k[K_GROUND] = 1.0 if p.ground else 0.0
    return k


@jit
def kernel(vx, vy, vz, ph, th, ps, pr, qr, rr, w1, w2, w3, w4, u1, u2, u3, u4, k):
    """The paper's model: (V', Phi', Omega', w'), 13 derivatives (P' = V is the input velocity), where
    u_i = (sat(tau_i) + d_i) / j_r is the rotor's held input acceleration and k the constants vector."""
    sph = math.sin(ph)
    cph = math.cos(ph)
    sth = math.sin(th)
    cth = math.cos(th)
    sps = math.sin(ps)
    cps = math.cos(ps)
    q1 = w1 * w1
    q2 = w2 * w2
    q3 = w3 * w3
    q4 = w4 * w4
    # Thrust from the mixing matrix (paper, [T; tau_a] = M w^2): T/m = b/m sum w_i^2.
    tm = k[K_BM] * (q1 + q2 + q3 + q4)
    # Translational dynamics V' = -g e_z - C_d/m |V| V + T/m R e_z + D1 (drag on air-relative V).
    rx = vx - k[K_WX]
    ry = vy - k[K_WY]
    rz = vz - k[K_WZ]
    kd = k[K_CDM] * math.sqrt(rx * rx + ry * ry + rz * rz)
    csc = cph * sth
    # Exact ZYX Euler kinematics Phi' = W(Phi) Omega (PAPER-NOTES 6).
    a = qr * sph + rr * cph
    icth = 1.0 / cth
    # Rotational dynamics J Omega' = -Omega x J Omega + sum((-1)^i w_i j_r) Omega x e3 + tau_a,
    # every term divided by J; tau_a from the mixer: l b (w4^2 - w2^2), l b (w3^2 - w1^2), k_m (...).
    wg = w2 + w4 - w1 - w3
    kmj, cvj = k[K_KMJ], k[K_CVJ]
    return (
        tm * (csc * cps + sph * sps) - kd * rx + k[K_DAX],
        tm * (csc * sps - sph * cps) - kd * ry + k[K_DAY],
        tm * (cph * cth) - k[K_G] - kd * rz + k[K_DAZ],
        pr + a * sth * icth,
        qr * cph - rr * sph,
        a * icth,
        (k[K_JYZ] * rr + k[K_GX] * wg) * qr + k[K_LX] * (q4 - q2) + k[K_DTX],
        (k[K_JZX] * rr - k[K_GY] * wg) * pr + k[K_LY] * (q3 - q1) + k[K_DTY],
        k[K_JXY] * pr * qr + k[K_KZ] * (q2 + q4 - q1 - q3) + k[K_DTZ],
        # Rotor dynamics j_r w_i' = sat(tau_i) - k_m w_i^2 - c_v w_i + d_i, divided by j_r.
        u1 - w1 * (kmj * w1 + cvj),
        u2 - w2 * (kmj * w2 + cvj),
        u3 - w3 * (kmj * w3 + cvj),
        u4 - w4 * (kmj * w4 + cvj),
    )


@jit
def rk4(x, t1: float, t2: float, t3: float, t4: float, k, dt: float):
    """Classic fixed-step RK4 over the 16 states, stages unrolled into scalars (no temporaries); t_i
    here are the rotor inputs u_i of `kernel`. Returns the 16 new states."""
    px, py, pz, vx, vy, vz = x[0], x[1], x[2], x[3], x[4], x[5]
    ph, th, ps, pr, qr, rr = x[6], x[7], x[8], x[9], x[10], x[11]
    w1, w2, w3, w4 = x[12], x[13], x[14], x[15]
    h = 0.5 * dt
    a1, b1, c1, e1, f1, g1, p1, q1, r1, m1, n1, o1, s1 = kernel(
        vx, vy, vz, ph, th, ps, pr, qr, rr, w1, w2, w3, w4, t1, t2, t3, t4, k
    )
    ux2, uy2, uz2 = vx + h * a1, vy + h * b1, vz + h * c1
    a2, b2, c2, e2, f2, g2, p2, q2, r2, m2, n2, o2, s2 = kernel(
        ux2, uy2, uz2, ph + h * e1, th + h * f1, ps + h * g1, pr + h * p1, qr + h * q1, rr + h * r1,
        w1 + h * m1, w2 + h * n1, w3 + h * o1, w4 + h * s1, t1, t2, t3, t4, k,
    )  # fmt: skip
    ux3, uy3, uz3 = vx + h * a2, vy + h * b2, vz + h * c2
    a3, b3, c3, e3, f3, g3, p3, q3, r3, m3, n3, o3, s3 = kernel(
        ux3, uy3, uz3, ph + h * e2, th + h * f2, ps + h * g2, pr + h * p2, qr + h * q2, rr + h * r2,
        w1 + h * m2, w2 + h * n2, w3 + h * o2, w4 + h * s2, t1, t2, t3, t4, k,
    )  # fmt: skip
    ux4, uy4, uz4 = vx + dt * a3, vy + dt * b3, vz + dt * c3
    a4, b4, c4, e4, f4, g4, p4, q4, r4, m4, n4, o4, s4 = kernel(
        ux4, uy4, uz4, ph + dt * e3, th + dt * f3, ps + dt * g3, pr + dt * p3, qr + dt * q3, rr + dt * r3,
        w1 + dt * m3, w2 + dt * n3, w3 + dt * o3, w4 + dt * s3, t1, t2, t3, t4, k,
    )  # fmt: skip
    c = dt / 6.0
    return (
        px + c * (vx + 2.0 * (ux2 + ux3) + ux4),
        py + c * (vy + 2.0 * (uy2 + uy3) + uy4),
        pz + c * (vz + 2.0 * (uz2 + uz3) + uz4),
        vx + c * (a1 + 2.0 * (a2 + a3) + a4),
        vy + c * (b1 + 2.0 * (b2 + b3) + b4),
        vz + c * (c1 + 2.0 * (c2 + c3) + c4),
        ph + c * (e1 + 2.0 * (e2 + e3) + e4),
        th + c * (f1 + 2.0 * (f2 + f3) + f4),
        ps + c * (g1 + 2.0 * (g2 + g3) + g4),
        pr + c * (p1 + 2.0 * (p2 + p3) + p4),
        qr + c * (q1 + 2.0 * (q2 + q3) + q4),
        rr + c * (r1 + 2.0 * (r2 + r3) + r4),
        w1 + c * (m1 + 2.0 * (m2 + m3) + m4),
        w2 + c * (n1 + 2.0 * (n2 + n3) + n4),
        w3 + c * (o1 + 2.0 * (o2 + o3) + o4),
        w4 + c * (s1 + 2.0 * (s2 + s3) + s4),
    )


@jit
def _sat(t: float, lo: float, hi: float) -> float:
    return hi if t > hi else lo if t < lo else t


@jit
def plant_step(x, tau, ta, k, dt: float) -> int:
    """Advance x (16) dt seconds with the commanded motor torques tau (4) held, saturated by sat(.)
    (paper) into ta (4, the applied torques; a command with a NaN holds the last ta). Returns
    STEP_* bits: diverged (x left as it was), on the ground, command not finite."""
    out = 0
    t1, t2, t3, t4 = tau[0], tau[1], tau[2], tau[3]
    if t1 != t1 or t2 != t2 or t3 != t3 or t4 != t4:  # NaN never reaches the plant: hold the last
        t1, t2, t3, t4 = ta[0], ta[1], ta[2], ta[3]
        out |= STEP_NONFINITE
    lo, hi = k[K_TAU_B], k[K_TAU_H]
    t1, t2, t3, t4 = _sat(t1, lo, hi), _sat(t2, lo, hi), _sat(t3, lo, hi), _sat(t4, lo, hi)
    ta[0], ta[1], ta[2], ta[3] = t1, t2, t3, t4
    ij, d = k[K_INV_JR], K_ROTOR_D
    u1, u2, u3, u4 = (t1 + k[d]) * ij, (t2 + k[d + 1]) * ij, (t3 + k[d + 2]) * ij, (t4 + k[d + 3]) * ij
    try:  # (compiled, a float error is inf or NaN; interpreted, an exception: both are a divergence)
        n = rk4(x, u1, u2, u3, u4, k, dt)
    except Exception:
        return out | STEP_LOST
    total = 0.0
    for v in n:
        total += v
    if not -_RUNAWAY < total < _RUNAWAY:  # diverged: freeze, the caller reports the time
        return out | STEP_LOST
    for i in range(STATE_SIZE):
        x[i] = n[i]
    # Rotors are driven one way only (ESC), so a speed never reverses through zero.
    for i in range(12, 16):
        if x[i] < 0.0:
            x[i] = 0.0
    # Ground contact at z = 0: the ground pushes back, holds the vehicle level and still.
    if x[2] <= 0.0 and k[K_GROUND] != 0.0:
        x[2] = x[3] = x[4] = x[5] = 0.0
        x[6] = x[7] = 0.0
        x[9] = x[10] = x[11] = 0.0
        out |= STEP_ON_GROUND
    return out


class Plant:
    """The integrating plant: holds the state vector, advances it by fixed RK4 steps (compiled)."""

    def __init__(self, params: PlantParams, state: State) -> None:
        from vfc.core.entry import warm

        warm()
        self.params = params
        self.xa = np.array(state.to_vector(), dtype=float)  # the state the compiled step advances
        self._x: tuple[float, ...] | None = None  # xa as a tuple, made when asked after a step
        self._ta = np.zeros(4)
        self._tau = np.zeros(4)
        self._tau_applied: tuple[float, float, float, float] | None = (0.0, 0.0, 0.0, 0.0)
        self.on_ground = False
        self.t = 0.0  # simulated time of the state, s
        self.lost_at: float | None = None  # time the integration diverged (vehicle lost), s
        self.disturbance = NO_DISTURBANCE
        self.nonfinite_commands = 0  # commands with a NaN, replaced by the last applied torques
        self.k = plant_constants(params)

    @property
    def x(self) -> tuple[float, ...]:
        """The state as Python floats, indexed by vfc.plant.state (a copy of xa, made on the first ask
        after a step: a 1 kHz tick nobody reads allocates nothing for it)."""
        x = self._x
        if x is None:
            x = self._x = tuple(self.xa.tolist())
        return x

    @property
    def tau_applied(self) -> tuple[float, float, float, float]:
        """The motor torques the last step applied (after saturation), N m."""
        t = self._tau_applied
        if t is None:
            t = self._tau_applied = tuple(self._ta.tolist())  # type: ignore[assignment]
        return t  # type: ignore[return-value]

    @x.setter
    def x(self, x) -> None:
        self.xa[:] = x
        self._x = None

    def take_over(self, old: Plant) -> None:
        """Continue where old (same state, other parameters) was: its time, ground contact, divergence and
        the torques it applied last (a parameter change rebuilds the plant mid-flight)."""
        self.t, self.on_ground, self.lost_at = old.t, old.on_ground, old.lost_at
        self._ta[:] = old._ta
        self._tau_applied = None

    def set_disturbance(self, d: Disturbance) -> None:
        """Hold a disturbance constant from the next step on (zero-order hold); non-finite is refused."""
        values = (*d.force_enu_n, *d.torque_body_nm, *d.rotor_torque_nm, *d.wind_enu_mps)
        if not finite(*values):
            raise NonFiniteInput(f"disturbance with a non-finite field refused: {d}")
        self.disturbance = d
        self.k = plant_constants(self.params, d)

    def state(self) -> State:
        return State.from_vector(self.x)

    def step(self, tau_cmd: tuple[float, ...] | list[float], dt: float) -> None:
        """Advance dt seconds with the commanded motor torques held, saturated by sat(.) (paper)."""
        if self.lost_at is not None:
            return
        tau = self._tau
        tau[:] = tau_cmd
        self.stepped(plant_step(self.xa, tau, self._ta, self.k, dt), dt)

    def stepped(self, r: int, dt: float) -> None:
        """The bookkeeping after a compiled plant_step of xa (here, or inside vfc.core.entry.live_tick)
        returned the bits r: applied torques, time, ground contact, divergence, the state's tuple."""
        self._tau_applied = None
        if r & STEP_NONFINITE:
            self.nonfinite_commands += 1
        if r & STEP_LOST:
            self.lost_at = self.t
            return
        self.t += dt
        self.on_ground = bool(r & STEP_ON_GROUND)
        self._x = None
