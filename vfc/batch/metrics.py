"""Table 3 metrics of N flights, accumulated tick by tick: vfc.metrics.flight_metrics without the history.

A flight of 10^4 ticks times 10^4 vehicles does not fit in memory as telemetry, so the definitions of
vfc/metrics.py are computed online: the last tick outside the 2 % band before and after the pulse, the
largest excursion past the setpoint before the pulse, the saturated-tick count and the torque extremes.
`finish()` turns them into exactly the numbers flight_metrics gives for the same rows (tested).
"""

from __future__ import annotations

import numpy as np

from vfc.batch._np import copyto as _copyto
from vfc.batch._np import nnz as _nnz
from vfc.metrics import ARRIVE_HOLD_S, ARRIVE_M2, BAND, LOST_DISTANCE_M, LOST_TILT_RAD, TABLE3

AXES = ("x", "y", "z", "yaw")
# Rows the accumulator holds before applying their updates at once: at most CHUNK, and a (rows, 4, N)
# block of at most CHUNK_ELEMENTS (a large batch gains nothing from it, small ones save the call cost).
CHUNK = 8
CHUNK_ELEMENTS = 16384
KEYS = ("settling_time_s", "overshoot_pct", "recovery_time_s")
TILT_SLACK = 1e-12  # far above the few ulps of cos(r) cos(p) and of 1 - tmax^2 near 1


class MetricsAccumulator:
    """Per-vehicle running state of the Table 3 metrics; feed it every telemetry row with `add`."""

    def __init__(
        self,
        target: np.ndarray,
        pulse_s: np.ndarray,
        tau_h: np.ndarray,
        tau_b: np.ndarray,
        chunk: int | None = None,
        pulse_end_s: np.ndarray | None = None,
    ):
        self.target = np.asarray(target, dtype=float)  # (4, N): x_d, y_d, z_d, yaw_d
        n = self.target.shape[1]
        self.pulse_s = np.broadcast_to(np.asarray(pulse_s, dtype=float), (n,))
        end = self.pulse_s if pulse_end_s is None else np.asarray(pulse_end_s, dtype=float)
        self.pulse_end_s = np.broadcast_to(end, (n,))  # recovery is measured only when the run gets here
        self.tau_h = np.broadcast_to(np.asarray(tau_h, dtype=float), (n,))
        self.tau_b = np.broadcast_to(np.asarray(tau_b, dtype=float), (n,))
        self.count = 0  # rows seen
        self.t = []  # not kept: only the first and the last time matter
        self._t0 = 0.0
        self._t_last = 0.0
        self._times: list[float] = []
        self.step = None
        self.band = None
        self.sign = None
        self.pre_count = np.zeros(n, dtype=np.int64)  # rows before the pulse
        self.last_out_pre = np.full((4, n), -1, dtype=np.int64)
        self.last_out_post = np.full((4, n), -1, dtype=np.int64)
        self.over = np.full((4, n), -np.inf)  # max (y - target) sign before the pulse
        self.any_pre = np.zeros(n, dtype=bool)
        self.sat_ticks = np.zeros(n, dtype=np.int64)
        self._sat_last = np.zeros(n, dtype=bool)  # the newest row's command outside: it acts over no time
        self.peak_cmd = np.full(n, -np.inf)
        self.min_cmd = np.full(n, np.inf)
        self.peak_app = np.full(n, -np.inf)
        self.min_app = np.full(n, np.inf)
        self.within = np.ones(n, dtype=bool)
        self.control_lost = np.full(n, np.nan)  # s, NaN: never
        self._last_far1 = np.zeros(n, dtype=np.int64)  # last row farther than ARRIVE_M, + 1 (0: none)
        self._min_cos = np.ones(n)  # min over rows of cos(roll) cos(pitch) (NaN ignored)
        self._tilted = False  # some rows came with their roll and pitch
        self._last_pre1 = np.zeros((4, n), dtype=np.int64)  # last_out_pre + 1
        self._last_post1 = np.zeros((4, n), dtype=np.int64)
        self._tau_h4 = np.ascontiguousarray(np.broadcast_to(self.tau_h, (4, n)))
        self._tau_b4 = np.ascontiguousarray(np.broadcast_to(self.tau_b, (4, n)))
        self._peak_cmd4 = np.full((4, n), -np.inf)
        self._min_cmd4 = np.full((4, n), np.inf)
        self._peak_app4 = np.full((4, n), -np.inf)
        self._min_app4 = np.full((4, n), np.inf)
        # Rows before the pulse: all of them while t < the earliest pulse, none from the latest on.
        # (t < NaN is false: a NaN pulse time is never ahead, so no row is before it for every vehicle.)
        finite = self.pulse_s[~np.isnan(self.pulse_s)]
        full = finite.size == n and n > 0
        self._pulse_first = float(finite.min()) if full else -np.inf
        self._pulse_last = float(finite.max()) if finite.size else -np.inf
        self._all_pre_rows = 0  # rows with every vehicle before its pulse (added to pre_count in finish)
        # The chunk of rows not yet applied, and its work buffers (see add and _flush).
        if chunk is None:
            chunk = min(CHUNK, CHUNK_ELEMENTS // (4 * max(n, 1)))
        c = self._chunk = max(1, int(chunk))
        self._j = 0  # rows held
        self._k0 = 0  # index of the first
        self._regime = 0
        self._lost_rows = False
        self._cy, self._ccmd, self._capp = (np.empty((c, 4, n)) for _ in range(3))
        self._ctilt, self._cat = np.empty((c, 2, n)), np.empty((c, 2, n))
        self._ct = np.empty(c)
        self._ramp = np.arange(1, c + 1, dtype=np.int64).reshape(c, 1, 1)  # k + 1 - k0 of each row
        self._cerr, self._cabs = np.empty((c, 4, n)), np.empty((c, 4, n))
        self._ce3 = np.empty((c, 3, n))
        self._cd2, self._ctmax = np.empty((c, n)), np.empty((c, n))
        self._cfar, self._cfar1 = np.empty((c, n), dtype=bool), np.empty((c, n), dtype=np.int64)
        self._ccos, self._ccos2 = np.empty((c, 2, n)), np.empty((c, n))
        self._cg, self._cg2, self._cpre = (np.empty((c, n), dtype=bool) for _ in range(3))
        self._cout, self._csat, self._csatb = (np.empty((c, 4, n), dtype=bool) for _ in range(3))
        self._ck1 = np.empty((c, 4, n), dtype=np.int64)
        self._chi, self._clo, self._csat1 = np.empty((4, n)), np.empty((4, n)), np.empty((4, n), dtype=bool)

    def add(
        self,
        t: float,
        y: np.ndarray,
        tau_cmd: np.ndarray,
        tau_app: np.ndarray,
        tilt: np.ndarray | None = None,
    ) -> None:
        """One row: time t (s), responses y (4, N) as (x, y, z, yaw), torques (4, N) commanded and
        applied, tilt (2, N) roll and pitch (for the loss-of-control time).

        The row is copied into a chunk of up to `chunk` rows, and the chunk's updates are made by one
        numpy call each on the (rows, 4, N) block (`_flush`): every update is an elementwise test, an
        integer count or a max / min, so applying it to the rows at once gives what row by row gave."""
        k = self.count
        if k == 0:
            self._t0 = t
            self.y0 = np.array(y, dtype=float)
            self.step = self.target - self.y0
            self.band = BAND * np.abs(self.step)
            self.sign = np.where(self.step > 0, 1.0, -1.0)
            d = self.target[:3] - self.y0[:3]
            span = (d[0] ** 2 + d[1] ** 2 + d[2] ** 2) ** 0.5
            self.lost_limit = (span + LOST_DISTANCE_M) ** 2
        # pre: row before the pulse (its index below the first one at or after the pulse), per vehicle;
        # the same for every vehicle while t is before the earliest or at / after the latest pulse:
        # regime 0 every vehicle before, 2 none, 1 per vehicle. A chunk holds rows of one regime.
        regime = 0 if t < self._pulse_first else 1 if t < self._pulse_last else 2
        lost = tilt is not None
        j = self._j
        if j and (regime != self._regime or lost != self._lost_rows):
            self._flush()
            j = 0
        if j == 0:
            self._regime, self._lost_rows, self._k0 = regime, lost, k
        _copyto(self._cy[j], y)
        _copyto(self._ccmd[j], tau_cmd)
        _copyto(self._capp[j], tau_app)
        if lost:
            _copyto(self._ctilt[j], tilt)
        self._ct[j] = t
        self._times.append(t)
        self.count = k + 1
        self._j = j = j + 1
        if j == self._chunk:
            self._flush()

    def _flush(self) -> None:
        """The metrics updates of the rows held (rows k0 .. k0 + j - 1 of one regime), as row by row:
        the last row outside the 2 % band before and after the pulse (kept as k + 1, 0: never, by a
        max), the largest (y - target) sign before it (fmax: NaN ignored), the rows before each
        vehicle's pulse, the first row control was lost, the saturated-row count, torque extremes."""
        j = self._j
        if not j:
            return
        self._j = 0
        k0, regime = self._k0, self._regime
        y, cmd, app, t = self._cy[:j], self._ccmd[:j], self._capp[:j], self._ct[:j]
        err = np.subtract(y, self.target, self._cerr[:j])
        e = np.multiply(err[:, :3], err[:, :3], self._ce3[:j])
        d2 = np.add(e[:, 0], e[:, 1], self._cd2[:j])  # (e0^2 + e1^2) + e2^2
        np.add(d2, e[:, 2], d2)
        # arrival_metrics: the last row farther than ARRIVE_M from the target (as k + 1, by a max).
        far = np.greater(d2, ARRIVE_M2, self._cfar[:j])
        n_far = _nnz(far)
        if n_far == far.size:  # (all far, the common case in flight: the chunk's last row)
            self._last_far1.fill(k0 + j)
        elif n_far:
            k1 = np.multiply(far, self._ramp[:j, 0] + k0, self._cfar1[:j])
            np.maximum(self._last_far1, np.maximum.reduce(k1, axis=0), out=self._last_far1)
        if self._lost_rows:
            at = np.abs(self._ctilt[:j], self._cat[:j])
            tmax = np.maximum(at[:, 0], at[:, 1], out=self._ctmax[:j])
            self._tilted = True
            # Peak tilt: the smallest cos(roll) cos(pitch), looked at only when a row may hold a smaller
            # one: cos(r) cos(p) >= 1 - (r^2 + p^2) / 2 >= 1 - tmax^2 (tmax = max(|r|, |p|) < sqrt 2),
            # minus the products' rounding (TILT_SLACK): a chunk above min_cos by that cannot change it.
            hi = np.fmax.reduce(tmax, axis=0)  # (NaN rows ignored, as by the fmin below)
            bound = 1.0 - hi * hi - TILT_SLACK
            if _nnz(np.less(bound, self._min_cos)):
                cs = np.cos(self._ctilt[:j], self._ccos[:j])
                c2 = np.multiply(cs[:, 0], cs[:, 1], self._ccos2[:j])
                np.fmin(self._min_cos, np.fmin.reduce(c2, axis=0), self._min_cos)
            # control_lost_at: first row flipped past 90 deg or flown LOST_DISTANCE_M beyond the span.
            gone = np.greater(tmax, LOST_TILT_RAD, self._cg[:j])
            np.logical_or(gone, np.greater(d2, self.lost_limit, self._cg2[:j]), gone)
            if _nnz(gone):
                new = gone.any(axis=0) & np.isnan(self.control_lost)
                self.control_lost[new] = t[gone.argmax(axis=0)[new]]
        out = np.greater(np.abs(err, self._cabs[:j]), self.band, self._cout[:j])
        # (the band updates skipped when every response is inside its band: the max keeps every entry)
        outside = _nnz(out)
        k1 = np.multiply(out, self._ramp[:j] + k0, self._ck1[:j]) if outside else None
        if regime == 0:
            self._all_pre_rows += j
            if outside:
                np.maximum(self._last_pre1, np.maximum.reduce(k1, axis=0), out=self._last_pre1)
        elif regime == 1:
            pre = np.less(t[:, None], self.pulse_s, self._cpre[:j])
            self.pre_count += np.add.reduce(pre, axis=0, dtype=np.int64)
            if outside:
                pre3 = pre[:, None, :]
                np.maximum(self._last_pre1, np.maximum.reduce(k1 * pre3, axis=0), out=self._last_pre1)
                np.maximum(self._last_post1, np.maximum.reduce(k1 * ~pre3, axis=0), out=self._last_post1)
        elif outside:
            np.maximum(self._last_post1, np.maximum.reduce(k1, axis=0), out=self._last_post1)
        if regime != 2:
            np.multiply(err, self.sign, err)
            if regime == 1:  # rows after a vehicle's pulse do not count for it
                err = np.where(pre[:, None, :], err, -np.inf)
            np.fmax(self.over, np.fmax.reduce(err, axis=0), self.over)  # NaN ignored
        # Torque extremes kept per rotor (reduced over the rotors in finish); saturated rows counted,
        # row by row only unless the chunk's extremes are inside [tau_b, tau_h] (then no row is
        # saturated; a NaN extreme, which could hide one, fails the test too).
        hi = np.maximum.reduce(cmd, axis=0, out=self._chi)
        lo = np.minimum.reduce(cmd, axis=0, out=self._clo)
        size = hi.size
        inside = _nnz(np.less_equal(hi, self._tau_h4, self._csat1)) == size
        if not (inside and _nnz(np.greater_equal(lo, self._tau_b4, self._csat1)) == size):
            sat = np.greater(cmd, self._tau_h4, self._csat[:j])
            np.logical_or(sat, np.less(cmd, self._tau_b4, self._csatb[:j]), sat)
            row_sat = np.logical_or.reduce(sat, axis=1)
            self.sat_ticks += np.add.reduce(row_sat, axis=0, dtype=np.int64)
            self._sat_last = row_sat[-1].copy()
        else:
            self._sat_last[:] = False
        np.maximum(self._peak_cmd4, hi, out=self._peak_cmd4)
        np.minimum(self._min_cmd4, lo, out=self._min_cmd4)
        np.maximum(self._peak_app4, np.maximum.reduce(app, axis=0), out=self._peak_app4)
        np.minimum(self._min_app4, np.minimum.reduce(app, axis=0), out=self._min_app4)

    def finish(self) -> dict[str, np.ndarray]:
        """Flat arrays, one per metric: '<axis>.<key>' (NaN where flight_metrics says None), torque
        entries 'torque.<key>', Table 3 rows 'table3.<row>' (bool) and 'pass' (bool)."""
        self._flush()
        n_rows = self.count
        if n_rows == 0:
            raise ValueError("no rows were added")
        if self._all_pre_rows:
            self.pre_count += self._all_pre_rows
            self._all_pre_rows = 0
        self.last_out_pre = self._last_pre1 - 1
        self.last_out_post = self._last_post1 - 1
        self.peak_cmd = self._peak_cmd4.max(axis=0)
        self.min_cmd = self._min_cmd4.min(axis=0)
        self.peak_app = self._peak_app4.max(axis=0)
        self.min_app = self._min_app4.min(axis=0)
        inside = (self._min_app4 >= self._tau_b4) & (self._peak_app4 <= self._tau_h4)
        self.within = inside.all(axis=0)
        times = np.array(self._times)
        res: dict[str, np.ndarray] = {}
        pre = self.pre_count
        t0 = times[0]
        step_zero = self.step == 0.0
        for a, axis in enumerate(AXES):
            lop = self.last_out_pre[a]
            settle_ok = (pre > 0) & (lop < pre - 1) & ~step_zero[a]
            settle = np.where(settle_ok, times[np.clip(lop + 1, 0, n_rows - 1)] - t0, np.nan)
            # over = max(0, max(...)) / |step| * 100 (an empty pre-pulse part gives 0)
            ov = np.where(self.over[a] > 0.0, self.over[a], 0.0)
            with np.errstate(all="ignore"):
                over = np.where(step_zero[a], np.nan, ov / np.abs(self.step[a]) * 100.0)
            lpo = self.last_out_post[a]
            t_pre = times[np.clip(pre, 0, n_rows - 1)]
            rec = np.where(lpo < 0, 0.0, times[np.clip(lpo + 1, 0, n_rows - 1)] - t_pre)
            rec_ok = (pre < n_rows - 1) & (times[-1] >= self.pulse_end_s) & ~step_zero[a] & (lpo < n_rows - 1)
            rec = np.where(rec_ok, rec, np.nan)
            res[f"{axis}.settling_time_s"] = settle
            res[f"{axis}.overshoot_pct"] = over
            res[f"{axis}.recovery_time_s"] = rec
        dt = (times[-1] - times[0]) / (n_rows - 1) if n_rows > 1 else 0.0
        res["torque.tau_h"] = np.array(self.tau_h, dtype=float)
        res["torque.tau_b"] = np.array(self.tau_b, dtype=float)
        res["torque.peak_commanded_nm"] = self.peak_cmd.copy()
        res["torque.min_commanded_nm"] = self.min_cmd.copy()
        res["torque.peak_applied_nm"] = self.peak_app.copy()
        res["torque.min_applied_nm"] = self.min_app.copy()
        res["torque.saturated_time_s"] = (self.sat_ticks - self._sat_last) * dt
        res["torque.applied_within_bounds"] = self.within.copy()
        # Rows scored as flight_metrics scores them: none after a loss of control, recovery only when
        # the run saw the pulse through (False here, None in vehicle_dict; `recovery_measured` says).
        flying = np.isnan(self.control_lost)
        measured = (pre < n_rows - 1) & (times[-1] >= self.pulse_end_s)
        res["recovery_measured"] = measured
        ok = flying & measured
        for key, limit in TABLE3.items():
            for axis in ("x", "y", "z"):
                v = res[f"{axis}.{key}"]
                row = ~np.isnan(v) & (v < limit) & flying
                res[f"table3.{key}:{axis}"] = row
                ok &= row
        res["table3.torque_bounded"] = self.within & flying
        ok &= self.within
        res["control_lost_at_s"] = self.control_lost.copy()
        res["pass"] = ok
        # arrival_metrics (survived here: no loss of control; the caller adds the plant's divergence).
        a = self._last_far1  # the first row of the final stretch within ARRIVE_M
        there = a < n_rows
        t_a = times[np.clip(a, 0, n_rows - 1)]
        res["survived"] = flying.copy()
        res["arrived"] = flying & there & (times[-1] - t_a >= ARRIVE_HOLD_S - 1e-9)
        res["arrival_time_s"] = np.where(there, t_a - t0, np.nan)
        peak = np.arccos(np.clip(self._min_cos, -1.0, 1.0))
        res["peak_tilt_rad"] = peak if self._tilted else np.full_like(peak, np.nan)
        return res


def vehicle_dict(res: dict[str, np.ndarray], i: int) -> dict:
    """Vehicle i's metrics in the nested shape of flight_metrics (None for NaN), for comparison."""

    def val(v):
        x = v[i].item()
        return None if isinstance(x, float) and x != x else x

    out: dict = {}
    for axis in AXES:
        out[axis] = {k: val(res[f"{axis}.{k}"]) for k in KEYS}
    out["torque"] = {k.split(".", 1)[1]: val(v) for k, v in res.items() if k.startswith("torque.")}
    if "control_lost_at_s" in res:
        out["control_lost_at_s"] = val(res["control_lost_at_s"])
    lost = "control_lost_at_s" in res and out["control_lost_at_s"] is not None
    measured = bool(res["recovery_measured"][i])
    out["recovery_measured"] = measured
    rows: dict = {}
    for k, v in res.items():
        if k.startswith("table3."):
            row = k.split(".", 1)[1]
            scored = not lost and (measured or not row.startswith("recovery_time_s"))
            rows[row] = bool(v[i]) if scored else None
    out["table3"] = rows
    out["pass"] = bool(res["pass"][i])
    return out


ARRIVAL_KEYS = ("survived", "arrived", "arrival_time_s", "peak_tilt_rad")


def arrival_dict(res: dict[str, np.ndarray], i: int) -> dict:
    """Vehicle i's vfc.metrics.arrival_metrics (None for NaN), for comparison."""
    out: dict = {}
    for k in ARRIVAL_KEYS:
        v = res[k][i].item()
        out[k] = None if isinstance(v, float) and v != v else v
    return out
