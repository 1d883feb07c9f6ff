"""The local Dask cluster of `vfc montecarlo --local-cluster N`, sized so Dask and numba share the cores.

Each of the N workers is a process running cores // N tasks at once (at least 1), one a Dask thread:
the compiled batch releases the GIL (numba nogil), so those threads fly their chunks side by side. A
task flies its chunk on its own thread: each worker gets NUMBA_NUM_THREADS = 1 (read by numba when the
worker first imports it; set in the worker's environment by its nanny before any task runs), so a
parallel loop (prange) inside a task cannot multiply the threads, and BLAS and OpenMP get one thread
too (OMP_NUM_THREADS, MKL_NUM_THREADS, OPENBLAS_NUM_THREADS). So workers x threads <= cores. Every
worker loads the compiled code from numba's on-disk cache: it is given this process's NUMBA_CACHE_DIR
(and VFC_JIT, NUMBA_DISABLE_JIT) explicitly.

Workers of a cluster started elsewhere (`--scheduler ADDRESS`) are not started here: start them with
the same settings, e.g. `NUMBA_NUM_THREADS=1 dask worker ADDRESS --nworkers 2 --nthreads 2` on a
4-core machine.
"""

from __future__ import annotations

import os
from typing import Any

PASSED_ON = ("NUMBA_CACHE_DIR", "VFC_JIT", "NUMBA_DISABLE_JIT")  # the same compiled code, the same cache
ONE_THREAD = ("NUMBA_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS")


def usable_cores() -> int:
    """Cores this process may run on (its CPU affinity), at least 1."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not Linux
        return max(1, os.cpu_count() or 1)


def worker_threads(n_workers: int, cores: int | None = None) -> int:
    """Dask threads of each of n_workers workers sharing `cores` (default: usable_cores()), at least 1."""
    return max(1, (cores or usable_cores()) // max(1, n_workers))


def worker_env(environ: dict[str, str] | None = None) -> dict[str, str]:
    """The environment variables a worker process is given: one numba, BLAS and OpenMP thread a task,
    and this process's numba cache and JIT switches (`environ`, default os.environ)."""
    environ = dict(os.environ) if environ is None else environ
    return {**dict.fromkeys(ONE_THREAD, "1"), **{k: environ[k] for k in PASSED_ON if k in environ}}


def local_cluster(n_workers: int, cores: int | None = None) -> Any:
    """A LocalCluster of n_workers processes on 127.0.0.1 (no dashboard), each running
    worker_threads(n_workers, cores) tasks at once, with worker_env(). Needs the 'dask' extra."""
    from dask.distributed import LocalCluster

    threads = worker_threads(n_workers, cores)
    return LocalCluster(n_workers=n_workers, threads_per_worker=threads, processes=True, host="127.0.0.1",
                        dashboard_address=None, env=worker_env())  # fmt: skip


def worker_settings() -> dict[str, Any]:
    """What this process (a worker, when run there by `client.run`) sees: the variables worker_env sets
    or passes on, and numba's thread count and cache folder as numba itself read them."""
    import numba

    seen: dict[str, Any] = {k: os.environ.get(k) for k in (*ONE_THREAD, *PASSED_ON)}
    seen["numba.config.NUMBA_NUM_THREADS"] = numba.config.NUMBA_NUM_THREADS
    seen["numba.get_num_threads()"] = numba.get_num_threads()
    seen["numba.config.CACHE_DIR"] = numba.config.CACHE_DIR
    return seen
