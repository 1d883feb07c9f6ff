"""Offline simulation of a scenario: the whole flight in the compiled loop (vfc.core.entry.fly) into a
preallocated telemetry array; SCN_SHAPE's navigator (vfc.scenario.ShapedStep) runs here between its ticks."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from vfc.config import Config
from vfc.core.entry import FLY_ROWS, flight_arrays, fly, warm
from vfc.core.layout import ROW_EULER_D, S_BAD, S_LOST_AT, SP_ACC, SP_POS, SP_VEL, SP_YAW
from vfc.plant.state import Z
from vfc.scenario import NAV_DIVIDER, ShapedStep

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


class Rows(Sequence):
    """The rows of a telemetry table as tuples of floats, made when asked (the table stays the array)."""

    __slots__ = ("table",)

    def __init__(self, table: np.ndarray) -> None:
        self.table = table

    def __len__(self) -> int:
        return len(self.table)

    def __getitem__(self, k):  # type: ignore[override]
        if isinstance(k, slice):
            return [tuple(r) for r in self.table[k].tolist()]
        return tuple(self.table[k].tolist())

    def __iter__(self):
        return map(tuple, self.table.tolist())

    def __array__(self, dtype=None, copy=None):
        return np.array(self.table, dtype=dtype)

    def __eq__(self, other: object) -> bool:
        return list(self) == list(other) if isinstance(other, Sequence) else NotImplemented


@dataclass(frozen=True, slots=True)
class SimResult:
    """One row per base tick (ENU world, SI): the state at t and the torques commanded/applied from t."""

    columns: tuple[str, ...]
    rows: Sequence[tuple[float, ...]]  # the rows as tuples of floats (Rows: views of `table`)
    nonfinite_ticks: int  # ticks whose command was not finite and was replaced by the last good one
    lost_at_s: float | None  # when the plant diverged (state frozen from then on), None if never
    # Per row, the attitude the controller asked for (roll_d, pitch_d, yaw_d), rad, for the plots; None
    # for a controller that does not say (not in telemetry.csv: the batch simulator has no such rows).
    euler_d: Sequence[tuple[float, float, float]] | None = None
    table: np.ndarray | None = None  # the same rows as one (rows, len(columns)) float array

    def column(self, name: str) -> list[float]:
        i = self.columns.index(name)
        if self.table is not None:
            return self.table[:, i].tolist()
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
    warm()
    a = flight_arrays(1, steps + 1)
    load_vehicle(a, 0, cfg, model)
    shaper = ShapedStep.from_config(cfg) if cfg.scenario.shape else None
    fly_shaped(a, [shaper], steps, dt, fly)
    table = a["out"][0]
    st = a["st"][0]
    lost = float(st[S_LOST_AT])
    cols = table[:, : len(COLUMNS)]
    return SimResult(
        COLUMNS,
        Rows(cols),
        int(st[S_BAD]),
        None if lost != lost else lost,
        Rows(table[:, ROW_EULER_D : ROW_EULER_D + 3]),
        cols,
    )


def load_vehicle(a: dict[str, np.ndarray], i: int, cfg: Config, model: Config | None = None) -> None:
    """Vehicle i of flight arrays a (vfc.core.entry.flight_arrays) set up for cfg's scenario: initial
    state, the controller built from `model` (default cfg) and started there, plant constants calm and
    during the pulse, the pulse times, the setpoint and the goal the rows report."""
    from vfc.control.factory import make_controller
    from vfc.plant.dynamics import PlantParams, plant_constants
    from vfc.scenario import Scenario

    scn = Scenario.from_config(cfg)
    p = PlantParams.from_config(cfg)
    x0 = scn.initial.to_vector()
    a["xs"][i] = x0
    ctrl = make_controller(cfg if model is None else model, tuple(x0))
    a["cs"][i] = ctrl.c
    a["gs"][i] = ctrl.g
    a["calm"][i] = plant_constants(p, scn.calm)
    a["pulse"][i] = plant_constants(p, scn.pulse)
    a["t_on"][i], a["t_off"][i] = scn.pulse_start_s, scn.pulse_end_s
    sp = scn.setpoint
    set_setpoint(a["sps"][i, 0], sp.pos_enu_m, sp.vel_enu_mps, sp.acc_enu_mps2, sp.yaw_rad)
    a["goal"][i] = (*sp.pos_enu_m, sp.yaw_rad)
    a["st"][i, S_LOST_AT] = np.nan


def set_setpoint(v: np.ndarray, pos, vel, acc, yaw: float) -> None:
    """A setpoint vector (vfc.core.layout SP_*) from its parts."""
    v[SP_POS : SP_POS + 3] = pos
    v[SP_VEL : SP_VEL + 3] = vel
    v[SP_ACC : SP_ACC + 3] = acc
    v[SP_YAW] = yaw


def fly_shaped(
    a: dict[str, np.ndarray],
    shapers: Sequence[ShapedStep | None],
    steps: int,
    dt: float,
    loop,
    block: int | None = None,
    r0: int = 0,
    k_end: int | None = None,
    k_start: int = 0,
    what: int = FLY_ROWS,
) -> None:
    """Ticks [k_start, k_end) (default all steps + 1) of the vehicles of a by `loop` (fly or
    fly_parallel); while a shaped vehicle's navigator still moves (not settled), in stretches of
    NAV_DIVIDER ticks with its setpoint set here at each navigator tick from the state reached; else
    in stretches of `block` ticks (default: all at once). Rows go to out[:, k - r0] (what: FLY_ROWS),
    scores to ms (FLY_SCORE), or both."""
    from vfc.core.entry import ARGS

    args = tuple(a[k] for k in ARGS)
    k, end = k_start, steps + 1 if k_end is None else k_end
    active = [i for i, s in enumerate(shapers) if s is not None]
    while k < end:
        if active and k % NAV_DIVIDER == 0:
            xs, sps = a["xs"], a["sps"]
            for i in active:
                ref, vel, acc = shapers[i].nav(float(xs[i, Z]))
                sps[i, 0, SP_POS : SP_POS + 3] = ref
                sps[i, 0, SP_VEL : SP_VEL + 3] = vel
                sps[i, 0, SP_ACC : SP_ACC + 3] = acc
            active = [i for i in active if not shapers[i].settled]
            stop = min(end, k + NAV_DIVIDER)
        elif active:
            stop = min(end, k + NAV_DIVIDER - k % NAV_DIVIDER)
        else:
            stop = end if block is None else min(end, k + block)
        loop(k, stop, r0, steps, dt, what, *args)
        k = stop
