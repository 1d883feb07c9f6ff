"""Step responses of the loops OFFBOARD attitude and body-rate setpoints fly (issue 15): a 1 rad/s
roll-rate step through the rate law (vfc.control.rate, `update_rates`) and a 0.3 rad roll step through
the attitude loop (`update_attitude`), from a hover, for both controllers (CTL_CONTROLLER nftsm, pid).
Rise time 10-90 %, settling time and overshoot as vfc.metrics defines them (2 % band of the step).

    python -m ground.study.inner_steps            # prints the table
    python -m ground.study.inner_steps --write    # and rewrites its block in docs/px4-behaviour.md

vfc's own plant (vfc.plant.dynamics) and controller (vfc.control.factory) with configs/consistent.toml,
started in a hover and held there HOLD_S, then given the step every base tick directly (a live vehicle
adds up to one navigator period, NAV_DIVIDER ticks, between a message and the controller).
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import re
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[2]
CONFIG = ROOT / "configs" / "consistent.toml"
DOC = ROOT / "docs" / "px4-behaviour.md"
RATE_STEP_RADS = 1.0
ATTITUDE_STEP_RAD = 0.3
HOLD_S = 0.5  # level hover before the step (the controller's observers settle)
DURATION_S = 1.5  # of response recorded after the step
HOVER_M = 2.5


@dataclasses.dataclass(frozen=True, slots=True)
class Response:
    controller: str
    loop: str  # "rate" (roll rate p, rad/s) or "attitude" (roll, rad)
    step: float
    rise_s: float | None  # 10 % to 90 % of the step
    settling_s: float | None  # stays within 2 % of the step from then on (vfc.metrics)
    overshoot_pct: float | None
    t: tuple[float, ...]  # s since the step
    y: tuple[float, ...]  # the response


def rise_time(t: Sequence[float], y: Sequence[float], target: float) -> float | None:
    """Time from the first 10 % to the first 90 % of the step y[0] -> target (None: never got there)."""
    step = target - y[0]
    lo = next((t[i] for i in range(len(t)) if (y[i] - y[0]) / step >= 0.1), None)
    hi = next((t[i] for i in range(len(t)) if (y[i] - y[0]) / step >= 0.9), None)
    return None if lo is None or hi is None else hi - lo


def step_response(cfg: Any, loop: str, step: float) -> Response:
    """The roll-rate (loop "rate") or roll (loop "attitude") step of `step` from a level hover at cfg."""
    from vfc.control.factory import make_controller
    from vfc.control.setpoint import AttitudeSetpoint, RateSetpoint
    from vfc.metrics import axis_metrics
    from vfc.plant.dynamics import Plant, PlantParams
    from vfc.plant.state import ROLL, P, State

    p = PlantParams.from_config(cfg)
    w = p.hover_speed()
    plant = Plant(p, State((0.0, 0.0, HOVER_M), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (w,) * 4))
    ctrl = make_controller(cfg, plant.x)
    dt, hover = cfg.sim.dt, p.mass * p.gravity
    if loop == "rate":
        idx, before, after = P, RateSetpoint((0.0, 0.0, 0.0), hover), RateSetpoint((step, 0.0, 0.0), hover)
        update = ctrl.update_rates
    else:
        level, tilted = (0.0, 0.0, 0.0), (step, 0.0, 0.0)
        idx, before, after = (
            ROLL,
            AttitudeSetpoint(level, hover),
            AttitudeSetpoint(tilted, hover / math.cos(step)),
        )
        update = ctrl.update_attitude  # type: ignore[assignment]
    for _ in range(round(HOLD_S / dt)):
        plant.step(update(plant.x, before, dt), dt)  # type: ignore[arg-type]
    t, y = [0.0], [plant.x[idx]]
    for k in range(round(DURATION_S / dt)):
        plant.step(update(plant.x, after, dt), dt)  # type: ignore[arg-type]
        t.append((k + 1) * dt)
        y.append(plant.x[idx])
    m = axis_metrics(t, y, step, math.inf)
    name = cfg.control.controller.value
    return Response(
        name, loop, step, rise_time(t, y, step), m.settling_time_s, m.overshoot_pct, tuple(t), tuple(y)
    )


def measure(config_path: Path = CONFIG) -> list[Response]:
    from vfc import config

    base = config.load(config_path)
    out = []
    for ctl in ("nftsm", "pid"):
        cfg = config.with_value(base, "CTL_CONTROLLER", ctl)
        out.append(step_response(cfg, "rate", RATE_STEP_RADS))
        out.append(step_response(cfg, "attitude", ATTITUDE_STEP_RAD))
    return out


def _ms(v: float | None) -> str:
    return "never" if v is None else f"{v * 1000:.0f} ms"


def table(rows: list[Response]) -> str:
    lines = [
        "| controller | loop | step | rise 10-90 % | settling (2 %) | overshoot |",
        "|---|---|---|---|---|---|",
    ]
    for r in rows:
        step = f"{r.step:g} rad/s roll rate" if r.loop == "rate" else f"{r.step:g} rad roll"
        over = "-" if r.overshoot_pct is None else f"{r.overshoot_pct:.1f} %"
        lines.append(
            f"| {r.controller} | {r.loop} | {step} | {_ms(r.rise_s)} | {_ms(r.settling_s)} | {over} |"
        )
    return "\n".join(lines)


def write_doc(text: str, doc: Path = DOC) -> None:
    """Replace the block between the study:inner-steps markers of doc with text."""
    src = doc.read_text()
    pat = re.compile(r"(<!-- study:inner-steps -->\n)(?:.*?\n)?(<!-- /study:inner-steps -->)", re.S)
    if not pat.search(src):
        raise SystemExit(f"error: {doc}: no <!-- study:inner-steps --> block")
    doc.write_text(pat.sub(lambda m: m.group(1) + text + "\n" + m.group(2), src))


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(
        prog="python -m ground.study.inner_steps", description=__doc__.split("\n\n")[0],
        formatter_class=argparse.ArgumentDefaultsHelpFormatter,
    )  # fmt: skip
    ap.add_argument("--config", type=Path, default=CONFIG, help="vfc config file")
    ap.add_argument("--write", action="store_true", help=f"rewrite the study block of {DOC.name}")
    args = ap.parse_args(argv)
    try:
        text = table(measure(args.config))
    except Exception as exc:  # one line, never a traceback (a bad --config, mostly)
        print(f"error: {exc}", file=sys.stderr)
        return 1
    print(text)
    if args.write:
        write_doc(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
