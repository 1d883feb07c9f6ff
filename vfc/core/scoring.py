"""Table 3 scoring in the compiled core: vfc.metrics' definitions applied one telemetry row at a time,
so a batch of N flights is scored inside its flight loop without keeping or copying the rows.

`score_row` takes one vehicle's row (the values vfc.sim writes to telemetry.csv) into its scoring
vector (layout M_*); vfc.batch.metrics turns the vectors into the numbers vfc.metrics.flight_metrics
and arrival_metrics give for the same rows (tests/batch_cases.py, tests/test_scoring.py check).
"""

from __future__ import annotations

import math

from vfc.core.layout import (
    M_BAND,
    M_LAST_FAR1,
    M_LAST_POST1,
    M_LAST_PRE1,
    M_LOST_AT,
    M_LOST_LIMIT,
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
    M_SIGN,
    M_STEP,
    M_TARGET,
    M_TAU_B,
    M_TAU_H,
)
from vfc.jit import jit, prange
from vfc.metrics import ARRIVE_M2, BAND, LOST_DISTANCE_M, LOST_TILT_RAD

# cos(r) cos(p) >= 1 - (r^2 + p^2) / 2 >= 1 - tmax^2 for tmax = max(|r|, |p|): a row whose bound, less
# this slack (far above the few ulps of the products), is not below the minimum cannot lower it.
TILT_SLACK = 1e-12


@jit
def _first_row(m, y0, y1, y2, y3) -> None:
    """The step, band and sign of each response and the loss-of-control distance, from the first row."""
    for a, v in enumerate((y0, y1, y2, y3)):
        step = m[M_TARGET + a] - v
        m[M_STEP + a] = step
        m[M_BAND + a] = BAND * abs(step)
        m[M_SIGN + a] = 1.0 if step > 0 else -1.0
    d0, d1, d2 = m[M_TARGET] - y0, m[M_TARGET + 1] - y1, m[M_TARGET + 2] - y2
    span = math.sqrt(d0 * d0 + d1 * d1 + d2 * d2)
    lim = span + LOST_DISTANCE_M
    m[M_LOST_LIMIT] = lim * lim


@jit
def _extremes(m, peak: int, least: int, v: float) -> None:
    """m[peak] = max(m[peak], v), m[least] = min(m[least], v), NaN propagating (as numpy's max, min)."""
    hi, lo = m[peak], m[least]
    if hi == hi and not v <= hi:
        m[peak] = v
    if lo == lo and not v >= lo:
        m[least] = v


@jit
def score_row(m, t, y0, y1, y2, y3, roll, pitch, c1, c2, c3, c4, a1, a2, a3, a4) -> None:
    """One row: time t (s); responses x, y, z (m), yaw (rad); roll, pitch (rad); the commanded torques
    c1-c4 and the applied a1-a4 (N m). The row index is m[M_ROWS] (the first row sets the step)."""
    k = m[M_ROWS]
    if k == 0.0:
        _first_row(m, y0, y1, y2, y3)
    e0, e1, e2, e3 = y0 - m[M_TARGET], y1 - m[M_TARGET + 1], y2 - m[M_TARGET + 2], y3 - m[M_TARGET + 3]
    # arrival_metrics: the last row farther than ARRIVE_M (3-D) from the target
    d2 = (e0 * e0 + e1 * e1) + e2 * e2
    if d2 > ARRIVE_M2:
        m[M_LAST_FAR1] = k + 1.0
    # peak tilt (min of cos roll cos pitch, NaN ignored) and control_lost_at (flipped, or flown away)
    r, p = abs(roll), abs(pitch)
    tmax = r if r > p or r != r else p  # (NaN propagating)
    if tmax == tmax and 1.0 - tmax * tmax - TILT_SLACK < m[M_MIN_COS]:
        c = math.cos(roll) * math.cos(pitch)
        if c < m[M_MIN_COS]:
            m[M_MIN_COS] = c
    if (tmax > LOST_TILT_RAD or d2 > m[M_LOST_LIMIT]) and m[M_LOST_AT] != m[M_LOST_AT]:
        m[M_LOST_AT] = t
    # axis_metrics: the last row outside the band before and after the pulse, the overshoot before it
    pre = t < m[M_PULSE]
    last = M_LAST_PRE1 if pre else M_LAST_POST1
    for a, e in enumerate((e0, e1, e2, e3)):
        if abs(e) > m[M_BAND + a]:
            m[last + a] = k + 1.0
        if pre:
            o = e * m[M_SIGN + a]
            if o > m[M_OVER + a]:  # (NaN ignored)
                m[M_OVER + a] = o
    if pre:
        m[M_PRE] += 1.0
    # torque use: saturated rows, the extremes commanded and applied
    hi, lo = m[M_TAU_H], m[M_TAU_B]
    sat = c1 > hi or c1 < lo or c2 > hi or c2 < lo or c3 > hi or c3 < lo or c4 > hi or c4 < lo
    if sat:
        m[M_SAT] += 1.0
    m[M_SAT_LAST] = 1.0 if sat else 0.0
    for v in (c1, c2, c3, c4):
        _extremes(m, M_PEAK_CMD, M_MIN_CMD, v)
    for v in (a1, a2, a3, a4):
        _extremes(m, M_PEAK_APP, M_MIN_APP, v)
    m[M_ROWS] = k + 1.0


@jit(parallel=True)
def score_rows(ms, t, y, tilt, cmd, app) -> None:
    """One row of every vehicle (y (4, N) x, y, z, yaw; tilt (2, N) roll, pitch; cmd, app (4, N))."""
    for i in prange(ms.shape[0]):
        score_row(
            ms[i], t, y[0, i], y[1, i], y[2, i], y[3, i], tilt[0, i], tilt[1, i],
            cmd[0, i], cmd[1, i], cmd[2, i], cmd[3, i], app[0, i], app[1, i], app[2, i], app[3, i],
        )  # fmt: skip
