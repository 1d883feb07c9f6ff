"""The paper's quadrotor model for N vehicles at once: vfc.plant.dynamics with every scalar an (N,) array.

Same phases and the same float operations in the same order as `vfc.plant.dynamics` (`kernel`, `Plant.step`)
(saturate motor torque -> RK4 over rigid body and rotors -> rotors never reverse -> ground contact ->
divergence freezes the vehicle), so each column is bit-for-bit the single-vehicle result. All buffers
are allocated once; every operation writes into them (`out=`), so a step makes no temporaries of size N
beyond a few boolean masks.
"""

from __future__ import annotations

import numpy as np

from vfc.batch._np import clip as _clip
from vfc.batch._np import copyto as _copyto
from vfc.batch._np import nnz as _nnz
from vfc.batch.params import BatchParams
from vfc.plant.state import EULER, PITCH, POS, RATE, ROTORS, STATE_SIZE, VEL, VX, VZ, YAW, Z

_RUNAWAY = 1e9  # as vfc.plant.dynamics: a state whose entries sum past this has diverged

_mul = np.multiply
_add = np.add
_sub = np.subtract
_div = np.divide
# Constants as 0-d float64 arrays: the same value as the Python float, without the per-call conversion.
_ZERO = np.array(0.0)
_ONE = np.array(1.0)
_TWO = np.array(2.0)
_RUNAWAY_0D = np.array(_RUNAWAY)


class BatchPlant:
    """State (16, N) in the order of vfc.plant.state; advances every vehicle by one fixed RK4 step.

    The state is written by the plant only (x, its next-state buffer and the stage states are its own):
    that is what makes the zero-disturbance shortcuts of `_f` exact (see `_zero_dist`)."""

    def __init__(self, p: BatchParams, x0: np.ndarray) -> None:
        n = p.n
        self.p = p
        self.x = np.array(x0, dtype=float, order="C").reshape(STATE_SIZE, n)
        self._n = np.empty_like(self.x)  # next state
        self.tau_applied = np.zeros((4, n))  # sat(tau_i), N m
        # Disturbance inputs held between steps (Plant.set_disturbance): D1 = F/m, body torque, d_i, wind.
        self.acc_dist = np.zeros((3, n))
        self.torque_dist = np.zeros((3, n))
        self.rotor_dist = np.zeros((4, n))
        self.wind = np.zeros((3, n))
        self.t = 0.0  # simulated time of the (common) state clock, s
        self.lost = np.zeros(n, dtype=bool)
        self.lost_at = np.full(n, np.nan)  # s; NaN: never lost
        self._any_lost = False
        self._k = [np.empty_like(self.x) for _ in range(4)]
        self._xs = np.empty_like(self.x)  # stage state (rows 3:16: _f never reads the position)
        self._trig = np.empty((6, n))  # sin, cos of a stage's Euler angles
        self._trig0 = np.empty((6, n))  # sin, cos of the current state's (trig())
        self._trig_valid = False
        self._kin2 = np.empty((2, n))  # a = q s_ph + r c_ph, 1 / c_th of the current state (kin())
        self._kin_valid = False
        self._e2 = np.empty((2, n))
        self._g2 = np.empty((2, n))
        self._q = np.empty((4, n))
        self._u = np.empty((4, n))  # rotor input u_i, rad/s^2
        r4 = lambda a: np.ascontiguousarray(np.broadcast_to(a, (4, n)))  # noqa: E731
        self._kmj4, self._cvj4, self._ijr4 = r4(p.k_kmj), r4(p.k_cvj), r4(p.inv_jr)
        self._tau_b4, self._tau_h4 = r4(p.tau_b), r4(p.tau_h)
        self._ordered = bool(np.all(self._tau_b4 <= self._tau_h4))
        self._r = np.empty((3, n))
        self._rr = np.empty((3, n))
        self._dir = np.empty((3, n))
        self._tm = np.empty(n)
        self._kd = np.empty(n)
        self._csc = np.empty(n)
        self._a = np.empty(n)
        self._icth = np.empty(n)
        self._wg = np.empty(n)
        self._t1 = np.empty(n)
        self._total = np.empty(n)
        self._bad = np.empty(n, dtype=bool)
        self._tmp = np.empty(n, dtype=bool)
        self._absum = np.empty(n)
        self._hs: dict = {}
        self._all_ground = bool(np.all(p.ground))
        self._any_ground = bool(np.any(p.ground))
        self._neg4 = np.empty((4, n), dtype=bool)
        self._plans: dict = {}
        q, d, e = self._q, self._dir, self._e2
        self._qv = (q[0], q[1], q[2], q[3])
        self._rrv = tuple(self._rr)
        self._dv = (d[0], d[1], d[2])
        self._ev = (e[0], e[1])
        self._td0, self._td1, self._td2 = self.torque_dist
        self._neg_kgy = -p.k_gy
        self._q01, self._q23 = q[0:2], q[2:4]
        self._lq = np.empty((2, n))
        self._lqv = (self._lq[0], self._lq[1])
        self._kl2 = np.stack([p.k_ly, p.k_lx])
        k1 = self._k[0]
        # kin(): a, 1 / c_th, and theta', psi' written straight into the first stage's derivative rows.
        self._kinv = (self._kin2[0], self._kin2[1], k1[PITCH], k1[YAW], k1[PITCH : YAW + 1])
        # The state holds no -0.0 (checked here; the plant's own writes keep it so, see _zero_dist).
        self._no_neg_zero = not bool(np.any(np.signbit(self.x) & (self.x == 0.0)))
        self._zero_acc = self._zero_td = self._zero_rotor = self._no_neg_zero
        self._zero_wind = True

    def set_disturbance(
        self,
        force_enu_n: np.ndarray,
        torque_body_nm: np.ndarray,
        rotor_torque_nm: np.ndarray,
        wind_enu_mps: np.ndarray,
        where: np.ndarray | None = None,
    ) -> None:
        """Hold a disturbance from the next step on (zero-order hold), for the vehicles in `where`:
        D1 = F / m, body torque / J, rotor torque d_i and wind, as make_kernel binds them."""
        w = True if where is None else where
        _copyto(self.acc_dist, force_enu_n / self.p.mass, where=w)
        _copyto(self.torque_dist, torque_body_nm / self.p.j3, where=w)
        _copyto(self.rotor_dist, rotor_torque_nm, where=w)
        _copyto(self.wind, wind_enu_mps, where=w)
        self._zero_dist()

    def _zero_dist(self) -> None:
        """Which held disturbances are zero for the whole batch, so that `_f` can leave their terms out
        with the same result.

        wind: v - 0.0 == v for every float (also -0.0, NaN), so with every wind entry +0.0 the
        air-relative velocity is the velocity itself.
        D1, body torque / J, d_i: a + 0.0 == a for every float but a == -0.0 (the sum is +0.0), so
        leaving a zero term out can only turn a +0.0 derivative entry into -0.0. A derivative entry
        reaches the state only through x + h k (the stages and the RK4 sum), and with x never -0.0 both
        give the same x + h k: x != 0 absorbs a zero, +0.0 + -0.0 == +0.0 + +0.0 == +0.0. The state
        never holds -0.0 (checked at start; the plant writes it only as x + h k, which is -0.0 only
        when both terms are, a copy of itself, or +0.0), so the shortcut is exact for the state, and
        the derivative is read by nothing else."""
        ok = self._no_neg_zero
        self._zero_acc = ok and not _nnz(self.acc_dist)
        self._zero_td = ok and not _nnz(self.torque_dist)
        self._zero_rotor = ok and not _nnz(self.rotor_dist)
        self._zero_wind = not _nnz(self.wind) and not bool(np.signbit(self.wind).any())

    def trig(self) -> np.ndarray:
        """sin and cos of the current state's Euler angles, (6, N): rows sin(phi, theta, psi), cos(phi,
        theta, psi). Computed once per tick: the controller reads it and the first RK4 stage reuses it."""
        if not self._trig_valid:
            np.sin(self.x[EULER], self._trig0[0:3])
            np.cos(self.x[EULER], self._trig0[3:6])
            self._trig_valid = True
        return self._trig0

    def kin(self) -> tuple:
        """Terms of the exact Euler kinematics of the current state that the plant's first RK4 stage
        and the attitude law compute with the same float operations (PAPER-NOTES 6): a = q s_ph + r c_ph,
        1 / c_th, theta' = q c_ph - r s_ph, psi' = a / c_th (the last two as rows 7, 8 of the first
        stage's derivative, and as that (2, N) block). Computed once per tick, like trig(); read-only."""
        if not self._kin_valid:
            self.trig()
            xv, _, tv, _ = self._plan(self.x)[1][0]
            qr, rr_, sph, cph, cth = xv[3], xv[4], tv[2], tv[4], tv[5]
            a, icth, dth, dps, _ = self._kinv
            self._euler_terms(qr, rr_, sph, cph, cth, a, icth, dth, dps)
            self._kin_valid = True
        return self._kinv

    def _plan(self, x: np.ndarray) -> tuple:
        """The row views the four stages of a step read and write, for state buffer x (one of the two
        that swap every step), made once: a slice costs as much as a small ufunc call."""
        hit = self._plans.get(id(x))
        if hit is None or hit[0] is not x:

            def xv(a):  # stage state
                return (a[VEL], a[EULER], *a[RATE], a[ROTORS], *a[ROTORS])  # (rows: views of a's rows)

            def ov(a):  # derivative (the state's layout)
                return (a[POS], a[VEL], a[VZ], *a[EULER], *a[RATE], a[ROTORS])

            def tv(a):  # sin (phi, theta, psi), cos (phi, theta, psi)
                return (a[0:3], a[3:6], a[0], a[1], a[3], a[4], a[2], a[5])

            k1, k2, k3, k4 = self._k
            xs = self._xs
            stages = (
                (xv(x), ov(k1), tv(self._trig0), True),
                (xv(xs), ov(k2), tv(self._trig), False),
                (xv(xs), ov(k3), tv(self._trig), False),
                (xv(xs), ov(k4), tv(self._trig), False),
            )
            n = self._n if x is self.x else self.x
            rows = (x[VX:], xs[VX:], k1[VX:], k2[VX:], k3[VX:], n[ROTORS], n[Z])
            hit = self._plans[id(x)] = (x, stages, rows)
        return hit

    def _euler_terms(self, qr, rr_, sph, cph, cth, a, icth, dth, dps) -> None:
        """Into a, icth, dth, dps: a = q s_ph + r c_ph, 1 / c_th, theta' = q c_ph - r s_ph, psi' = a / c_th
        (make_kernel's operations, for kin() and for the stages after the first)."""
        e0, e1 = self._ev
        _mul(qr, sph, e0)  # q s_ph
        _mul(rr_, cph, e1)  # r c_ph
        _add(e0, e1, a)
        _div(_ONE, cth, icth)
        _mul(qr, cph, e0)  # q c_ph
        _mul(rr_, sph, e1)  # r s_ph
        _sub(e0, e1, dth)
        _mul(a, icth, dps)

    def _f(self, xv: tuple, ov: tuple, tv: tuple, first: bool) -> None:
        """Derivative of a stage state, make_kernel's, column by column (paper's model), into the
        derivative rows ov, from the stage state rows xv and its sin / cos rows tv (computed here
        unless first: the current state's, trig(), with kin()'s terms already in place).

        Same float operations in the same order per vehicle as the single-vehicle kernel; the rows of
        the three axes / four rotors that share an operation are computed by one numpy call on a
        (k, N) block (elementwise, so each value is what the separate calls gave)."""
        p = self.p
        mul, add, sub = _mul, _add, _sub
        t1 = self._t1
        vel, ang, pr, qr, rr_, w, w0, w1, w2, w3 = xv
        o03, acc, acc2, o6, o7, o8, o9, o10, o11, orot = ov
        s03, c03, sph, sth, cph, cth, sps, cps = tv
        _copyto(o03, vel)
        if not first:
            np.sin(ang, s03)
            np.cos(ang, c03)
        mul(w, w, self._q)
        q0, q1, q2, q3 = self._qv
        # Thrust from the mixing matrix (paper, [T; tau_a] = M w^2): T/m = b/m sum w_i^2.
        tm = add(q0, q1, self._tm)  # ((q1 + q2) + q3) + q4 (three row adds: cheaper than a reduce)
        add(tm, q2, tm)
        add(tm, q3, tm)
        mul(p.bm, tm, tm)
        # Translational dynamics V' = -g e_z - C_d/m |V| V + T/m R e_z + D1, drag on air-relative V
        # (V - wind: V itself when every wind entry is +0.0, and + D1 left out when D1 is all zero:
        # the same state, see _zero_dist).
        r = vel if self._zero_wind else sub(vel, self.wind, self._r)
        rr = mul(r, r, self._rr)
        rr0, rr1, rr2 = self._rrv
        kd = add(rr0, rr1, self._kd)  # (r0^2 + r1^2) + r2^2
        add(kd, rr2, kd)
        np.sqrt(kd, kd)
        mul(p.cdm, kd, kd)
        csc = mul(cph, sth, self._csc)
        d = self._dir
        d0, d1, d2 = self._dv
        e0, e1 = self._ev
        # (one contiguous row a call: a strided or broadcast (2, N) block costs more than two rows)
        mul(csc, cps, d0)  # c_ph s_th c_psi
        mul(sph, sps, e0)  # s_ph s_psi
        add(d0, e0, d0)
        mul(csc, sps, d1)  # c_ph s_th s_psi
        mul(sph, cps, e1)  # s_ph c_psi
        sub(d1, e1, d1)
        mul(cph, cth, d2)
        mul(tm, d, acc)
        sub(acc2, p.gravity, acc2)
        mul(kd, r, rr)
        sub(acc, rr, acc)
        if not self._zero_acc:
            add(acc, self.acc_dist, acc)
        # Exact ZYX Euler kinematics Phi' = W(Phi) Omega (PAPER-NOTES 6).
        if first:  # a, 1 / c_th, theta', psi' of this state are kin()'s (theta', psi' already in o7, o8)
            a, icth = self._kinv[0], self._kinv[1]
            mul(a, sth, t1)
            mul(t1, icth, t1)
            add(pr, t1, o6)
        else:
            a, icth = self._a, self._icth
            self._euler_terms(qr, rr_, sph, cph, cth, a, icth, o7, o8)
            mul(a, sth, t1)
            mul(t1, icth, t1)
            add(pr, t1, o6)
        # Rotational dynamics J Omega' = -Omega x J Omega + sum((-1)^i w_i j_r) Omega x e3 + tau_a,
        # every term divided by J; tau_a from the mixer: l b (w4^2 - w2^2), l b (w3^2 - w1^2), k_m (...)
        # (+ the body torque / J, left out when it is all zero: the same state, see _zero_dist).
        td = not self._zero_td
        wg = add(w1, w3, self._wg)
        sub(wg, w0, wg)
        sub(wg, w2, wg)
        g = self._g2[0]
        # the mixer terms of both rows as one (2, N) block: [q3 - q1, q4 - q2] times [l b / J_y, l b / J_x]
        lq = sub(self._q23, self._q01, self._lq)
        mul(self._kl2, lq, lq)
        lq_p, lq_r = self._lqv
        mul(p.k_jyz, rr_, o9)  # roll row
        mul(p.k_gx, wg, g)
        add(o9, g, o9)
        mul(o9, qr, o9)
        add(o9, lq_r, o9)  # + l b / J_x (q4 - q2)
        if td:
            add(o9, self._td0, o9)
        mul(p.k_jzx, rr_, o10)  # pitch row
        mul(self._neg_kgy, wg, g)  # a - k w == a + (-k) w exactly
        add(o10, g, o10)
        mul(o10, pr, o10)
        add(o10, lq_p, o10)  # + l b / J_y (q3 - q1)
        if td:
            add(o10, self._td1, o10)
        mul(p.k_jxy, pr, o11)
        mul(o11, qr, o11)
        add(q1, q3, t1)
        sub(t1, q0, t1)
        sub(t1, q2, t1)
        mul(p.k_kz, t1, t1)
        add(o11, t1, o11)
        if td:
            add(o11, self._td2, o11)
        # Rotor dynamics j_r w_i' = sat(tau_i) - k_m w_i^2 - c_v w_i + d_i, divided by j_r:
        # w_i' = u_i - w_i (k_m/j_r w_i + c_v/j_r), u_i = (sat(tau_i) + d_i) / j_r held over the step.
        mul(self._kmj4, w, orot)
        add(orot, self._cvj4, orot)
        mul(w, orot, orot)
        sub(self._u, orot, orot)

    def step(self, tau_cmd: np.ndarray, dt: float) -> None:
        """Advance dt seconds with the commanded motor torques (4, N) held, saturated by sat(.)."""
        with np.errstate(all="ignore"):
            self._step(tau_cmd, dt)

    def _step(self, tau_cmd: np.ndarray, dt: float) -> None:
        """step() without its errstate: for a caller that holds np.errstate(all="ignore") itself."""
        p = self.p
        ta = self.tau_applied
        # sat(tau_i): hi if tau > hi else lo if tau < lo else tau (a lost vehicle keeps its last one).
        if self._any_lost:
            live = ~self.lost
            _copyto(ta, tau_cmd, where=live)
            _copyto(ta, self._tau_b4, where=(tau_cmd < self._tau_b4) & live)
            _copyto(ta, self._tau_h4, where=(tau_cmd > self._tau_h4) & live)
        elif self._ordered:  # tau_b <= tau_h everywhere: the same as min(max(tau, lo), hi), NaN kept
            _clip(tau_cmd, self._tau_b4, self._tau_h4, ta)
        else:
            _copyto(ta, tau_cmd)
            _copyto(ta, self._tau_b4, where=tau_cmd < self._tau_b4)
            _copyto(ta, self._tau_h4, where=tau_cmd > self._tau_h4)
        if self._zero_rotor:  # + d_i left out when every d_i is zero: the same state (_zero_dist)
            _mul(ta, self._ijr4, self._u)
        else:
            _add(ta, self.rotor_dist, self._u)
            _mul(self._u, self._ijr4, self._u)
        x, n = self.x, self._n
        k1, k2, k3, k4 = self._k
        hs = self._hs.get(dt)
        if hs is None:  # dt / 2, dt, dt / 6 as 0-d arrays (the same values as the Python floats)
            hs = self._hs[dt] = (np.array(0.5 * dt), np.array(dt), np.array(dt / 6.0))
        h2, h1, h6 = hs
        _, stages, (xr, xsr, k1r, k2r, k3r, w, z) = self._plan(x)
        f = self._f
        s1, s2, s3, s4 = stages
        self.trig()
        self.kin()
        f(*s1)
        _mul(k1r, h2, xsr)  # stage states: rows 3:16 only (_f never reads the position)
        _add(xr, xsr, xsr)
        f(*s2)
        _mul(k2r, h2, xsr)
        _add(xr, xsr, xsr)
        f(*s3)
        _mul(k3r, h1, xsr)
        _add(xr, xsr, xsr)
        f(*s4)
        _add(k2, k3, k2)
        _mul(k2, _TWO, k2)
        _add(k1, k2, k1)
        _add(k1, k4, k1)
        _mul(k1, h6, k1)
        _add(x, k1, n)
        total = np.add.reduce(n, axis=0, out=self._total)
        # Diverged (or non-finite): freeze the last finite state and report the time, per vehicle.
        # -R < total < R is |total| < R (NaN fails both); the masks are built only when one fails.
        ok = np.less(np.abs(total, self._absum), _RUNAWAY_0D, self._tmp)
        if _nnz(ok) != ok.size:  # (a masked copy costs as much as a sin per element: only when hit)
            bad = np.logical_not(ok, self._bad)
            new = np.logical_and(bad, np.logical_not(self.lost, self._tmp), self._tmp)
            _copyto(self.lost_at, self.t, where=new)
            np.logical_or(self.lost, bad, self.lost)
            self._any_lost = True
        self.t += dt
        # Rotors are driven one way only (ESC), so a speed never reverses through zero.
        neg = np.less(w, _ZERO, self._neg4)
        if _nnz(neg):
            _copyto(w, _ZERO, where=neg)
        # Ground contact at z = 0: the ground pushes back, holds the vehicle level and still.
        contact = np.less_equal(z, _ZERO, self._bad)
        if self._all_ground:
            pass
        elif self._any_ground:
            np.logical_and(p.ground, contact, contact)
        else:
            contact.fill(False)
        if _nnz(contact):
            _copyto(n[Z : PITCH + 1], 0.0, where=contact)  # z, velocity, roll, pitch
            _copyto(n[RATE], 0.0, where=contact)
        if self._any_lost:
            _copyto(n, x, where=self.lost)
        self.x, self._n = n, x
        self._trig_valid = False
        self._kin_valid = False
