"""Part 1 of the study: presets over a grid of torque bound and pulse size; tables and plots."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

from ground.study.flights import (
    DURATION,
    LOST_END_M,
    LOST_M,
    PRESETS,
    PULSE_SCALE,
    QUICK_PULSE,
    QUICK_TAU_H,
    TAU_H,
    UNBOUNDED,
    bounds,
    make_cfg,
    pulse_overrides,
)

# ----------------------------------------------------------------------------------------------------
# Part 1: the sweep


def sweep_jobs(quick: bool) -> list[dict[str, Any]]:
    taus = QUICK_TAU_H if quick else TAU_H
    scales = QUICK_PULSE if quick else PULSE_SCALE
    jobs = []
    for preset in PRESETS:
        for th in taus:
            for sc in scales:
                jobs.append(
                    {
                        "preset": preset,
                        "scale": sc,
                        "overrides": {**bounds(th), **pulse_overrides(preset, sc)},
                    }
                )
    return jobs


SWEEP_FIELDS = (
    "preset",
    "tau_h",
    "tau_b",
    "scale",
    "pulse_n",
    "status",
    "failed",
    "settle_x",
    "settle_y",
    "settle_z",
    "over_x",
    "over_y",
    "over_z",
    "rec_x",
    "rec_y",
    "rec_z",
    "peak_cmd_nm",
    "min_cmd_nm",
    "sat_time_s",
    "end_err_m",
    "lost_at_s",
    "wall_s",
)


def _f(v: Any, nd: int = 2) -> str:
    if v is None:
        return "-"
    if isinstance(v, float):
        if not math.isfinite(v):
            return str(v)
        if abs(v) >= 1e4 or (v != 0 and abs(v) < 10**-nd):
            return f"{v:.2g}"
        return f"{v:.{nd}f}"
    return str(v)


def _tau(th: float) -> str:
    return "unbounded" if th >= UNBOUNDED else f"{th:g}"


def _cell(r: dict[str, Any]) -> str:
    st = r["status"]
    if st == "pass":
        return "**pass**"
    if st in ("diverged", "lost"):
        return st.upper()
    short = {
        "settling_time_s": "settle",
        "overshoot_pct": "over",
        "recovery_time_s": "rec",
        "torque_bounded": "torque",
    }
    fails: dict[str, list[str]] = {}
    for item in r["failed"].split():
        if ":" in item:
            k, a = item.split(":")
            fails.setdefault(short[k], []).append(a)
        else:
            fails.setdefault(short[item], [])
    return "fail: " + "; ".join(f"{k} {''.join(v)}".strip() for k, v in fails.items())


def sweep_markdown(rows: list[dict[str, Any]]) -> str:
    out = []
    scales = sorted({r["scale"] for r in rows})
    taus = sorted({r["tau_h"] for r in rows})
    pulse0 = rows[0]["pulse_n"] / rows[0]["scale"]
    out.append(
        f"Status per preset, tau_h (rows) x pulse (columns, multiples of {pulse0:.3f} N on x, y "
        f"and z for 0.1 s at 5 s). `pass` = every Table 3 row; `fail: over xy; rec z` = the rows "
        f"missed and on which axes; LOST = at some time more than {LOST_M:g} m beyond the "
        f"start-to-setpoint span on an axis, or more than {LOST_END_M:g} m off at the end; DIVERGED = the "
        f"plant's state blew up (`vfc sim` reports `diverged_at_s`).\n"
    )
    for preset in PRESETS:
        sel = {(r["tau_h"], r["scale"]): r for r in rows if r["preset"] == preset}
        if not sel:
            continue
        out.append(f"**{preset}**\n")
        out.append("| tau_h (N m) | " + " | ".join(f"{s:g}x ({s * pulse0:.2f} N)" for s in scales) + " |")
        out.append("|---|" + "---|" * len(scales))
        for th in taus:
            out.append(
                f"| {_tau(th)} | "
                + " | ".join(_cell(sel[(th, s)]) if (th, s) in sel else "" for s in scales)
                + " |"
            )
        out.append("")
    out.append(
        "Measured values at the default pulse (1x): settling time and overshoot of the step, "
        "recovery after the pulse (worst axis of x, y, z; `-` = never reached), peak commanded "
        "motor torque, time with any commanded torque outside the bounds.\n"
    )
    out.append(
        "| preset | tau_h (N m) | status | settle x/y/z (s) | overshoot x/y/z (%) | recovery x/y/z (s)"
        " | peak cmd (N m) | saturated (s) |"
    )
    out.append("|---|---|---|---|---|---|---|---|")
    for preset in PRESETS:
        for r in sorted(
            (r for r in rows if r["preset"] == preset and r["scale"] == 1.0), key=lambda r: r["tau_h"]
        ):
            out.append(
                f"| {preset} | {_tau(r['tau_h'])} | {r['status']} | "
                + "/".join(_f(r[f"settle_{a}"]) for a in "xyz")
                + " | "
                + "/".join(_f(r[f"over_{a}"], 1) for a in "xyz")
                + " | "
                + "/".join(_f(r[f"rec_{a}"]) for a in "xyz")
                + " | "
                + f"{_f(r['peak_cmd_nm'], 3)} | {_f(r['sat_time_s'])} |"
            )
    return "\n".join(out) + "\n"


def sweep_plot(rows: list[dict[str, Any]], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.colors import ListedColormap

    from vfc.report import save_figure

    code = {"pass": 0, "fail": 1, "lost": 2, "diverged": 3}
    cmap = ListedColormap(["#4caf50", "#ffb74d", "#e57373", "#8e24aa"])
    scales = sorted({r["scale"] for r in rows})
    taus = sorted({r["tau_h"] for r in rows})
    presets = [p for p in PRESETS if any(r["preset"] == p for r in rows)]
    fig, axes = plt.subplots(1, len(presets), figsize=(3.4 * len(presets), 3.6), sharey=True)
    for ax, preset in zip(axes, presets):
        sel = {(r["tau_h"], r["scale"]): r for r in rows if r["preset"] == preset}
        grid = [[code.get(sel[(th, s)]["status"], 3) for th in taus] for s in scales]
        ax.imshow(grid, cmap=cmap, vmin=-0.5, vmax=3.5, origin="lower", aspect="auto")
        for i, s in enumerate(scales):
            for j, th in enumerate(taus):
                r = sel[(th, s)]
                txt = {"pass": "P", "lost": "L", "diverged": "D"}.get(r["status"])
                if txt is None:
                    ks = {k.split(":")[0] for k in r["failed"].split()}
                    txt = "".join(
                        c
                        for k, c in (
                            ("settling_time_s", "s"),
                            ("overshoot_pct", "o"),
                            ("recovery_time_s", "r"),
                        )
                        if k in ks
                    )
                ax.text(j, i, txt, ha="center", va="center", fontsize=8)
        ax.set_xticks(
            range(len(taus)), [("inf" if t >= UNBOUNDED else f"{t:g}") for t in taus], rotation=45, fontsize=8
        )
        ax.set_yticks(range(len(scales)), [f"{s:g}x" for s in scales], fontsize=8)
        ax.set_title(preset, fontsize=10)
        ax.set_xlabel("tau_h (N m)", fontsize=9)
    axes[0].set_ylabel("pulse (x 1.304 N)", fontsize=9)
    fig.suptitle("Table 3: P pass, s/o/r settling/overshoot/recovery failed, L lost, D diverged", fontsize=9)
    save_figure(fig, path.parent, path.name)


def flight_plots(out: Path) -> list[str]:
    """Position and commanded torque of four flights: paper (tau_h 0.1 and unbounded), paper+jr
    unbounded, consistent (tau_h 0.1)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from vfc.report import save_figure
    from vfc.sim import simulate

    cases = [
        ("paper, tau_h 0.1", "paper", 0.1, "tab:red"),
        ("paper, unbounded", "paper", UNBOUNDED, "tab:orange"),
        ("paper+jr, unbounded", "paper+jr", UNBOUNDED, "tab:blue"),
        ("consistent, tau_h 0.1", "consistent", 0.1, "tab:green"),
    ]
    data = []
    for label, preset, th, color in cases:
        res = simulate(make_cfg(preset, bounds(th)), DURATION)
        data.append(
            (
                label,
                color,
                {
                    c: res.column(c)
                    for c in ("t", "x", "y", "z", "x_d", "y_d", "z_d", "yaw", "tau_cmd1", "tau1")
                },
            )
        )
    fig, axes = plt.subplots(4, 1, figsize=(7, 8), sharex=True)
    for ax, a in zip(axes, ("x", "y", "z", "yaw")):
        for label, color, c in data:
            ax.plot(c["t"], c[a], color=color, lw=1, label=label)
        if a != "yaw":
            ax.axhline(data[0][2][a + "_d"][0], color="k", ls="--", lw=0.8)
            ax.set_ylim(-0.3, 2.0 * data[0][2][a + "_d"][0])
        else:
            ax.axhline(0.1, color="k", ls="--", lw=0.8)
            ax.set_ylim(-0.5, 0.7)
        ax.axvline(5.0, color="grey", lw=0.6)
        ax.set_ylabel(f"{a} ({'rad' if a == 'yaw' else 'm'})")
    axes[0].legend(fontsize=7, ncol=2, loc="upper right")
    axes[-1].set_xlabel("t (s); pulse at 5 s; dashed: setpoint; axes clipped")
    save_figure(fig, out, "flights.png")
    fig, ax = plt.subplots(figsize=(7, 3.2))
    for label, color, c in data:
        ax.plot(c["t"], [abs(v) + 1e-6 for v in c["tau_cmd1"]], color=color, lw=0.8, label=label)
    ax.axhline(0.1, color="k", ls="--", lw=0.8, label="tau_h = 0.1 N m")
    ax.axhline(0.0211, color="grey", ls=":", lw=0.8, label="hover torque 0.0211 N m")
    ax.set_yscale("log")
    ax.set_ylabel("|tau_cmd1| (N m)")
    ax.set_xlabel("t (s)")
    ax.legend(fontsize=7, ncol=2)
    save_figure(fig, out, "torques.png")
    return ["flights.png", "torques.png"]
