"""The setpoint-step study of docs/robustness.md: random steps, raw and shaped, survival and arrival."""

from __future__ import annotations

import itertools
import math
from pathlib import Path

import numpy as np

from vfc import config
from vfc.config import Config
from vfc.montecarlo.running import run
from vfc.montecarlo.sampling import VarySpec, sample
from vfc.montecarlo.summary import about as _about
from vfc.montecarlo.summary import summarize

STEPS_TITLE = "## Random setpoint steps: survival and arrival"
STEPS_COMMAND = "python -m vfc.montecarlo --steps docs/robustness.md"
STEPS_DURATION_S = 15.0  # a 10 m climb at MPC_Z_VEL_MAX_UP = 1 m/s, shaped, arrives within about 12 s
# Each start: the step's --vary specs, then the constants of the case (drawn last, so the steps' draws
# are the same as without them): every component of the pulse scaled by 0 (no pulse), the start height.
STEPS = {
    "from a hover at 11 m": [
        "SCN_X_D=abs:uniform:-20,20",
        "SCN_Y_D=abs:uniform:-20,20",
        "SCN_Z_D=abs:uniform:1,21",
        "PULSE_SCALE=abs:uniform:0,0",
        "SCN_Z0=abs:uniform:11,11",
    ],
    "from the ground": [
        "SCN_X_D=abs:uniform:-20,20",
        "SCN_Y_D=abs:uniform:-20,20",
        "SCN_Z_D=abs:uniform:1,10",
        "PULSE_SCALE=abs:uniform:0,0",
    ],
}
STEPS_COLUMNS = (("nftsm", False), ("nftsm", True), ("pid", False), ("pid", True))
HOR_BINS_M = (0.0, 10.0, 20.0, 30.0)  # horizontal step size bins of the breakdown


def steps_study(
    out: Path,
    n: int = 500,
    seed: int = 1,
    workers: int = 2,
    config_path: str = "configs/consistent.toml",
    duration: float = STEPS_DURATION_S,
) -> dict:
    """Random steps for NFTSM and PID, raw and shaped (SCN_SHAPE), on the same draws: survival, arrival,
    arrival time and peak tilt. Writes (or replaces) the section STEPS_TITLE of the Markdown file `out`;
    returns {(start, controller, shaped): summary}."""
    import time

    base = config.load(config_path)
    t0 = time.perf_counter()
    draws = {name: sample(base, [VarySpec.parse(t) for t in texts], n, seed) for name, texts in STEPS.items()}
    table: dict[tuple[str, str, bool], dict] = {}
    res_of: dict[tuple[str, str, bool], dict] = {}
    for ctl in ("nftsm", "pid"):
        # One run a controller: every start, raw and shaped (a batch may mix them), split afterwards.
        cfgs: list[Config] = []
        keys = []
        for name, (drawn, _) in draws.items():
            for ctl_, shaped in STEPS_COLUMNS:
                if ctl_ == ctl:
                    keys.append((name, ctl, shaped))
                    cfgs += [
                        config.with_value(config.with_value(c, "CTL_CONTROLLER", ctl), "SCN_SHAPE", shaped)
                        for c in drawn
                    ]
        res = run(cfgs, duration, chunk=-(-len(cfgs) // workers), workers=workers)
        for j, key in enumerate(keys):
            part = {k: v[j * n : (j + 1) * n] for k, v in res.items()}
            res_of[key] = part
            table[key] = summarize(part, {})
    wall = time.perf_counter() - t0
    text = _steps_markdown(table, res_of, draws, n, seed, wall, config_path, duration)
    old = out.read_text() if out.exists() else ""
    out.write_text(_with_section(old, STEPS_TITLE, text))
    return table


def _with_section(doc: str, title: str, section: str) -> str:
    """doc with its section `title` (to the next heading of the same level, or the end) replaced by
    `section`, or `section` appended."""
    level = title.split(" ", 1)[0] + " "
    lines = doc.splitlines()
    if title in lines:
        i = lines.index(title)
        j = next((k for k in range(i + 1, len(lines)) if lines[k].startswith(level)), len(lines))
        lines[i:j] = section.rstrip("\n").splitlines() + ([""] if j < len(lines) else [])
        return "\n".join(lines) + "\n"
    return (doc.rstrip("\n") + "\n\n" if doc.strip() else "") + section.rstrip("\n") + "\n"


def _steps_markdown(
    table, res_of, draws, n: int, seed: int, wall: float, config_path: str, dur: float
) -> str:
    heads = ["NFTSM raw", "NFTSM shaped", "PID raw", "PID shaped"]

    def pct(v: float) -> str:
        return f"{v:.1%}"

    def q(key, metric: str, p: int, scale: float = 1.0) -> str:
        v = res_of[key][metric]
        ok = v[~np.isnan(v) & res_of[key]["survived"]]
        return f"{np.percentile(ok, p) * scale:.1f}" if ok.size else "-"

    lines = [
        STEPS_TITLE,
        "",
        f"Regenerate with `{STEPS_COMMAND}` (this section only; about {_about(wall)}",
        f"on the 2-core machine: {n} vehicles per start and column, seed {seed}, {dur:g} s flights, every",
        "column on the same draws). Each vehicle of a start flies one random step from rest, with the",
        f"gains of `{config_path}`, no pulse and no wind. A cell is the `vfc montecarlo` run",
        "",
    ]
    for name, texts in STEPS.items():
        lines.append(
            f"- {name}: `vfc montecarlo --config {config_path} --n {n} --seed {seed} "
            f"--duration {dur:g} {' '.join('--vary ' + t for t in texts)}` "
            "(add `--controller pid`, `--shape`)"
        )
    lines += [
        "",
        "Each horizontal component is drawn in [-20, 20] m (horizontal distance up to 28 m, inside the",
        "100 m geofence); from the hover the height target is 1 to 21 m (up to 10 m up or down), from the",
        "ground 1 to 10 m. *Raw*: the controller is given the step at once (the paper's scenario).",
        "*Shaped* (`SCN_SHAPE`): the step is approached as the live vehicle approaches an OFFBOARD",
        "position step with NAV_SP_SHAPE (vfc/control/reference.py: " + _limits_text(draws) + "; the",
        "horizontal reference waits until the vehicle is past 0.3 m). From a hover that is the live",
        "vehicle's flight bit for bit (tests/test_setpoint_steps.py); from the ground the controller flies",
        "from t = 0, as in the paper's scenario, where the live vehicle idles its rotors until the",
        "reference passes 0.2 m. The PID has its own velocity limits (`[pid] vel_max_xy`, `vel_max_z`)",
        "even raw; the NFTSM position law has none.",
        "",
        "*Survived*: no loss of control (`vfc.metrics.control_lost_at`: |roll| or |pitch| past 90 deg, or",
        "10 m beyond the start-to-target distance) and no divergence. *Arrived*: survived, and within",
        "0.1 m of the target for the last 0.5 s of the flight (there and nearly still). Arrival time: when",
        "it came within 0.1 m for good; peak tilt: the largest angle between the body and world vertical;",
        "both over the survivors (median and 95th percentile).",
        "",
    ]
    for name in STEPS:
        hor = np.hypot(*(draws[name][1][k] for k in ("SCN_X_D", "SCN_Y_D")))
        keys = [(name, c, s) for c, s in STEPS_COLUMNS]
        lines += [f"### {name}", "", "| | " + " | ".join(heads) + " |", "|---" * 5 + "|"]
        lines.append("| **survived** | " + " | ".join(pct(table[k]["survival_rate"]) for k in keys) + " |")
        lines.append("| **arrived** | " + " | ".join(pct(table[k]["arrival_rate"]) for k in keys) + " |")
        for label, metric, p, scale in (
            ("arrival time, median, s", "arrival_time_s", 50, 1.0),
            ("arrival time, p95, s", "arrival_time_s", 95, 1.0),
            ("peak tilt, median, deg", "peak_tilt_rad", 50, 180.0 / math.pi),
            ("peak tilt, p95, deg", "peak_tilt_rad", 95, 180.0 / math.pi),
        ):
            lines.append(f"| {label} | " + " | ".join(q(k, metric, p, scale) for k in keys) + " |")
        dz = draws[name][1]["SCN_Z_D"] - draws[name][0][0].scenario.z0
        parts = [
            (f"{lo:g}-{hi:g} m horizontal", (hor >= lo) & (hor < hi))
            for lo, hi in itertools.pairwise(HOR_BINS_M)
        ]
        parts += [("climbs", dz >= 0.0), ("descents", dz < 0.0)]
        for label, sel in parts:
            if not sel.any():
                continue
            cells = " | ".join(
                f"{np.mean(res_of[k]['survived'][sel]):.0%} / {np.mean(res_of[k]['arrived'][sel]):.0%}"
                for k in keys
            )
            lines.append(f"| survived / arrived, {label} ({int(sel.sum())}) | {cells} |")
        lines.append("")
    lost = {name: int(np.sum(~np.asarray(res_of[(name, "nftsm", True)]["survived"], bool))) for name in STEPS}
    lines += [
        "Every step also asks the config's yaw setpoint (the paper's 0.1 rad from a start at yaw 0), which",
        "the live vehicle, too, takes raw from an OFFBOARD setpoint. The shaped NFTSM lost "
        + ", ".join(f"{lost[name]} of {n} {name}" for name in STEPS) + ". (An earlier reference, before",
        "MPC_JERK_MAX and before the reference started at the vehicle when its motors start, lost 9 of",
        "500 from the hover, all descents moving sideways within 0.13 s.)",
        "",
    ]
    return "\n".join(lines)


def _limits_text(draws: dict) -> str:
    """The shaping limits of the study's config, as the doc states them."""
    f = next(iter(draws.values()))[0][0].flight
    return (
        f"MPC_XY_VEL_MAX {f.xy_vel_max:g} m/s, "
        f"MPC_Z_VEL_MAX_UP/DN {f.climb_speed:g}/{f.descent_speed:g} m/s, "
        f"MPC_ACC_HOR {f.acc_hor:g}, MPC_ACC_UP_MAX {f.acc_up:g}, MPC_ACC_DOWN_MAX {f.acc_down:g} m/s^2, "
        f"MPC_JERK_MAX {f.jerk:g} m/s^3"
    )
