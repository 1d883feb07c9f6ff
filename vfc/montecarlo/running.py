"""Flying the drawn vehicles: in chunks, here, in local processes or on a dask.distributed client."""

from __future__ import annotations

import sys
from collections.abc import Callable, Sequence

import numpy as np

from vfc.config import Config


def fly_chunk(
    cfgs: Sequence[Config], duration: float | None, progress=None, models: Sequence[Config] | None = None
) -> dict[str, np.ndarray]:
    """Fly one chunk as a batch; returns flat per-vehicle arrays (metrics, loss time, gate count).
    models: the configs the controllers are built from (default: each vehicle's own)."""
    from vfc.batch import simulate_batch

    r = simulate_batch(cfgs, duration, progress=progress, models=models)
    out = dict(r.metrics)
    out["lost_at_s"] = r.lost_at_s
    out["nonfinite_ticks"] = r.nonfinite_ticks
    out["pass"] = out["pass"] & np.isnan(r.lost_at_s)
    return out


def _share_cores(workers: int) -> None:
    """A local worker process's numba threads: its share of the cores (the batch spreads its vehicles
    over numba's threads; `workers` processes at once must not oversubscribe the machine)."""
    from vfc.jit import enabled

    if enabled():
        import os

        import numba

        numba.set_num_threads(max(1, min(numba.config.NUMBA_NUM_THREADS, (os.cpu_count() or 1) // workers)))


def _merge(parts: list[dict[str, np.ndarray]]) -> dict[str, np.ndarray]:
    return {k: np.concatenate([p[k] for p in parts]) for k in parts[0]}


class Progress:
    """A one-line progress bar on stderr for long runs (vehicle-ticks done / total)."""

    def __init__(self, total: int, stream=None, enabled: bool = True) -> None:
        self.total, self.done, self.stream, self.enabled = max(total, 1), 0, stream or sys.stderr, enabled
        self._shown = -1

    def advance(self, amount: int) -> None:
        self.done += amount
        self.show()

    def show(self, current: int = 0) -> None:
        if not self.enabled:
            return
        frac = min(1.0, (self.done + current) / self.total)
        pct = int(frac * 100)
        if pct != self._shown:
            self._shown = pct
            bar = "#" * (pct // 4) + "." * (25 - pct // 4)
            self.stream.write(f"\rvfc montecarlo [{bar}] {pct:3d}%")
            if pct == 100:
                self.stream.write("\n")
            self.stream.flush()


def run(
    cfgs: Sequence[Config],
    duration: float | None,
    *,
    chunk: int = 1000,
    workers: int = 1,
    client=None,
    progress: Progress | None = None,
    models: Sequence[Config] | None = None,
) -> dict[str, np.ndarray]:
    """Fly all vehicles in chunks: here, in `workers` local processes, or on a dask.distributed client.
    models: per vehicle, the config its controller is built from (default: its own)."""
    cfgs = list(cfgs)
    chunks = [cfgs[i : i + chunk] for i in range(0, len(cfgs), chunk)]
    mlist = None if models is None else list(models)
    mchunks = [None if mlist is None else mlist[i : i + chunk] for i in range(0, len(cfgs), chunk)]
    if client is not None:
        from dask.distributed import as_completed

        futures = [
            client.submit(fly_chunk, c, duration, None, m, pure=False) for c, m in zip(chunks, mchunks)
        ]
        order = {f.key: i for i, f in enumerate(futures)}
        parts: list = [None] * len(chunks)
        for fut in as_completed(futures):
            parts[order[fut.key]] = fut.result()
            if progress:
                progress.advance(len(chunks[order[fut.key]]))
        return _merge(parts)
    if workers > 1:
        from concurrent.futures import ProcessPoolExecutor

        with ProcessPoolExecutor(workers, initializer=_share_cores, initargs=(workers,)) as ex:
            futs = [ex.submit(fly_chunk, c, duration, None, m) for c, m in zip(chunks, mchunks)]
            parts = []
            for c, f in zip(chunks, futs):
                parts.append(f.result())
                if progress:
                    progress.advance(len(c))
        return _merge(parts)
    parts = []
    for c, mc in zip(chunks, mchunks):
        cb: Callable | None = None
        if progress is not None:
            m = len(c)

            def cb(k: int, steps: int, m: int = m) -> None:
                progress.show(int(m * k / max(steps, 1)))

        parts.append(fly_chunk(c, duration, cb, mc))
        if progress:
            progress.advance(len(c))
    return _merge(parts)
