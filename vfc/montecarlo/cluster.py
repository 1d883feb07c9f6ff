"""The local Dask cluster of `vfc montecarlo --local-cluster N`, sized so numba and Dask share the cores.

Each worker is a process running one task at a time (Dask threads_per_worker = 1); inside a task the
compiled batch spreads its vehicles over numba's threads (prange). Left alone, every worker would start
one numba thread per core and N workers would run N x cores threads on the cores. So each worker gets
cores // N numba threads (at least 1): NUMBA_NUM_THREADS, read by numba when the worker first imports it,
set in the worker's environment by its nanny before any task runs, so workers x threads <= cores. BLAS
and OpenMP stay at 1 thread a worker (OMP_NUM_THREADS, MKL_NUM_THREADS, OPENBLAS_NUM_THREADS: Dask's own
default, restated here). The compiled code is loaded from numba's on-disk cache in every worker: the
workers see this process's NUMBA_CACHE_DIR (and VFC_JIT, NUMBA_DISABLE_JIT), passed explicitly.

Workers of a cluster started elsewhere (`--scheduler ADDRESS`) are not started here: start them with
the same variables, e.g. `NUMBA_NUM_THREADS=2 dask worker ADDRESS --nworkers 2 --nthreads 1` on a
4-core machine.
"""

from __future__ import annotations

import os
from typing import Any

PASSED_ON = ("NUMBA_CACHE_DIR", "VFC_JIT", "NUMBA_DISABLE_JIT")  # the same compiled code, the same cache
ONE_THREAD = ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS")


def usable_cores() -> int:
    """Cores this process may run on (its CPU affinity), at least 1."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not Linux
        return max(1, os.cpu_count() or 1)


def numba_threads(n_workers: int, cores: int | None = None) -> int:
    """Numba threads for each of n_workers workers sharing `cores` (default: usable_cores()), at least 1."""
    return max(1, (cores or usable_cores()) // max(1, n_workers))


def worker_env(threads: int, environ: dict[str, str] | None = None) -> dict[str, str]:
    """The environment variables a worker process is given: numba's threads, one BLAS/OpenMP thread,
    and this process's numba cache and JIT switches (`environ`, default os.environ)."""
    environ = dict(os.environ) if environ is None else environ
    env = {"NUMBA_NUM_THREADS": str(threads), **dict.fromkeys(ONE_THREAD, "1")}
    env.update({k: environ[k] for k in PASSED_ON if k in environ})
    return env


def local_cluster(n_workers: int, cores: int | None = None) -> Any:
    """A LocalCluster of n_workers processes on 127.0.0.1 (no dashboard), one task a worker, each
    worker's numba threads cores // n_workers (worker_env). Needs the 'dask' extra."""
    from dask.distributed import LocalCluster

    env = worker_env(numba_threads(n_workers, cores))
    return LocalCluster(n_workers=n_workers, threads_per_worker=1, processes=True, host="127.0.0.1",
                        dashboard_address=None, env=env)  # fmt: skip


def worker_settings() -> dict[str, Any]:
    """What this process (a worker, when run there by `client.run`) sees: the variables worker_env sets
    or passes on, and numba's thread count and cache folder as numba itself read them."""
    import numba

    seen: dict[str, Any] = {k: os.environ.get(k) for k in ("NUMBA_NUM_THREADS", *ONE_THREAD, *PASSED_ON)}
    seen["numba.config.NUMBA_NUM_THREADS"] = numba.config.NUMBA_NUM_THREADS
    seen["numba.get_num_threads()"] = numba.get_num_threads()
    seen["numba.config.CACHE_DIR"] = numba.config.CACHE_DIR
    return seen
