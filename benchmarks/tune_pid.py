"""How the [pid] defaults of vfc/config.py were tuned: PX4's order, loop by loop, on the nominal vehicle.

Run: python benchmarks/tune_pid.py [--config configs/consistent.toml] [--passes 2]

PX4's multicopter tuning guide goes from the inside out: body-rate PID (P until it rings, D to damp
it, I for the steady part), then attitude P, then the velocity PID, then position P. Here each step
is a sweep over that loop's gains with every other gain held (the four P gains first placed together,
since a slow outer loop hides what an inner one does), all candidates flown at once as one
batch (vfc.batch) on the nominal scenario of the config only (no Monte Carlo draw is looked at), and
the candidate with the largest Table 3 margin is kept: the score is the worst of settling / 2 s,
overshoot / 5 %, recovery / 0.5 s over x, y, z (below 1: every row met). Two passes over the loops.
The thrust inversion, allocation and rotor loop are the shared ones and are not tuned. Yaw is not a
Table 3 row and keeps its gains. Prints each step's choice and the final [pid] table.
"""

from __future__ import annotations

import argparse
import itertools
from pathlib import Path

import numpy as np

from vfc import config
from vfc.batch import simulate_batch

ROOT = Path(__file__).resolve().parents[1]

LIMITS = {"settling_time_s": 2.0, "overshoot_pct": 5.0, "recovery_time_s": 0.5}

# Step 1 places the four proportional gains together (the guide's bandwidth separation: each loop
# faster than the one around it; which ratio is best is what the sweep finds); the later steps tune each
# loop's own gains from the inside out, as the PX4 guide orders them.
STEPS = [
    (
        "P of every loop (rate, attitude, velocity, position)",
        {
            "PID_RATE_P_RP": [40, 60, 100, 150],
            "PID_ATT_P_RP": [8, 12, 20, 30],
            "PID_VEL_P_XY": [6, 10, 14, 18],
            "PID_POS_P_XY": [1.5, 2.0, 2.4, 2.8, 3.2],
        },
    ),
    (
        "rate (roll/pitch)",
        {
            "PID_RATE_P_RP": [40, 60, 80, 100, 120, 150],
            "PID_RATE_D_RP": [0.0, 0.05, 0.1, 0.2, 0.5],
            "PID_RATE_I_RP": [5, 20, 50],
        },
    ),
    ("attitude (roll/pitch)", {"PID_ATT_P_RP": [8, 10, 12, 15, 18, 20, 25, 30]}),
    (
        "velocity (x/y)",
        {
            "PID_VEL_P_XY": [8, 10, 12, 14, 16, 18, 20],
            "PID_VEL_I_XY": [0.25, 0.5, 1, 2],
            "PID_VEL_D_XY": [0.0, 0.1, 0.2, 0.4],
        },
    ),
    ("position (x/y)", {"PID_POS_P_XY": [1.8, 2.0, 2.2, 2.4, 2.6, 2.8, 3.0, 3.2]}),
    (
        "z (velocity PI, position P)",
        {
            "PID_VEL_P_Z": [4, 6, 8, 10, 12, 15, 20],
            "PID_VEL_I_Z": [0.5, 1, 2, 4],
            "PID_POS_P_Z": [1.5, 2, 2.5, 3, 4, 5],
        },
    ),
]


def scores(metrics: dict[str, np.ndarray]) -> np.ndarray:
    """Worst ratio value / limit over the nine Table 3 rows (NaN: never settled / recovered -> 99)."""
    rows = [
        np.nan_to_num(metrics[f"{a}.{k}"] / lim, nan=99.0) for a in "xyz" for k, lim in LIMITS.items()
    ]
    worst = np.max(rows, axis=0)
    return np.where(metrics["table3.torque_bounded"], worst, 99.0)


def fly(base: config.Config, candidates: list[dict[str, float]]) -> np.ndarray:
    cfgs = []
    for cand in candidates:
        c = base
        for name, v in cand.items():
            c = config.with_value(c, name, float(v))
        cfgs.append(c)
    return scores(simulate_batch(cfgs).metrics)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--config", default=str(ROOT / "configs" / "consistent.toml"))
    ap.add_argument("--passes", type=int, default=2)
    args = ap.parse_args()
    base = config.with_value(config.load(args.config), "CTL_CONTROLLER", "pid")
    names = list(dict.fromkeys(n for _, grid in STEPS for n in grid))
    gains = {}
    for n in names:
        spec = config.PARAMS_BY_NAME[n]
        gains[n] = getattr(getattr(base, spec.section), spec.key)
    start = fly(base, [gains])[0]
    print(f"start ({args.config}, [pid] defaults): score {start:.3f}")
    for p in range(args.passes):
        for loop, grid in STEPS if p == 0 else STEPS[1:]:
            cands = [gains | dict(zip(grid, combo)) for combo in itertools.product(*grid.values())]
            s = fly(base, cands)
            best = int(np.argmin(s))
            gains = cands[best]
            chosen = ", ".join(f"{n} = {gains[n]:g}" for n in grid)
            print(f"pass {p + 1}, {loop}: {len(cands)} candidates, best score {s[best]:.3f}: {chosen}")
    print("[pid]")
    for n in names:
        print(f"{config.PARAMS_BY_NAME[n].key} = {gains[n]:g}")


if __name__ == "__main__":
    main()
