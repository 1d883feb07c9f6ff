"""summary.json and the one-line verdict: Table 3 pass rates, losses, metric percentiles."""

from __future__ import annotations

import numpy as np

PERCENTILES = (5, 25, 50, 75, 95)


def summarize(res: dict[str, np.ndarray], meta: dict) -> dict:
    """summary.json: pass rate (fraction) of every Table 3 row and overall, metric percentiles."""
    n = len(res["pass"])
    measured = np.asarray(res.get("recovery_measured", np.ones(n, dtype=bool)), dtype=bool)
    rows: dict[str, float | None] = {}
    for k, v in res.items():
        if k.startswith("table3."):
            row = k.split(".", 1)[1]
            use = measured if row.startswith("recovery_time_s") else np.ones(n, dtype=bool)
            rows[row] = float(np.mean(v[use])) if use.any() else None  # None: no vehicle measured it
    pct: dict[str, dict] = {}
    for k, v in res.items():
        if k.startswith("table3.") or k == "pass" or v.dtype == bool:
            continue
        vals = np.asarray(v, dtype=float)
        ok = vals[~np.isnan(vals)]
        entry = {"defined": int(ok.size), "undefined": int(n - ok.size)}
        if ok.size:
            entry.update({f"p{q}": float(np.percentile(ok, q)) for q in PERCENTILES})
            entry["min"], entry["max"] = float(ok.min()), float(ok.max())
        pct[k] = entry
    out = {
        **meta,
        "n": n,
        "recovery_measured": int(measured.sum()),
        "pass_rate": float(np.mean(res["pass"][measured])) if measured.any() else None,
        "lost_rate": float(np.mean(~np.isnan(res["lost_at_s"]))),
        "table3_pass_rate": rows,
        "percentiles": pct,
    }
    if "survived" in res:  # vfc.metrics.arrival_metrics: the setpoint step's outcome
        out["survival_rate"] = float(np.mean(res["survived"]))
        out["arrival_rate"] = float(np.mean(res["arrived"]))
    return out


def verdict(summary: dict) -> str:
    """The Monte Carlo result in one line: the all-rows pass rate, losses and the weakest row, or why
    recovery (and so the verdict) was not measured."""
    from vfc.metrics import not_measured_reason

    rates = {k: v for k, v in summary["table3_pass_rate"].items() if v is not None}
    weakest = min(rates, key=rates.get) if rates else None
    tail = f"; weakest row {weakest} {rates[weakest]:.1%}" if weakest else ""
    lost = f"diverged {summary['lost_rate']:.1%}"  # the simulation itself; survived: no loss of control
    if "survival_rate" in summary:
        lost += f"; survived {summary['survival_rate']:.1%}, arrived {summary['arrival_rate']:.1%}"
    n, m = summary["n"], summary.get("recovery_measured", summary["n"])
    if summary["pass_rate"] is None:
        why = not_measured_reason(
            summary.get("pulse_s"), summary.get("duration_s"), summary.get("pulse_end_s")
        )
        return f"{why}: Table 3 not scored; {lost}{tail.replace('weakest row', 'weakest measured row')}"
    part = "" if m == n else f" of the {m} whose recovery was measured"
    return f"all Table 3 rows met by {summary['pass_rate']:.1%}{part}; {lost}{tail}"


def about(wall_s: float) -> str:
    """A run's wall time as the docs say it: whole minutes, or tens of seconds under a minute and a half."""
    return f"{wall_s / 60:.0f} min" if wall_s >= 90 else f"{max(10, round(wall_s, -1)):.0f} s"
