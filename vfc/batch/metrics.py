"""Table 3 metrics of N flights from their scoring vectors: vfc.metrics.flight_metrics and
arrival_metrics without the history.

A flight of 10^4 ticks times 10^4 vehicles does not fit in memory as telemetry, so the compiled flight
loop scores each row as it flies it (vfc.core.scoring.score_row, the definitions of vfc/metrics.py row
by row); `finish` turns the scoring vectors into exactly the numbers flight_metrics gives for the same
rows (tested). `MetricsAccumulator` feeds rows made elsewhere (the tests' synthetic series) through the
same scorer.
"""

from __future__ import annotations

import math

import numpy as np

from vfc.core.layout import (
    M_LAST_FAR1,
    M_LAST_POST1,
    M_LAST_PRE1,
    M_LOST_AT,
    M_MIN_APP,
    M_MIN_CMD,
    M_MIN_COS,
    M_OVER,
    M_PEAK_APP,
    M_PEAK_CMD,
    M_PRE,
    M_PULSE,
    M_ROWS,
    M_SAT,
    M_SAT_LAST,
    M_SIZE,
    M_STEP,
    M_TARGET,
    M_TAU_B,
    M_TAU_H,
)
from vfc.metrics import ARRIVE_HOLD_S, TABLE3

AXES = ("x", "y", "z", "yaw")
KEYS = ("settling_time_s", "overshoot_pct", "recovery_time_s")


def start(ms: np.ndarray, target, pulse_s, tau_h, tau_b) -> None:
    """Scoring vectors ms (N, M_SIZE) before the first row: target (4, N) x_d, y_d, z_d, yaw_d; the pulse
    start (s, NaN: none) and the torque bounds (N m), each (N,) or one for all."""
    ms[:] = 0.0
    ms[:, M_TARGET : M_TARGET + 4] = np.asarray(target, dtype=float).T
    ms[:, M_PULSE], ms[:, M_TAU_H], ms[:, M_TAU_B] = pulse_s, tau_h, tau_b
    ms[:, M_OVER : M_OVER + 4] = -np.inf
    ms[:, M_MIN_COS] = 1.0
    ms[:, M_LOST_AT] = np.nan
    ms[:, M_PEAK_CMD], ms[:, M_MIN_CMD] = -np.inf, np.inf
    ms[:, M_PEAK_APP], ms[:, M_MIN_APP] = -np.inf, np.inf


def _index(m: np.ndarray) -> np.ndarray:
    return m.astype(np.int64)


def finish(ms: np.ndarray, times: np.ndarray, pulse_end_s) -> dict[str, np.ndarray]:
    """Flat arrays, one per metric, from the scoring vectors of flights sampled at `times` (s, every
    row's): '<axis>.<key>' (NaN where flight_metrics says None), torque entries 'torque.<key>', Table 3
    rows 'table3.<row>' (bool), 'pass' (bool), and arrival_metrics' entries; pulse_end_s: when each
    vehicle's pulse ends (recovery is measured only when the run gets there)."""
    n_rows = int(ms[0, M_ROWS]) if len(ms) else 0
    if n_rows == 0:
        raise ValueError("no rows were scored")
    if len(times) != n_rows or not np.all(ms[:, M_ROWS] == n_rows):
        raise ValueError(f"{len(times)} times for {n_rows} scored rows")
    times = np.asarray(times, dtype=float)
    last = n_rows - 1
    pulse_end = np.broadcast_to(np.asarray(pulse_end_s, dtype=float), (len(ms),))
    tau_h, tau_b = ms[:, M_TAU_H].copy(), ms[:, M_TAU_B].copy()
    pre = _index(ms[:, M_PRE])
    t0 = times[0]
    res: dict[str, np.ndarray] = {}
    for a, axis in enumerate(AXES):
        step = ms[:, M_STEP + a]
        step_zero = step == 0.0
        lop = _index(ms[:, M_LAST_PRE1 + a]) - 1
        settle_ok = (pre > 0) & (lop < pre - 1) & ~step_zero
        settle = np.where(settle_ok, times[np.clip(lop + 1, 0, last)] - t0, np.nan)
        # over = max(0, max(...)) / |step| * 100 (an empty pre-pulse part gives 0)
        over_raw = ms[:, M_OVER + a]
        ov = np.where(over_raw > 0.0, over_raw, 0.0)
        with np.errstate(all="ignore"):
            over = np.where(step_zero, np.nan, ov / np.abs(step) * 100.0)
        lpo = _index(ms[:, M_LAST_POST1 + a]) - 1
        t_pre = times[np.clip(pre, 0, last)]
        rec = np.where(lpo < 0, 0.0, times[np.clip(lpo + 1, 0, last)] - t_pre)
        rec_ok = (pre < last) & (times[-1] >= pulse_end) & ~step_zero & (lpo < last)
        res[f"{axis}.settling_time_s"] = settle
        res[f"{axis}.overshoot_pct"] = over
        res[f"{axis}.recovery_time_s"] = np.where(rec_ok, rec, np.nan)
    dt = (times[-1] - times[0]) / last if n_rows > 1 else 0.0
    within = (ms[:, M_MIN_APP] >= tau_b) & (ms[:, M_PEAK_APP] <= tau_h)
    res["torque.tau_h"] = tau_h
    res["torque.tau_b"] = tau_b
    res["torque.peak_commanded_nm"] = ms[:, M_PEAK_CMD].copy()
    res["torque.min_commanded_nm"] = ms[:, M_MIN_CMD].copy()
    res["torque.peak_applied_nm"] = ms[:, M_PEAK_APP].copy()
    res["torque.min_applied_nm"] = ms[:, M_MIN_APP].copy()
    # (a row's command acts until the next row: the last row's over no time)
    res["torque.saturated_time_s"] = (_index(ms[:, M_SAT]) - _index(ms[:, M_SAT_LAST])) * dt
    res["torque.applied_within_bounds"] = within
    # Rows scored as flight_metrics scores them: none after a loss of control, recovery only when the
    # run saw the pulse through (False here, None in vehicle_dict; `recovery_measured` says).
    lost_at = ms[:, M_LOST_AT].copy()
    flying = np.isnan(lost_at)
    measured = (pre < last) & (times[-1] >= pulse_end)
    res["recovery_measured"] = measured
    ok = flying & measured
    for key, limit in TABLE3.items():
        for axis in ("x", "y", "z"):
            v = res[f"{axis}.{key}"]
            row = ~np.isnan(v) & (v < limit) & flying
            res[f"table3.{key}:{axis}"] = row
            ok &= row
    res["table3.torque_bounded"] = within & flying
    ok &= within
    res["control_lost_at_s"] = lost_at
    res["pass"] = ok
    # arrival_metrics (survived here: no loss of control; the caller adds the plant's divergence).
    a = _index(ms[:, M_LAST_FAR1])  # the first row of the final stretch within ARRIVE_M
    there = a < n_rows
    t_a = times[np.clip(a, 0, last)]
    res["survived"] = flying.copy()
    res["arrived"] = flying & there & (times[-1] - t_a >= ARRIVE_HOLD_S - 1e-9)
    res["arrival_time_s"] = np.where(there, t_a - t0, np.nan)
    # (libm's acos, as arrival_metrics: numpy's SIMD arccos may differ from it in the last bit)
    res["peak_tilt_rad"] = np.array([math.acos(c) for c in np.clip(ms[:, M_MIN_COS], -1.0, 1.0).tolist()])
    return res


class MetricsAccumulator:
    """Scoring of rows made elsewhere, N vehicles at a time: `add` every telemetry row, then `finish`."""

    def __init__(self, target, pulse_s, tau_h, tau_b, pulse_end_s=None) -> None:
        target = np.asarray(target, dtype=float)  # (4, N): x_d, y_d, z_d, yaw_d
        self.ms = np.empty((target.shape[1], M_SIZE))
        start(self.ms, target, pulse_s, tau_h, tau_b)
        self.pulse_end_s = pulse_s if pulse_end_s is None else pulse_end_s
        self.times: list[float] = []

    def add(self, t: float, y: np.ndarray, tau_cmd: np.ndarray, tau_app: np.ndarray, tilt: np.ndarray):
        """One row: time t (s), responses y (4, N) as (x, y, z, yaw), torques (4, N) commanded and
        applied, tilt (2, N) roll and pitch."""
        from vfc.core.scoring import score_rows

        f = np.ascontiguousarray
        score_rows(self.ms, float(t), f(y, dtype=float), f(tilt, dtype=float), f(tau_cmd, dtype=float),
                   f(tau_app, dtype=float))  # fmt: skip
        self.times.append(float(t))

    def finish(self) -> dict[str, np.ndarray]:
        """The metrics of the rows added (see `finish`)."""
        return finish(self.ms, np.array(self.times), self.pulse_end_s)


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
