"""Plots and the Markdown report of a simulated flight (needs the `plot` extra: matplotlib)."""

from __future__ import annotations

from pathlib import Path

from vfc.metrics import TABLE3, TABLE3_LABELS
from vfc.sim import SimResult


def _fmt(v: float | None, unit: str) -> str:
    return "never" if v is None else f"{v:.3f} {unit}"


def report_markdown(metrics: dict, config_name: str, plots: list[str]) -> str:
    """Table 3 as the paper claims it beside what this flight measured."""
    lines = [
        f"# Flight report: `{config_name}`",
        "",
        "Table 3 of the paper (claimed) beside this flight (measured). Metrics are defined in",
        "docs/paper-reproduction.md; the pulse starts at the scenario's `pulse_time`.",
        "",
        "| metric | axis | paper claims | measured | pass |",
        "|---|---|---|---|---|",
    ]
    for key in TABLE3:
        label, unit, claim = TABLE3_LABELS[key]
        for axis in ("x", "y", "z"):
            ok = metrics["table3"][f"{key}:{axis}"]
            lines.append(
                f"| {label} | {axis} | {claim} | {_fmt(metrics[axis][key], unit)} | "
                f"{'yes' if ok else '**no**'} |"
            )
    tq, yaw = metrics["torque"], metrics["yaw"]
    lines.append(
        f"| Control effort | all rotors | bounded | applied in [{tq['tau_b']:g}, {tq['tau_h']:g}] N m: "
        f"{tq['applied_within_bounds']} | {'yes' if tq['applied_within_bounds'] else '**no**'} |"
    )
    lines += [
        "",
        f"Peak commanded torque {tq['peak_commanded_nm']:.4g} N m (lowest {tq['min_commanded_nm']:.4g}),"
        f" peak applied {tq['peak_applied_nm']:.4g} N m; commanded torque outside the bounds for "
        f"{tq['saturated_time_s']:.3f} s.",
        "",
        f"Yaw: settling {_fmt(yaw['settling_time_s'], 's')}, overshoot "
        f"{_fmt(yaw['overshoot_pct'], '%')}, recovery {_fmt(yaw['recovery_time_s'], 's')}.",
        "",
        ""
        if metrics.get("diverged_at_s") is None
        else f"**The simulation diverged at t = {metrics['diverged_at_s']:.3f} s: state frozen from then.**",
        ""
        if metrics.get("control_lost_at_s") is None
        else f"**Control lost at t = {metrics['control_lost_at_s']:.3f} s (flipped past 90 deg or flown "
        "away more than 10 m).**",
        f"**Every Table 3 row met: {'yes' if metrics['pass'] else 'no'}.**",
        "",
    ]
    lines += [f"![{p}]({p})" for p in plots]
    return "\n".join(lines) + "\n"


def write_plots(result: SimResult, metrics: dict, out: Path) -> list[str]:
    """PNG plots: position vs setpoint, attitude, rotor speeds, torques with the bounds shaded."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    c = {name: result.column(name) for name in result.columns}
    t = c["t"]
    files = []
    fig, axes = plt.subplots(3, 1, sharex=True, figsize=(8, 7))
    for ax, a in zip(axes, ("x", "y", "z"), strict=False):
        ax.plot(t, c[a], label=a)
        ax.plot(t, c[f"{a}_d"], "--", label=f"{a}_d")
        ax.set_ylabel(f"{a} [m]")
        ax.legend(loc="lower right")
        ax.grid(alpha=0.3)
    axes[-1].set_xlabel("t [s]")
    fig.suptitle("Position against setpoint (ENU)")
    files.append(save_figure(fig, out, "position.png"))
    fig, ax = plt.subplots(figsize=(8, 4))
    for a in ("roll", "pitch", "yaw"):
        ax.plot(t, c[a], label=a)
    ax.plot(t, c["yaw_d"], "--", label="yaw_d")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("angle [rad]")
    ax.legend()
    ax.grid(alpha=0.3)
    ax.set_title("Attitude (ZYX Euler, ENU/FLU)")
    files.append(save_figure(fig, out, "attitude.png"))
    fig, ax = plt.subplots(figsize=(8, 4))
    for i in range(1, 5):
        ax.plot(t, c[f"w{i}"], label=f"w{i}")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("rotor speed [rad/s]")
    ax.legend()
    ax.grid(alpha=0.3)
    ax.set_title("Rotor speeds")
    files.append(save_figure(fig, out, "rotors.png"))
    tq = metrics["torque"]
    fig, axes = plt.subplots(2, 2, sharex=True, figsize=(9, 6))
    for i, ax in enumerate(axes.flat, start=1):
        ax.axhspan(tq["tau_b"], tq["tau_h"], color="tab:green", alpha=0.12, label="bounds")
        ax.plot(t, c[f"tau_cmd{i}"], color="tab:orange", lw=0.8, label="commanded")
        ax.plot(t, c[f"tau{i}"], color="tab:blue", lw=0.8, label="applied")
        lo, hi = tq["tau_b"], tq["tau_h"]
        span = hi - lo
        ax.set_ylim(lo - 0.5 * span, hi + 0.5 * span)
        ax.set_title(f"motor {i}")
        ax.grid(alpha=0.3)
    axes[0, 0].legend(loc="upper right", fontsize=8)
    fig.suptitle("Motor torque, commanded and applied [N m] (commanded clipped to the view)")
    files.append(save_figure(fig, out, "torques.png"))
    return files


def save_figure(fig, out: Path, name: str, dpi: int = 90) -> str:
    """Lay out, write out/name as PNG, free the figure; returns name (for the report's image list)."""
    import matplotlib.pyplot as plt

    fig.tight_layout()
    fig.savefig(out / name, dpi=dpi)
    plt.close(fig)
    return name
