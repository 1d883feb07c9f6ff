"""N offline flights at once: vfc.sim.simulate for a batch of configs on the same compiled loop, the
vehicles spread over numba's threads (vfc.core.entry.fly_parallel), each row scored for Table 3 as it is
flown (vfc.core.scoring).

Each vehicle has its own gains, plant constants and scenario in the flight arrays; the loop flies a
block of ticks of every vehicle (the progress callback is called between blocks) and, when asked, the
block's rows go to a recorded history. SCN_SHAPE vehicles get their navigator setpoint between the
blocks as vfc.sim gives it (vfc.sim.fly_shaped).
"""

from __future__ import annotations

import threading
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

import vfc.batch.metrics as metrics
from vfc.config import Config
from vfc.core.entry import FLY_ROWS, FLY_SCORE, flight_arrays, fly, fly_parallel, warm
from vfc.core.layout import S_BAD, S_LOST_AT
from vfc.jit import enabled
from vfc.scenario import ShapedStep
from vfc.sim import COLUMNS, fly_shaped, load_vehicle

BLOCK = 64  # ticks a loop call flies when the rows are recorded (a multiple of NAV_DIVIDER)
SCORE_BLOCK = 512  # ticks a loop call flies when only scored (between calls: setpoints, progress)
CHUNK = 8  # vehicles numba's threads take at a time (dynamic: a thread held up by other load gets fewer)


@dataclass(frozen=True, slots=True)
class BatchResult:
    """Per-vehicle metrics (arrays of shape (N,)), loss times, and the optional recorded telemetry."""

    metrics: dict[str, np.ndarray]
    lost_at_s: np.ndarray  # s, NaN: never lost
    nonfinite_ticks: np.ndarray  # int, per vehicle
    history: np.ndarray | None  # (steps + 1, len(COLUMNS), N) when recorded

    def columns(self, i: int) -> dict[str, list[float]]:
        """Vehicle i's telemetry as vfc.sim columns (needs record=True)."""
        if self.history is None:
            raise ValueError("the batch was not recorded (record=True)")
        return {name: self.history[:, j, i].tolist() for j, name in enumerate(COLUMNS)}


def _chunks(parallel: bool):
    """numba's parallel chunk size for the batch (a no-op context when serial or interpreted)."""
    import contextlib

    if not (parallel and enabled()):
        return contextlib.nullcontext()
    import numba

    return numba.parallel_chunksize(CHUNK)


def _common(cfgs: Sequence[Config], what: str, values: set) -> float:
    if len(values) != 1:
        raise ValueError(f"every vehicle of a batch must share {what}; got {sorted(values)}")
    return values.pop()


def simulate_batch(
    cfgs: Sequence[Config],
    duration: float | None = None,
    *,
    record: bool = False,
    progress: Callable[[int, int], None] | None = None,
    models: Sequence[Config] | None = None,
) -> BatchResult:
    """Fly every config's scenario for `duration` seconds (default: the configs' common one), each step
    raw or (SCN_SHAPE, per vehicle) shaped as vfc.sim shapes it.

    models: one config per vehicle that its controller is built from (as `vfc.sim.simulate`'s model);
    default the vehicle's own config. Plant, scenario and metrics are always the vehicle's.
    """
    cfgs = list(cfgs)
    if not cfgs:
        raise ValueError("a batch needs at least one vehicle")
    n = len(cfgs)
    dt = _common(cfgs, "SIM_DT", {c.sim.dt for c in cfgs})
    if duration is None:
        duration = _common(cfgs, "SIM_DURATION", {c.sim.duration for c in cfgs})
    if models is not None:
        models = list(models)
        if len(models) != n or {c.sim.dt for c in models} != {dt}:
            raise ValueError("models: one config per vehicle, with the vehicles' SIM_DT")
    steps = round(duration / dt)
    # numba's threads from the main thread only (a Dask worker's task thread flies its chunk serially:
    # its workqueue threading layer takes one caller at a time; Dask spreads the chunks instead).
    parallel = threading.current_thread() is threading.main_thread()
    warm(batch=parallel)
    loop = fly_parallel if parallel else fly
    block = BLOCK if record else SCORE_BLOCK
    a = flight_arrays(n, block if record else 1)
    for i, c in enumerate(cfgs):
        load_vehicle(a, i, c, None if models is None else models[i])
    shapers = [ShapedStep.from_config(c) if c.scenario.shape else None for c in cfgs]
    tau_b = np.array([c.scenario.tau_b for c in cfgs])
    tau_h = np.array([c.scenario.tau_h for c in cfgs])
    metrics.start(a["ms"], a["goal"].T, a["t_on"], tau_h, tau_b)
    history = np.empty((steps + 1, len(COLUMNS), n)) if record else None
    what = FLY_SCORE | (FLY_ROWS if record else 0)
    for k0 in range(0, steps + 1, block):
        k1 = min(steps + 1, k0 + block)
        with _chunks(parallel):
            fly_shaped(a, shapers, steps, dt, loop, r0=k0, k_end=k1, k_start=k0, what=what)
        if history is not None:
            history[k0:k1] = a["out"][:, : k1 - k0, : len(COLUMNS)].transpose(1, 2, 0)
        if progress is not None:
            progress(k1 - 1, steps)
    res = metrics.finish(a["ms"], np.arange(steps + 1) * dt, a["t_off"])
    lost_at = a["st"][:, S_LOST_AT].copy()
    res["survived"] &= np.isnan(lost_at)  # (arrival_metrics' diverged_at_s)
    res["arrived"] &= res["survived"]
    return BatchResult(res, lost_at, a["st"][:, S_BAD].astype(np.int64), history)


__all__ = ["BatchResult", "simulate_batch"]
