"""N offline flights at once: vfc.sim.simulate for a batch of configs on the same compiled loop, the
vehicles spread over numba's threads (vfc.core.entry.fly_parallel), metrics accumulated on the way.

Each vehicle has its own gains, plant constants and scenario in the flight arrays; the loop flies a
block of ticks of every vehicle, then the block's rows go to the metrics accumulator and, when asked,
to a recorded history. SCN_SHAPE vehicles get their navigator setpoint between the blocks as vfc.sim
gives it (vfc.sim.fly_shaped).
"""

from __future__ import annotations

import threading
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from vfc.batch.metrics import MetricsAccumulator
from vfc.config import Config
from vfc.core.entry import flight_arrays, fly, fly_parallel, gather_rows, warm
from vfc.core.layout import ROW_EULER, ROW_POS, ROW_TAU, ROW_TAU_CMD, S_BAD, S_LOST_AT
from vfc.jit import enabled
from vfc.scenario import ShapedStep
from vfc.sim import COLUMNS, fly_shaped, load_vehicle

BLOCK = 64  # ticks a loop call flies before its rows go to the metrics (a multiple of NAV_DIVIDER)
CHUNK = 8  # vehicles numba's threads take at a time (dynamic: a thread held up by other load gets fewer)
# The row columns the metrics read, in this order: x, y, z, yaw; roll, pitch; tau_cmd 1-4; tau 1-4.
_METRIC_COLS = np.array(
    [
        ROW_POS,
        ROW_POS + 1,
        ROW_POS + 2,
        ROW_EULER + 2,
        ROW_EULER,
        ROW_EULER + 1,
        *range(ROW_TAU_CMD, ROW_TAU + 4),
    ]
)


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
    a = flight_arrays(n, BLOCK)
    for i, c in enumerate(cfgs):
        load_vehicle(a, i, c, None if models is None else models[i])
    shapers = [ShapedStep.from_config(c) if c.scenario.shape else None for c in cfgs]
    target = a["goal"].T.copy()  # (4, N): x_d, y_d, z_d, yaw_d
    tau_b = np.array([c.scenario.tau_b for c in cfgs])
    tau_h = np.array([c.scenario.tau_h for c in cfgs])
    acc = MetricsAccumulator(target, a["t_on"].copy(), tau_h, tau_b, pulse_end_s=a["t_off"].copy())
    history = np.empty((steps + 1, len(COLUMNS), n)) if record else None
    rows = np.empty((BLOCK, len(_METRIC_COLS), n))  # the block's metric columns tick by tick, (cols, N)
    for k0 in range(0, steps + 1, BLOCK):
        k1 = min(steps + 1, k0 + BLOCK)
        with _chunks(parallel):
            fly_shaped(a, shapers, steps, dt, loop, r0=k0, k_end=k1, k_start=k0)
        if parallel and enabled():
            gather_rows(a["out"], k1 - k0, _METRIC_COLS, rows)
        else:  # (numpy's copy: no numba threads off the main thread, none at all under VFC_JIT=0)
            np.copyto(rows[: k1 - k0], a["out"][:, : k1 - k0][:, :, _METRIC_COLS].transpose(1, 2, 0))
        if history is not None:
            history[k0:k1] = a["out"][:, : k1 - k0, : len(COLUMNS)].transpose(1, 2, 0)
        for r in range(k1 - k0):
            m = rows[r]
            acc.add((k0 + r) * dt, m[0:4], m[6:10], m[10:14], m[4:6])
        if progress is not None:
            progress(k1 - 1, steps)
    res = acc.finish()
    lost_at = a["st"][:, S_LOST_AT].copy()
    res["survived"] &= np.isnan(lost_at)  # (arrival_metrics' diverged_at_s)
    res["arrived"] &= res["survived"]
    return BatchResult(res, lost_at, a["st"][:, S_BAD].astype(np.int64), history)


__all__ = ["BatchResult", "simulate_batch"]
