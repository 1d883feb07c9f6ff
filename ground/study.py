"""The reproduction study behind docs/paper-reproduction.md (issue 2, item 6).

`ground sweep --out docs/figures` runs two parts and writes everything the document quotes:

* sweep: the presets (`paper`, `paper+jr` = paper with j_r = 2.3e-5, `consistent`) over a grid of the
  motor torque bound tau_h and the pulse size; sweep.csv, sweep.md, sweep.png, flights.png, torques.png.
* notes: one measurement per PAPER-NOTES point that has a number (notes.json, notes.md).

It then rewrites the blocks between `<!-- study:NAME -->` and `<!-- /study:NAME -->` in
docs/paper-reproduction.md with the fresh tables, so the document cannot drift from the code.
Only public pieces of vfc are used (config, simulate, flight_metrics, Plant, Cascade and the pure
control-law functions); the ablations of gaps 7 and 8 use the config switches control.feedforward
(CTL_FF) and control.allocation (CTL_ALLOC = clip).
"""

from __future__ import annotations

import csv
import dataclasses
import itertools
import json
import math
import os
import re
import time
from collections.abc import Callable
from multiprocessing import get_context
from pathlib import Path
from typing import Any

REPO = Path(__file__).resolve().parents[1]
CONFIGS = REPO / "configs"
DURATION = 7.0  # s; the pulse is at 5 s
UNBOUNDED = 1e6  # N m: tau_h = 1e6, tau_b = -1e6 stands for "no saturation"
TAU_H = (0.03, 0.05, 0.08, 0.1, 0.15, 0.3, 1.0, UNBOUNDED)
PULSE_SCALE = (0.5, 1.0, 2.0, 3.0)  # x the preset's pulse (1.304 N = 2 m/s^2 on 0.652 kg)
QUICK_TAU_H = (0.05, 0.1, UNBOUNDED)
QUICK_PULSE = (1.0, 3.0)
LOST_M = 1.0  # m beyond the start-to-setpoint span, on any axis, at any time: "lost control"
LOST_END_M = 0.25  # m of final position error that also counts as "lost control"
JR_FIX = 2.3e-5

PRESETS: dict[str, tuple[str, dict[str, Any]]] = {
    "paper": ("paper.toml", {}),
    "paper+jr": ("paper.toml", {"VEH_JR": JR_FIX}),
    "consistent": ("consistent.toml", {}),
}

# The changes from paper to consistent, as parameter overrides (for the ablation).
CHANGES: dict[str, dict[str, Any]] = {
    "jr": {"VEH_JR": JR_FIX},
    "rotor gains": {"ROT_KAPPA": 10.0, "ROT_K": 50.0},
    "gamma2": {"ATT_GAMMA_R": 10.0, "ATT_GAMMA_P": 10.0, "ATT_GAMMA_Y": 15.0},
    "euler": {"ATT_KINEMATICS": "euler"},
    "antiwindup": {"CTL_ANTIWINDUP": True},
}


# ----------------------------------------------------------------------------------------------------
# Configs and single flights


def bounds(tau_h: float) -> dict[str, Any]:
    """Overrides for a torque bound; UNBOUNDED also opens the lower bound."""
    return {"SCN_TAU_H": tau_h, "SCN_TAU_B": -UNBOUNDED if tau_h >= UNBOUNDED else 0.0}


def make_cfg(preset: str, overrides: dict[str, Any] | None = None):
    from vfc import config

    fname, base = PRESETS[preset]
    cfg = config.load(CONFIGS / fname)
    over = {**base, **(overrides or {})}
    if "SCN_TAU_H" in over:  # tau_h first, so that tau_b < tau_h holds at every step
        cfg = config.with_value(cfg, "SCN_TAU_H", over.pop("SCN_TAU_H"))
    for name, value in over.items():
        cfg = config.with_value(cfg, name, value)
    return cfg


def pulse_overrides(preset: str, scale: float) -> dict[str, Any]:
    s = make_cfg(preset).scenario
    return {
        "SCN_PULSE_FX": s.pulse_fx * scale,
        "SCN_PULSE_FY": s.pulse_fy * scale,
        "SCN_PULSE_FZ": s.pulse_fz * scale,
    }


def summarize(cfg, cols: dict[str, list[float]], lost_at: float | None) -> dict[str, Any]:
    """Flat record of one flight: Table 3 metrics (vfc.metrics) plus the study's status."""
    from vfc.metrics import flight_metrics

    s = cfg.scenario
    m = flight_metrics(cols, s.pulse_time, s.tau_h, s.tau_b)
    end = max(abs(cols[a][-1] - cols[a + "_d"][-1]) for a in ("x", "y", "z"))
    # Farthest excursion beyond the start-to-setpoint span, on any axis, at any time.
    away = max(
        max(abs(v - cols[a + "_d"][0]) for v in cols[a]) - abs(cols[a + "_d"][0] - cols[a][0])
        for a in ("x", "y", "z")
    )
    if lost_at is not None:
        status = "diverged"
    elif not (math.isfinite(end) and math.isfinite(away)) or away > LOST_M or end > LOST_END_M:
        status = "lost"
    elif m["pass"]:
        status = "pass"
    else:
        status = "fail"
    rec: dict[str, Any] = {"status": status, "lost_at_s": lost_at, "end_err_m": end, "away_m": away}
    for key, short in (("settling_time_s", "settle"), ("overshoot_pct", "over"), ("recovery_time_s", "rec")):
        for a in ("x", "y", "z"):
            rec[f"{short}_{a}"] = m[a][key]
    rec["over_yaw"] = m["yaw"]["overshoot_pct"]
    rec["settle_yaw"] = m["yaw"]["settling_time_s"]
    tq = m["torque"]
    rec["peak_cmd_nm"] = tq["peak_commanded_nm"]
    rec["min_cmd_nm"] = tq["min_commanded_nm"]
    rec["sat_time_s"] = tq["saturated_time_s"]
    rec["failed"] = " ".join(k for k, ok in m["table3"].items() if not ok)
    return rec


def fly(job: dict[str, Any]) -> dict[str, Any]:
    """One flight (run in a worker): job = {preset, overrides, duration, kind, ...}."""
    t0 = time.perf_counter()
    cfg = make_cfg(job["preset"], job.get("overrides"))
    kind = job.get("kind", "sim")
    duration = job.get("duration", DURATION)
    extra: dict[str, Any] = {}
    if kind == "sim":
        from vfc.sim import simulate

        res = simulate(cfg, duration)
        cols = {c: res.column(c) for c in res.columns}
        lost = res.lost_at_s
    else:
        cols, lost, extra = custom_flight(cfg, duration, kind)
    rec = {
        "label": job.get("label", ""),
        "preset": job["preset"],
        "tau_h": cfg.scenario.tau_h,
        "tau_b": cfg.scenario.tau_b,
        "pulse_n": cfg.scenario.pulse_fx,
        "scale": job.get("scale", 1.0),
    }
    if cols is None:
        rec.update({"status": "skipped", **extra})
    else:
        rec.update(summarize(cfg, cols, lost))
        rec.update(extra)
        if job.get("chatter"):
            rec.update(chatter(cols))
    rec["wall_s"] = time.perf_counter() - t0
    return rec


def chatter(cols: dict[str, list[float]], t0: float = 3.0, t1: float = 4.99) -> dict[str, float]:
    """Chatter of the commanded torque of rotor 1 in hover before the pulse: reversals of its tick-to-tick
    change per second, and the RMS of that change."""
    t, u = cols["t"], cols["tau_cmd1"]
    idx = [i for i in range(len(t)) if t0 <= t[i] <= t1]
    d = [u[i + 1] - u[i] for i in idx[:-1]]
    rev = sum(1 for a, b in itertools.pairwise(d) if a * b < 0.0)
    span = t[idx[-1]] - t[idx[0]]
    return {"reversals_per_s": rev / span, "dtau_rms_nm": math.sqrt(sum(v * v for v in d) / len(d))}


# ----------------------------------------------------------------------------------------------------
# Custom loops: the same loop as vfc.sim.simulate, with probes and an optional re-stated cascade


def run_loop(cfg, duration: float, ctrl_factory=None, probe: Callable | None = None):
    """vfc.sim.simulate's loop with a probe(t, x_before, tau, plant, ctrl, snap) after each update;
    returns (telemetry columns, lost_at_s)."""
    from vfc.control.cascade import Cascade, Gains
    from vfc.plant.dynamics import Plant, PlantParams
    from vfc.scenario import Scenario
    from vfc.sim import COLUMNS

    dt = cfg.sim.dt
    steps = round(duration / dt)
    scn = Scenario.from_config(cfg)
    plant = Plant(PlantParams.from_config(cfg), scn.initial)
    ctrl = (ctrl_factory or Cascade)(Gains.from_config(cfg), plant.x)
    sp = scn.setpoint
    plant.set_disturbance(scn.calm)
    active = False
    lo, hi = cfg.scenario.tau_b, cfg.scenario.tau_h
    rows = []
    last_good = (0.0, 0.0, 0.0, 0.0)
    for k in range(steps + 1):
        t = k * dt
        on = scn.pulse_start_s <= t < scn.pulse_end_s
        if on is not active:
            plant.set_disturbance(scn.pulse if on else scn.calm)
            active = on
        x = plant.x
        snap = (list(ctrl.integ), list(ctrl.z)) if probe else None
        tau = ctrl.update(x, sp, dt)
        if not all(math.isfinite(v) for v in tau):
            tau = last_good
        else:
            last_good = tau
        if probe:
            probe(t, x, tau, plant, ctrl, snap)
        ta = tuple(min(max(v, lo), hi) for v in tau)
        if k < steps:
            plant.step(tau, dt)
        rows.append(
            (
                t,
                x[0],
                x[1],
                x[2],
                *sp.pos_enu_m,
                x[6],
                x[7],
                x[8],
                sp.yaw_rad,
                x[12],
                x[13],
                x[14],
                x[15],
                *tau,
                *ta,
            )
        )
    cols = {c: [r[i] for r in rows] for i, c in enumerate(COLUMNS)}
    return cols, plant.lost_at


def custom_flight(cfg, duration: float, kind: str):
    """kind: 'observer' (observer/gyro probes along the flight)."""
    if kind == "observer":
        return observer_flight(cfg, duration)
    raise ValueError(kind)


def observer_flight(cfg, duration: float):
    """Probe the rotor-1 observer and the gyroscopic torque along a flight (PAPER-NOTES 9, 10)."""
    from vfc.control.cascade import Gains

    g = Gains.from_config(cfg).rot
    v = cfg.vehicle
    lo, hi = cfg.scenario.tau_b, cfg.scenario.tau_h
    dbound = cfg.rotor.d_bound
    st = {
        "n": 0,
        "over_d": 0,
        "max_dg": 0.0,
        "flips": 0,
        "run": 0,
        "max_run": 0,
        "last": 0.0,
        "max_sigma": 0.0,
        "gyro": 0.0,
        "cmd_rp": 0.0,
        "rotor_rp": 0.0,
    }

    def probe(t, x, tau, plant, ctrl, snap):
        integ0, z0 = snap
        e = x[12] - ctrl.w_f[0]
        s = e + g.kappa * integ0[0]
        sigma = s - z0[0]
        dg = (min(max(tau[0], lo), hi) - tau[0]) / g.jr  # Delta Gamma (no rotor disturbance d_i here)
        st["n"] += 1
        st["over_d"] += abs(dg) > dbound
        st["max_dg"] = max(st["max_dg"], abs(dg))
        st["max_sigma"] = max(st["max_sigma"], abs(sigma))
        sg = 1.0 if sigma > 0 else -1.0 if sigma < 0 else 0.0
        if sg != st["last"]:
            st["flips"] += 1
            st["run"] = 0
        st["run"] += 1
        st["max_run"] = max(st["max_run"], st["run"])
        st["last"] = sg
        w1, w2, w3, w4 = x[12:16]
        wg = v.jr * (w2 + w4 - w1 - w3)
        st["gyro"] = max(st["gyro"], abs(wg * x[10]), abs(wg * x[9]))
        st["cmd_rp"] = max(st["cmd_rp"], abs(ctrl.torque_d[0]), abs(ctrl.torque_d[1]))
        lb = v.arm * v.b
        st["rotor_rp"] = max(st["rotor_rp"], lb * abs(w4 * w4 - w2 * w2), lb * abs(w3 * w3 - w1 * w1))

    cols, lost = run_loop(cfg, duration, None, probe)
    dt = cfg.sim.dt
    n = st["n"]
    extra = {
        "dg_over_D_share": st["over_d"] / n,
        "dg_max_rads2": st["max_dg"],
        "D_rads2": dbound,
        "sigma_flips_per_s": st["flips"] / (n * dt),
        "sigma_longest_run_s": st["max_run"] * dt,
        "sigma_max": st["max_sigma"],
        "gyro_peak_nm": st["gyro"],
        "cmd_roll_pitch_peak_nm": st["cmd_rp"],
        "rotor_roll_pitch_peak_nm": st["rotor_rp"],
    }
    return cols, lost, extra


# ----------------------------------------------------------------------------------------------------
# Parallel runner


def run_jobs(jobs: list[dict[str, Any]], workers: int) -> list[dict[str, Any]]:
    if workers <= 1:
        return [fly(j) for j in jobs]
    with get_context("fork" if os.name == "posix" else "spawn").Pool(workers) as pool:
        return pool.map(fly, jobs, chunksize=1)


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
        f"plant's state blew up (vfc reports `lost_at_s`).\n"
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
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


def flight_plots(out: Path) -> list[str]:
    """Position and commanded torque of four flights: paper (tau_h 0.1 and unbounded), paper+jr
    unbounded, consistent (tau_h 0.1)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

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
    fig.tight_layout()
    fig.savefig(out / "flights.png", dpi=90)
    plt.close(fig)
    fig, ax = plt.subplots(figsize=(7, 3.2))
    for label, color, c in data:
        ax.plot(c["t"], [abs(v) + 1e-6 for v in c["tau_cmd1"]], color=color, lw=0.8, label=label)
    ax.axhline(0.1, color="k", ls="--", lw=0.8, label="tau_h = 0.1 N m")
    ax.axhline(0.0211, color="grey", ls=":", lw=0.8, label="hover torque 0.0211 N m")
    ax.set_yscale("log")
    ax.set_ylabel("|tau_cmd1| (N m)")
    ax.set_xlabel("t (s)")
    ax.legend(fontsize=7, ncol=2)
    fig.tight_layout()
    fig.savefig(out / "torques.png", dpi=90)
    plt.close(fig)
    return ["flights.png", "torques.png"]


# ----------------------------------------------------------------------------------------------------
# Part 2: PAPER-NOTES measurements


def notes_jobs(quick: bool) -> list[dict[str, Any]]:
    """Every flight the notes need, labelled 'point/what'."""
    U, B = bounds(UNBOUNDED), bounds(0.1)
    jobs: list[dict[str, Any]] = []

    def add(label, preset, over, **kw):
        jobs.append({"label": label, "preset": preset, "overrides": over, **kw})

    add("ref/consistent", "consistent", B, chatter=True)
    add("ref/paper-unbounded", "paper", U, chatter=True)
    add("1/consistent lambda=paper", "consistent", {**B, "CTL_LAMBDA": "paper"})
    add("1/paper-unbounded lambda=paper", "paper", {**U, "CTL_LAMBDA": "paper"})
    add("1/paper+jr-unbounded lambda=paper", "paper+jr", {**U, "CTL_LAMBDA": "paper"})
    add("ref/paper+jr-unbounded", "paper+jr", U)
    for r in (0.03, 0.1, 0.3, 1.0):
        add(f"3/consistent r1={r:g}", "consistent", {**B, "POS_R_X": r, "POS_R_Y": r, "POS_R_Z": r})
        add(f"3/paper+jr-unbounded r1={r:g}", "paper+jr", {**U, "POS_R_X": r, "POS_R_Y": r, "POS_R_Z": r})
    for r in (0.1, 10.0, 100.0):
        add(f"3/consistent r2={r:g}", "consistent", {**B, "ATT_R_R": r, "ATT_R_P": r, "ATT_R_Y": r})
    for xi in (0.1, 10.0):
        add(f"3/consistent xi2={xi:g}", "consistent", {**B, "ATT_XI_R": xi, "ATT_XI_P": xi, "ATT_XI_Y": xi})
    for cd in (0.0, 0.1):
        add(f"3/consistent cd={cd:g}", "consistent", {**B, "VEH_CD": cd})
    add(
        "5/consistent no limits",
        "consistent",
        {**B, "POS_TILT_MAX": 1.5, "POS_AZ_MIN": 0.1, "POS_ACC_MAX": 1000.0},
    )
    add(
        "5/paper+jr-unbounded no limits",
        "paper+jr",
        {**U, "POS_TILT_MAX": 1.5, "POS_AZ_MIN": 0.1, "POS_ACC_MAX": 1000.0},
    )
    add("6/consistent body", "consistent", {**B, "ATT_KINEMATICS": "body"})
    add("6/paper+jr-unbounded euler", "paper+jr", {**U, "ATT_KINEMATICS": "euler"})
    for wn in (10.0, 20.0, 200.0, 1000.0):
        add(f"7/consistent att_wn={wn:g}", "consistent", {**B, "CTL_ATT_WN": wn})
    for tau in (0.0001, 0.001, 0.02, 0.05):
        add(f"7/consistent rotor_tau={tau:g}", "consistent", {**B, "CTL_ROT_TAU": tau})
    add("7/consistent no feed-forward", "consistent", {**B, "CTL_FF": False})
    add("7/paper+jr-unbounded no feed-forward", "paper+jr", {**U, "CTL_FF": False})
    add("8/consistent per-rotor clip", "consistent", {**B, "CTL_ALLOC": "clip"})
    for th in (0.03, 0.05):
        add(f"8/consistent tau_h={th:g}", "consistent", bounds(th))
        add(f"8/consistent tau_h={th:g} per-rotor clip", "consistent", {**bounds(th), "CTL_ALLOC": "clip"})
    add("8/consistent omega_margin=1", "consistent", {**B, "CTL_W_MARGIN": 1.0})
    add("9/paper tau_h=0.1 observer", "paper", B, kind="observer")
    add("9/paper unbounded observer", "paper", U, kind="observer")
    add("9/paper+jr unbounded observer", "paper+jr", U, kind="observer")
    add("9/consistent observer", "consistent", B, kind="observer")
    add("9/consistent no antiwindup observer", "consistent", {**B, "CTL_ANTIWINDUP": False}, kind="observer")
    add("13/consistent blayer=0.01", "consistent", {**B, "CTL_BLAYER": 0.01}, chatter=True)
    add("13/paper-unbounded blayer=0.01", "paper", {**U, "CTL_BLAYER": 0.01}, chatter=True)
    # Ablation: paper (unbounded) plus one change; consistent (tau_h 0.1) minus one change.
    for name, over in CHANGES.items():
        add(f"A/paper-unbounded + {name}", "paper", {**U, **over})
        back = {k: getattr_default(k) for k in over}
        add(f"A/consistent - {name}", "consistent", {**B, **back})
    if quick:
        keep = ("ref/", "1/consistent", "9/paper tau", "9/consistent observer", "7/consistent no")
        jobs = [j for j in jobs if j["label"].startswith(keep)]
    return jobs


def getattr_default(name: str) -> Any:
    """The paper's value of a parameter (configs/paper.toml)."""
    from vfc import config

    spec = config.PARAMS_BY_NAME[name]
    return config.get_value(make_cfg("paper"), spec)


def analytic_notes() -> dict[str, Any]:
    """Numbers that need no flight: lambda joins, odd roots, hover, u1 at t = 0, rotor time constants,
    loop poles, mixer layout and gyroscopic sign."""
    from vfc.control.nftsm import Lambda, sig
    from vfc.control.position import PositionGains, position_law
    from vfc.plant.dynamics import PlantParams
    from vfc.plant.mixer import mix

    out: dict[str, Any] = {}
    # 1. lambda at e_s, beta = 0.5 (attitude), m/n = 3/5, e_s = 0.01
    for form in ("paper", "scaled"):
        lam = Lambda.make(0.5, 3, 5, 0.01, form)
        es, h = 0.01, 1e-12
        out[f"lambda_{form}"] = {
            "value_below": lam.value(es - h),
            "value_above": lam.value(es),
            "value_jump": lam.value(es) - lam.value(es - h),
            "slope_below": lam.slope(es - h),
            "slope_above": lam.slope(es),
            "slope_jump": lam.slope(es) - lam.slope(es - h),
            "slope_at_0": lam.slope(0.0),
        }
    # 2. odd roots
    out["odd_root"] = {"sig(-0.5, 0.6)": sig(-0.5, 0.6), "python (-0.5)**0.6": str((-0.5) ** 0.6)}
    # 11. hover
    for preset in ("paper", "consistent"):
        p = PlantParams.from_config(make_cfg(preset))
        wh = p.hover_speed()
        out[f"hover_{preset}"] = {
            "omega_h": wh,
            "thrust_per_rotor_n": p.b * wh * wh,
            "torque_nm": p.hover_torque(),
            "open_loop_tau_s": p.jr / (2 * p.km * wh + p.cv),
        }
    # 5. raw u1 at t = 0 (paper gains, no limits)
    cfg = make_cfg("paper")
    g = PositionGains.from_config(cfg)
    s = cfg.scenario
    u1, _ = position_law(
        (s.x0, s.y0, s.z0),
        (0.0, 0.0, 0.0),
        (s.x_d, s.y_d, s.z_d),
        (0.0, 0.0, 0.0),
        (0.0, 0.0, 0.0),
        (0.0, 0.0, 0.0),
        g,
    )
    norm = math.sqrt(sum(v * v for v in u1))
    out["u1_t0"] = {
        "u1": u1,
        "norm_over_g": norm / cfg.vehicle.gravity,
        "tilt_deg": math.degrees(math.atan2(math.hypot(u1[0], u1[1]), u1[2])),
    }
    # 9. loop poles (linear part: e'' + (alpha + gamma) e' + alpha gamma e; lambda adds its slope to alpha)
    poles = {}
    for preset in ("paper", "consistent"):
        c = make_cfg(preset)
        lam0 = Lambda.make(
            c.attitude.beta_roll, c.attitude.m, c.attitude.n, c.attitude.es, c.control.lambda_form
        ).slope(0.0)
        lamp = Lambda.make(
            c.position.beta_x, c.position.m, c.position.n, c.position.es, c.control.lambda_form
        ).slope(0.0)
        poles[preset] = {
            "rotor": sorted([c.rotor.k, c.rotor.kappa]),
            "attitude_roll_far": sorted([c.attitude.alpha_roll, c.attitude.gamma_roll]),
            "attitude_roll_near_0": sorted([c.attitude.alpha_roll + lam0, c.attitude.gamma_roll]),
            "position_x_far": sorted([c.position.alpha_x, c.position.gamma_x]),
            "position_x_near_0": sorted([c.position.alpha_x + lamp, c.position.gamma_x]),
        }
    out["poles_rad_s"] = poles
    # 12. layout from the mixer: torque of a unit increase of w_i^2
    cfgc = make_cfg("consistent")
    v = cfgc.vehicle
    layout = {}
    for i in range(4):
        w = [0.0] * 4
        w[i] = 1.0
        _, tr, tp, ty = mix(tuple(w), v.b, v.arm, v.km)
        # thrust F at r = (rx, ry, 0): torque (ry F, -rx F, 0) -> rx = -tp/(bF), ry = tr/(bF)
        rx, ry = -tp / v.b, tr / v.b
        pos = {(1, 0): "+x", (-1, 0): "-x", (0, 1): "+y", (0, -1): "-y"}[
            (round(rx / v.arm), round(ry / v.arm))
        ]
        # body yaw reaction = -spin * k_m w^2, so spin = -sign(yaw torque)
        layout[f"rotor{i + 1}"] = {"at": pos, "spin": "+z (CCW from above)" if ty < 0 else "-z (CW)"}
    out["layout"] = layout
    out["gyro_sign"] = gyro_sign_check(cfgc)
    return out


def gyro_sign_check(cfg) -> dict[str, Any]:
    """Torque-free body with spinning rotors (b = k_m = c_v = 0): which total angular momentum
    J Omega + h e3 does the plant conserve, h = +j_r(w1 + w3 - w2 - w4) (rotors 1, 3 spin +z, as the
    mixer's yaw row implies) or its opposite?"""
    from vfc.plant.dynamics import Plant, PlantParams
    from vfc.plant.state import State

    p = dataclasses.replace(
        PlantParams.from_config(cfg), b=0.0, km=0.0, cv=0.0, ground=False, jr=2.3e-5, tau_h=1.0, tau_b=-1.0
    )
    w = (600.0, 300.0, 600.0, 300.0)
    plant = Plant(p, State((0.0, 0.0, 10.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (2.0, -1.0, 0.5), w))

    def mom(x, sign):
        h = sign * p.jr * (x[12] + x[14] - x[13] - x[15])
        lx, ly, lz = p.jx * x[9], p.jy * x[10], p.jz * x[11] + h
        return math.sqrt(lx * lx + ly * ly + lz * lz)

    a0, b0 = mom(plant.x, 1.0), mom(plant.x, -1.0)
    for _ in range(500):
        plant.step((0.0, 0.0, 0.0, 0.0), 0.001)
    a1, b1 = mom(plant.x, 1.0), mom(plant.x, -1.0)
    return {"drift_rotors13_ccw": abs(a1 - a0) / a0, "drift_rotors13_cw": abs(b1 - b0) / b0}


def rotor_step_notes() -> dict[str, Any]:
    """Open-loop (torque step) and closed-loop (speed step, rotor_law) rotor responses in the Plant."""
    from vfc.control.cascade import Gains
    from vfc.control.rotor import rotor_law
    from vfc.plant.dynamics import Plant, PlantParams
    from vfc.plant.state import State

    out: dict[str, Any] = {}
    cases = [
        ("paper jr=2.3e-3", "paper", {}),
        ("paper gains, jr=2.3e-5", "paper", {"VEH_JR": JR_FIX}),
        ("consistent", "consistent", {}),
    ]
    for label, preset, over in cases:
        cfg = make_cfg(preset, {**over, **bounds(UNBOUNDED)})
        p = PlantParams.from_config(cfg)
        wh = p.hover_speed()
        init = State((0.0, 0.0, 50.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (wh,) * 4)
        dt = 0.001
        # open loop: torque +10 % of hover torque
        plant = Plant(dataclasses.replace(p, ground=False), init)
        tq = 1.1 * p.hover_torque()
        w_end = (-p.cv + math.sqrt(p.cv**2 + 4 * p.km * tq)) / (2 * p.km)
        target = wh + 0.632 * (w_end - wh)
        t63 = None
        for k in range(1, 30001):
            plant.step((tq,) * 4, dt)
            if plant.x[12] >= target:
                t63 = k * dt
                break
        # closed loop: speed setpoint +5 rad/s, rotor law with this preset's gains, no filter
        g = Gains.from_config(cfg).rot
        plant = Plant(dataclasses.replace(p, ground=False), init)
        wd = wh + 5.0
        integ, z = 0.0, 0.0
        c63 = None
        last_out = 0.0
        for k in range(1, 10001):
            w = plant.x[12]
            tau, integ, z = rotor_law(w, wd, 0.0, integ, z, g, dt)
            plant.step((tau,) * 4, dt)
            w = plant.x[12]
            if c63 is None and w >= wh + 0.632 * 5.0:
                c63 = k * dt
            if abs(w - wd) > 0.1:  # 2 % of the step
                last_out = k * dt
        out[label] = {"open_loop_t63_s": t63, "closed_loop_t63_s": c63, "closed_loop_settle_2pct_s": last_out}
    return out


def hover_hold_note() -> dict[str, Any]:
    """Start at the setpoint in hover (consistent): first commanded torques and drift over 10 s."""
    from vfc.sim import simulate

    cfg = make_cfg(
        "consistent",
        {
            "SCN_X0": 0.5,
            "SCN_Y0": 0.8,
            "SCN_Z0": 1.0,
            "SCN_YAW0": 0.1,
            "SCN_PULSE_FX": 0.0,
            "SCN_PULSE_FY": 0.0,
            "SCN_PULSE_FZ": 0.0,
        },
    )
    res = simulate(cfg, 10.0)
    first = res.rows[0][res.columns.index("tau_cmd1") : res.columns.index("tau_cmd4") + 1]
    drift = max(max(abs(v - t) for v in res.column(a)) for a, t in (("x", 0.5), ("y", 0.8), ("z", 1.0)))
    return {"tau_cmd_t0": list(first), "max_drift_m_10s": drift}


NOTE_FIELDS = (
    "status",
    "over_x",
    "over_y",
    "over_z",
    "settle_x",
    "settle_y",
    "settle_z",
    "rec_x",
    "rec_y",
    "rec_z",
    "peak_cmd_nm",
)


def notes_markdown(flights: list[dict[str, Any]], an: dict[str, Any]) -> str:
    L: list[str] = []
    la, ls = an["lambda_paper"], an["lambda_scaled"]
    L.append("**Point 1, lambda at e_s = 0.01 (beta = 0.5, m/n = 3/5)**\n")
    L.append("| form | lambda(e_s-) | lambda(e_s+) | jump | slope(e_s-) | slope(e_s+) | slope jump |")
    L.append("|---|---|---|---|---|---|---|")
    for name, d in (("paper", la), ("scaled", ls)):
        L.append(
            f"| {name} | {d['value_below']:.5f} | {d['value_above']:.5f} | {d['value_jump']:.2e} | "
            f"{d['slope_below']:.4f} | {d['slope_above']:.4f} | {d['slope_jump']:.2e} |"
        )
    L.append("")
    od = an["odd_root"]
    L.append(
        f"**Point 2**: sig(-0.5, 0.6) = {od['sig(-0.5, 0.6)']:.6f}; Python's (-0.5)**0.6 = "
        f"{od['python (-0.5)**0.6']} (complex).\n"
    )
    L.append("**Point 11, hover and point 10, open-loop rotor time constant j_r / (2 k_m w_h + c_v)**\n")
    L.append(
        "| preset | omega_h (rad/s) | thrust per rotor (N) | hover torque (N m) | tau_open (s, "
        "formula) | t63 open loop (s, Plant) | t63 closed loop (s) | 2 % settle closed loop (s) |"
    )
    L.append("|---|---|---|---|---|---|---|---|")
    rs = an["rotor_steps"]
    for preset, key in (
        ("paper", "paper jr=2.3e-3"),
        ("paper gains, jr 2.3e-5", "paper gains, jr=2.3e-5"),
        ("consistent", "consistent"),
    ):
        h = an["hover_paper" if preset == "paper" else "hover_consistent"]
        if preset.startswith("paper gains"):
            h = dict(h)
        r = rs[key]
        L.append(
            f"| {preset} | {h['omega_h']:.2f} | {h['thrust_per_rotor_n']:.4f} | {h['torque_nm']:.5f} |"
            f" {h['open_loop_tau_s']:.4f} | {_f(r['open_loop_t63_s'], 3)} | "
            f"{_f(r['closed_loop_t63_s'], 3)} | {_f(r['closed_loop_settle_2pct_s'], 3)} |"
        )
    L.append("")
    hh = an["hover_hold"]
    L.append(
        f"Hover hold (consistent, started at the setpoint, no pulse): first commanded torques "
        f"{', '.join(f'{v:.5f}' for v in hh['tau_cmd_t0'])} N m; largest drift in 10 s "
        f"{hh['max_drift_m_10s']:.2e} m.\n"
    )
    u = an["u1_t0"]
    L.append(
        f"**Point 5**: the paper's position law at t = 0 asks u1 = ({u['u1'][0]:.2f}, {u['u1'][1]:.2f}, "
        f"{u['u1'][2]:.2f}) m/s^2, |u1| = {u['norm_over_g']:.2f} g at a tilt of "
        f"{u['tilt_deg']:.1f} deg.\n"
    )
    L.append(
        "**Point 9, linear loop poles (rad/s)**: rotor s = e + kappa int e with s' = -k s gives "
        "poles k, kappa; the NFTSM loops give alpha (plus lambda's slope near e = 0) and gamma.\n"
    )
    L.append(
        "| preset | rotor | attitude (large e) | attitude (e near 0) | position (large e) | "
        "position (e near 0) |"
    )
    L.append("|---|---|---|---|---|---|")
    for preset, p in an["poles_rad_s"].items():
        L.append(
            f"| {preset} | "
            + " | ".join(
                ", ".join(f"{v:.3g}" for v in p[k])
                for k in (
                    "rotor",
                    "attitude_roll_far",
                    "attitude_roll_near_0",
                    "position_x_far",
                    "position_x_near_0",
                )
            )
            + " |"
        )
    L.append("")
    L.append(
        "**Point 12, layout from the mixer and the gyroscopic sign**: "
        + "; ".join(f"{k} at {v['at']}, spin {v['spin']}" for k, v in an["layout"].items())
        + f". Torque-free body with spinning rotors, relative drift of |J Omega + h e3| over 0.5 s: "
        f"{an['gyro_sign']['drift_rotors13_ccw']:.1e} with h = j_r(w1 + w3 - w2 - w4) (rotors 1, 3 "
        f"spin +z, as the yaw row says), {an['gyro_sign']['drift_rotors13_cw']:.1e} with the opposite "
        f"sign.\n"
    )
    # Flights
    L.append(
        "**Flights for the notes** (7 s, pulse 1.304 N on x, y, z at 5 s; `B` = tau_h 0.1 N m, "
        "tau_b 0; `U` = unbounded). Overshoot in %, times in s, `-` = never reached.\n"
    )
    L.append(
        "| point / flight | status | overshoot x/y/z | settle x/y/z | recovery x/y/z | peak cmd (N m) |"
        " extra |"
    )
    L.append("|---|---|---|---|---|---|---|")
    for r in flights:
        extra = []
        if "reversals_per_s" in r:
            extra.append(
                f"chatter: {r['reversals_per_s']:.0f} reversals/s, rms dtau {r['dtau_rms_nm']:.1e} N m"
            )
        if "dg_over_D_share" in r:
            extra.append(
                f"|dGamma| > D {100 * r['dg_over_D_share']:.0f} % of ticks, max "
                f"{r['dg_max_rads2']:.3g} rad/s^2 (D = {r['D_rads2']:g}); sgn(sigma) flips "
                f"{r['sigma_flips_per_s']:.0f}/s, longest run {r['sigma_longest_run_s']:.2f} s; "
                f"gyro peak {r['gyro_peak_nm']:.2e} N m vs cmd roll/pitch peak "
                f"{r['cmd_roll_pitch_peak_nm']:.2e}, rotors' {r['rotor_roll_pitch_peak_nm']:.2e}"
            )
        if "note" in r:
            extra.append(r["note"])
        if r["status"] == "skipped":
            L.append(f"| {r['label']} | skipped | | | | | {'; '.join(extra)} |")
            continue
        L.append(
            f"| {r['label']} | {r['status']} | "
            + "/".join(_f(r[f"over_{a}"], 1) for a in "xyz")
            + " | "
            + "/".join(_f(r[f"settle_{a}"]) for a in "xyz")
            + " | "
            + "/".join(_f(r[f"rec_{a}"]) for a in "xyz")
            + " | "
            + f"{_f(r['peak_cmd_nm'], 3)} | {'; '.join(extra)} |"
        )
    return "\n".join(L) + "\n"


# ----------------------------------------------------------------------------------------------------
# Entry point


def _write_csv(path: Path, rows: list[dict[str, Any]], fields: tuple[str, ...]) -> None:
    with path.open("w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(fields), extrasaction="ignore")
        w.writeheader()
        for r in rows:
            w.writerow({k: ("" if r.get(k) is None else r.get(k)) for k in fields})


def update_doc(doc: Path, blocks: dict[str, str]) -> list[str]:
    """Replace each <!-- study:NAME --> ... <!-- /study:NAME --> block; returns the names replaced."""
    if not doc.is_file():
        return []
    text = doc.read_text()
    done = []
    for name, body in blocks.items():
        pat = re.compile(rf"(<!-- study:{re.escape(name)} -->\n).*?(<!-- /study:{re.escape(name)} -->)", re.S)
        if pat.search(text):
            text = pat.sub(lambda m, body=body: m.group(1) + body + m.group(2), text)
            done.append(name)
    doc.write_text(text)
    return done


def main(out: Path, quick: bool, workers: int, part: str, doc: Path | None) -> int:
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    blocks: dict[str, str] = {}
    if part in ("all", "sweep"):
        rows = run_jobs(sweep_jobs(quick), workers)
        _write_csv(out / "sweep.csv", rows, SWEEP_FIELDS)
        md = sweep_markdown(rows)
        (out / "sweep.md").write_text(md)
        blocks["sweep"] = md
        try:
            sweep_plot(rows, out / "sweep.png")
            flight_plots(out)
        except ImportError:
            print("ground sweep: matplotlib missing (extra 'plot'): no PNGs")
        print(f"ground sweep: {len(rows)} flights, {time.perf_counter() - t0:.0f} s; wrote {out}/sweep.*")
    if part in ("all", "notes"):
        t1 = time.perf_counter()
        flights = run_jobs(notes_jobs(quick), workers)
        an = analytic_notes()
        an["rotor_steps"] = rotor_step_notes()
        an["hover_hold"] = hover_hold_note()
        (out / "notes.json").write_text(
            json.dumps({"analytic": an, "flights": flights}, indent=1, default=str) + "\n"
        )
        md = notes_markdown(flights, an)
        (out / "notes.md").write_text(md)
        blocks["notes"] = md
        print(
            f"ground sweep: notes, {len(flights)} flights, {time.perf_counter() - t1:.0f} s; "
            f"wrote {out}/notes.*"
        )
    if doc is not None and not quick:
        done = update_doc(doc, blocks)
        if done:
            print(f"ground sweep: updated {', '.join(done)} in {doc}")
    print(f"ground sweep: done in {time.perf_counter() - t0:.0f} s")
    return 0
