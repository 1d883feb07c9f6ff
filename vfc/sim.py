"""Offline simulation of a scenario: the plant and the cascade stepped at the base tick, rows buffered."""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

from vfc.config import Config
from vfc.control.factory import make_controller
from vfc.plant.dynamics import Plant, PlantParams
from vfc.plant.state import PITCH, ROLL, W1, W2, W3, W4, YAW, X, Y, Z
from vfc.scenario import NAV_DIVIDER, Scenario, ShapedStep

COLUMNS = (
    "t",
    "x",
    "y",
    "z",
    "x_d",
    "y_d",
    "z_d",
    "roll",
    "pitch",
    "yaw",
    "yaw_d",
    "w1",
    "w2",
    "w3",
    "w4",
    "tau_cmd1",
    "tau_cmd2",
    "tau_cmd3",
    "tau_cmd4",
    "tau1",
    "tau2",
    "tau3",
    "tau4",
)


@dataclass(frozen=True, slots=True)
class SimResult:
    """One row per base tick (ENU world, SI): the state at t and the torques commanded/applied from t."""

    columns: tuple[str, ...]
    rows: list[tuple[float, ...]]
    nonfinite_ticks: int  # ticks whose command was not finite and was replaced by the last good one
    lost_at_s: float | None  # when the plant diverged (state frozen from then on), None if never
    # Per row, the attitude the controller asked for (roll_d, pitch_d, yaw_d), rad, for the plots; None
    # for a controller that does not say (not in telemetry.csv: the batch simulator has no such rows).
    euler_d: list[tuple[float, float, float]] | None = None

    def column(self, name: str) -> list[float]:
        i = self.columns.index(name)
        return [r[i] for r in self.rows]

    def write_csv(self, path: Path) -> None:
        """Write all rows at once, each value "%.10g" (vfc/csvout.py: a compiled loop, the same bytes)."""
        from vfc.csvout import write_csv

        write_csv(path, self.columns, self.rows)


def simulate(cfg: Config, duration: float | None = None, model: Config | None = None) -> SimResult:
    """Fly cfg's scenario for `duration` seconds (default: the config's) from t = 0; its step raw (the
    paper's) or, with SCN_SHAPE, shaped as the live vehicle shapes an OFFBOARD position step.

    model: the config the controller is built from (its mass, inertias, motor constants, torque bounds);
    default cfg itself, the controller knowing the vehicle it flies. The plant is always cfg's.
    """
    dt = cfg.sim.dt
    duration = cfg.sim.duration if duration is None else duration
    steps = round(duration / dt)
    scn = Scenario.from_config(cfg)
    plant = Plant(PlantParams.from_config(cfg), scn.initial)
    ctrl = make_controller(cfg if model is None else model, plant.x)
    sp = nav_sp = scn.setpoint
    xd, yd, zd = sp.pos_enu_m  # the rows give the goal, shaped or not (the metrics are about it)
    shaper = ShapedStep.from_config(cfg) if scn.shape else None
    yaw_d = sp.yaw_rad
    calm, pulse = scn.calm, scn.pulse
    t_on, t_off = scn.pulse_start_s, scn.pulse_end_s
    plant.set_disturbance(calm)
    active = False
    rows: list[tuple[float, ...]] = []
    append = rows.append
    last_good = (0.0, 0.0, 0.0, 0.0)
    bad = 0
    isfinite = math.isfinite
    euler_d: list[tuple[float, float, float]] | None = [] if hasattr(ctrl, "euler_d") else None
    for k in range(steps + 1):
        t = k * dt
        on = t_on <= t < t_off
        if on is not active:
            plant.set_disturbance(pulse if on else calm)
            active = on
        x = plant.x
        if shaper is not None:  # SCN_SHAPE: the navigator's setpoint every NAV_DIVIDER ticks, followed
            j = k % NAV_DIVIDER
            if j == 0:
                sp = nav_sp = shaper.setpoint(x[Z])
            elif nav_sp.moving:
                sp = nav_sp.ahead(j * dt)
        tau = ctrl.update(x, sp, dt)
        if euler_d is not None:
            euler_d.append(ctrl.euler_d)
        if not (isfinite(tau[0]) and isfinite(tau[1]) and isfinite(tau[2]) and isfinite(tau[3])):
            tau, bad = last_good, bad + 1  # NaN never reaches the plant
        else:
            last_good = tau
        if k < steps:
            plant.step(tau, dt)
            ta = plant.tau_applied
        else:
            ta = _sat4(tau, plant.params.tau_b, plant.params.tau_h)
        append(
            (t, x[X], x[Y], x[Z], xd, yd, zd, x[ROLL], x[PITCH], x[YAW], yaw_d,
             x[W1], x[W2], x[W3], x[W4], *tau, *ta)
        )  # fmt: skip
    return SimResult(COLUMNS, rows, bad, plant.lost_at, euler_d)


def _sat4(tau: tuple[float, ...], lo: float, hi: float) -> tuple[float, ...]:
    return tuple(min(max(v, lo), hi) for v in tau)
