"""Table 3 metrics from a flight: settling time, overshoot, recovery after the pulse, torque use.

Definitions (docs/paper-reproduction.md): the step is setpoint minus initial value; the band is 2 % of
|step|. Settling time is the first time after which the response stays in the band until the pulse;
overshoot is the largest excursion past the setpoint before the pulse, in % of |step|; recovery time
is from the pulse start until the response re-enters the band for good (0 when it never leaves).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

BAND = 0.02
LOST_TILT_RAD = 1.5707963267948966  # past 90 degrees of roll or pitch the vehicle has flipped
LOST_DISTANCE_M = 10.0  # farther than this beyond the start-to-setpoint distance: flown away
TABLE3 = {"settling_time_s": 2.0, "overshoot_pct": 5.0, "recovery_time_s": 0.5}
# How reports name each Table 3 row: (label, unit, the paper's claim).
TABLE3_LABELS = {
    "settling_time_s": ("Settling time (2 %)", "s", "< 2 s"),
    "overshoot_pct": ("Overshoot", "%", "< 5 %"),
    "recovery_time_s": ("Recovery after pulse", "s", "< 0.5 s"),
}


@dataclass(frozen=True, slots=True)
class AxisMetrics:
    settling_time_s: float | None
    overshoot_pct: float | None
    recovery_time_s: float | None


def axis_metrics(t: Sequence[float], y: Sequence[float], target: float, pulse_s: float) -> AxisMetrics:
    """Metrics of one axis; None where the quantity is undefined or never reached."""
    n = len(t)
    step = target - y[0]
    if n == 0 or step == 0.0:
        return AxisMetrics(None, None, None)
    band = BAND * abs(step)
    sign = 1.0 if step > 0 else -1.0
    pre = next((i for i in range(n) if t[i] >= pulse_s), n)  # first index at or after the pulse
    settle: float | None = None
    last_out = -1
    for i in range(pre):
        if abs(y[i] - target) > band:
            last_out = i
    if pre > 0 and last_out < pre - 1:
        settle = t[last_out + 1] - t[0]
    over = max(0.0, max(((y[i] - target) * sign for i in range(pre)), default=0.0)) / abs(step) * 100.0
    recovery: float | None = None
    if pre < n:
        last_out = -1
        for i in range(pre, n):
            if abs(y[i] - target) > band:
                last_out = i
        if last_out < 0:
            recovery = 0.0
        elif last_out < n - 1:
            recovery = t[last_out + 1] - t[pre]
    return AxisMetrics(settle, over, recovery)


def flight_metrics(cols: dict[str, Sequence[float]], pulse_s: float, tau_h: float, tau_b: float) -> dict:
    """metrics.json content from telemetry columns (names as in telemetry.csv)."""
    t = cols["t"]
    out: dict = {}
    for axis, target_col in (("x", "x_d"), ("y", "y_d"), ("z", "z_d"), ("yaw", "yaw_d")):
        m = axis_metrics(t, cols[axis], cols[target_col][0], pulse_s)
        out[axis] = {
            "settling_time_s": m.settling_time_s,
            "overshoot_pct": m.overshoot_pct,
            "recovery_time_s": m.recovery_time_s,
        }
    cmd = [cols[f"tau_cmd{i}"] for i in range(1, 5)]
    app = [cols[f"tau{i}"] for i in range(1, 5)]
    dt = (t[-1] - t[0]) / (len(t) - 1) if len(t) > 1 else 0.0
    sat_ticks = sum(1 for k in range(len(t)) if any(c[k] > tau_h or c[k] < tau_b for c in cmd))
    within = all(tau_b <= v <= tau_h for a in app for v in a)
    out["torque"] = {
        "tau_h": tau_h,
        "tau_b": tau_b,
        "peak_commanded_nm": max(max(c) for c in cmd),
        "min_commanded_nm": min(min(c) for c in cmd),
        "peak_applied_nm": max(max(a) for a in app),
        "min_applied_nm": min(min(a) for a in app),
        "saturated_time_s": sat_ticks * dt,
        "applied_within_bounds": within,
    }
    rows = {}
    for key, limit in TABLE3.items():
        for axis in ("x", "y", "z"):
            v = out[axis][key]
            rows[f"{key}:{axis}"] = v is not None and v < limit
    rows["torque_bounded"] = within
    out["control_lost_at_s"] = control_lost_at(cols)
    out["table3"] = rows
    out["pass"] = all(rows.values()) and out["control_lost_at_s"] is None
    return out


def control_lost_at(cols: dict[str, Sequence[float]]) -> float | None:
    """First time the vehicle flipped (|roll| or |pitch| > 90 deg) or flew LOST_DISTANCE_M beyond the
    start-to-setpoint distance from its setpoint; None when it never did. A loss of control, whether
    or not the numbers blew up."""
    t, x, y, z = cols["t"], cols["x"], cols["y"], cols["z"]
    xd, yd, zd = cols["x_d"], cols["y_d"], cols["z_d"]
    roll, pitch = cols["roll"], cols["pitch"]
    if not t:
        return None
    span = ((xd[0] - x[0]) ** 2 + (yd[0] - y[0]) ** 2 + (zd[0] - z[0]) ** 2) ** 0.5
    limit = (span + LOST_DISTANCE_M) ** 2
    for k in range(len(t)):
        if abs(roll[k]) > LOST_TILT_RAD or abs(pitch[k]) > LOST_TILT_RAD:
            return t[k]
        if (x[k] - xd[k]) ** 2 + (y[k] - yd[k]) ** 2 + (z[k] - zd[k]) ** 2 > limit:
            return t[k]
    return None
