"""Table 3 metrics of N flights, accumulated tick by tick: vfc.metrics.flight_metrics without the history.

A flight of 10^4 ticks times 10^4 vehicles does not fit in memory as telemetry, so the definitions of
vfc/metrics.py are computed online: the last tick outside the 2 % band before and after the pulse, the
largest excursion past the setpoint before the pulse, the saturated-tick count and the torque extremes.
`finish()` turns them into exactly the numbers flight_metrics gives for the same rows (tested).
"""

from __future__ import annotations

import numpy as np

from vfc import metrics as _fm
from vfc.batch._np import copyto as _copyto
from vfc.batch._np import nnz as _nnz
from vfc.metrics import BAND, TABLE3

# Loss-of-control limits of flight_metrics (absent from older cores: then not reported).
_LOST_TILT = getattr(_fm, "LOST_TILT_RAD", None)
_LOST_DIST = getattr(_fm, "LOST_DISTANCE_M", None)

AXES = ("x", "y", "z", "yaw")
KEYS = ("settling_time_s", "overshoot_pct", "recovery_time_s")


class MetricsAccumulator:
    """Per-vehicle running state of the Table 3 metrics; feed it every telemetry row with `add`."""

    def __init__(self, target: np.ndarray, pulse_s: np.ndarray, tau_h: np.ndarray, tau_b: np.ndarray):
        self.target = np.asarray(target, dtype=float)  # (4, N): x_d, y_d, z_d, yaw_d
        n = self.target.shape[1]
        self.pulse_s = np.broadcast_to(np.asarray(pulse_s, dtype=float), (n,))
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
        self.peak_cmd = np.full(n, -np.inf)
        self.min_cmd = np.full(n, np.inf)
        self.peak_app = np.full(n, -np.inf)
        self.min_app = np.full(n, np.inf)
        self.within = np.ones(n, dtype=bool)
        self.control_lost = np.full(n, np.nan)  # s, NaN: never
        self._err = np.empty((4, n))
        self._abs = np.empty((4, n))
        self._k1 = np.empty((4, n), dtype=np.int64)
        self._last_pre1 = np.zeros((4, n), dtype=np.int64)  # last_out_pre + 1
        self._last_post1 = np.zeros((4, n), dtype=np.int64)
        self._out = np.empty((4, n), dtype=bool)
        self._sat4 = np.empty((4, n), dtype=bool)
        self._sat4b = np.empty((4, n), dtype=bool)
        self._g1 = np.empty(n, dtype=bool)
        self._d2 = np.empty(n)
        self._tilt = np.empty((2, n))
        self._tmax = np.empty(n)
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
        self._e3 = self._err[:3]
        self._target3 = self.target[:3]
        self._tilt01 = (self._tilt[0], self._tilt[1])
        self._d2ok = np.empty(n, dtype=bool)

    def add(
        self,
        t: float,
        y: np.ndarray,
        tau_cmd: np.ndarray,
        tau_app: np.ndarray,
        tilt: np.ndarray | None = None,
    ) -> None:
        """One row: time t (s), responses y (4, N) as (x, y, z, yaw), torques (4, N) commanded and
        applied, tilt (2, N) roll and pitch (for the loss-of-control time)."""
        k = self.count
        if k == 0:
            self._t0 = t
            self.y0 = np.array(y, dtype=float)
            self.step = self.target - self.y0
            self.band = BAND * np.abs(self.step)
            self.sign = np.where(self.step > 0, 1.0, -1.0)
            if _LOST_DIST is not None:
                d = self.target[:3] - self.y0[:3]
                span = (d[0] ** 2 + d[1] ** 2 + d[2] ** 2) ** 0.5
                self.lost_limit = (span + _LOST_DIST) ** 2
        if _LOST_TILT is not None and tilt is not None:
            # control_lost_at: first row flipped past 90 deg or flown LOST_DISTANCE_M beyond the span.
            e = self._e3
            np.subtract(y[:3], self._target3, e)
            np.multiply(e, e, e)
            d2 = np.add.reduce(e, axis=0, out=self._d2)  # (e0^2 + e1^2) + e2^2
            np.abs(tilt, self._tilt)
            tmax = np.maximum(*self._tilt01, out=self._tmax)
            gone = np.greater(tmax, _LOST_TILT, self._g1)
            np.logical_or(gone, np.greater(d2, self.lost_limit, self._d2ok), gone)
            if _nnz(gone):
                _copyto(self.control_lost, t, where=gone & np.isnan(self.control_lost))
        self._times.append(t)
        err, out = self._err, self._out
        np.subtract(y, self.target, err)
        np.greater(np.abs(err, self._abs), self.band, out)
        # pre: row before the pulse (its index below the first one at or after the pulse), per vehicle;
        # the same for every vehicle while t is before the earliest or at / after the latest pulse.
        all_pre = t < self._pulse_first
        none_pre = not (t < self._pulse_last)
        pre = None if all_pre or none_pre else t < self.pulse_s
        # last tick outside the band, kept as k + 1 (0: never) by a max: k only grows, and a masked
        # copy costs as much per element as a sin.
        # (Skipped when every response is inside its band: the max would keep every entry.)
        k1 = self._k1
        outside = _nnz(out)
        if not none_pre:
            if all_pre:
                self._all_pre_rows += 1
            else:
                self.pre_count += pre
            if outside:
                np.multiply(out if all_pre else out & pre, k + 1, k1)
                np.maximum(self._last_pre1, k1, out=self._last_pre1)
            np.multiply(err, self.sign, err)
            if all_pre:
                np.fmax(self.over, err, self.over)  # err where err > over (NaN ignored)
            else:
                _copyto(self.over, err, where=pre & (err > self.over))
        if none_pre:
            if outside:
                np.multiply(out, k + 1, k1)
                np.maximum(self._last_post1, k1, out=self._last_post1)
        elif not all_pre and outside:
            np.multiply(out & ~pre, k + 1, k1)
            np.maximum(self._last_post1, k1, out=self._last_post1)
        # Torque extremes kept per rotor (reduced over the rotors in finish); saturated ticks counted here.
        sat = np.greater(tau_cmd, self._tau_h4, self._sat4)
        np.logical_or(sat, np.less(tau_cmd, self._tau_b4, self._sat4b), sat)
        if _nnz(sat):  # (no tick to count when no rotor of any vehicle is saturated)
            self.sat_ticks += np.logical_or.reduce(sat, axis=0, out=self._g1)
        np.maximum(self._peak_cmd4, tau_cmd, out=self._peak_cmd4)
        np.minimum(self._min_cmd4, tau_cmd, out=self._min_cmd4)
        np.maximum(self._peak_app4, tau_app, out=self._peak_app4)
        np.minimum(self._min_app4, tau_app, out=self._min_app4)
        self.count = k + 1

    def finish(self) -> dict[str, np.ndarray]:
        """Flat arrays, one per metric: '<axis>.<key>' (NaN where flight_metrics says None), torque
        entries 'torque.<key>', Table 3 rows 'table3.<row>' (bool) and 'pass' (bool)."""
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
            rec_ok = (pre < n_rows) & ~step_zero[a] & (lpo < n_rows - 1)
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
        res["torque.saturated_time_s"] = self.sat_ticks * dt
        res["torque.applied_within_bounds"] = self.within.copy()
        ok = np.ones(self.within.shape, dtype=bool)
        for key, limit in TABLE3.items():
            for axis in ("x", "y", "z"):
                v = res[f"{axis}.{key}"]
                row = ~np.isnan(v) & (v < limit)
                res[f"table3.{key}:{axis}"] = row
                ok &= row
        res["table3.torque_bounded"] = self.within.copy()
        ok &= self.within
        if _LOST_TILT is not None:
            res["control_lost_at_s"] = self.control_lost.copy()
            ok &= np.isnan(self.control_lost)
        res["pass"] = ok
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
    out["table3"] = {k.split(".", 1)[1]: bool(v[i]) for k, v in res.items() if k.startswith("table3.")}
    out["pass"] = bool(res["pass"][i])
    return out
