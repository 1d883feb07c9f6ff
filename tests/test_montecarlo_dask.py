"""`vfc montecarlo` on a real local Dask cluster of worker processes (127.0.0.1): the workers share the
cores (cores // workers Dask threads each, one numba and BLAS thread a task), see this process's numba
cache and JIT switches, load what another worker compiled, and fly the same results as one process."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import cloudpickle
import numpy as np
from dask.distributed import Client

from vfc import config
from vfc.cli import main
from vfc.montecarlo import VarySpec, run, sample
from vfc.montecarlo.cluster import local_cluster, usable_cores, worker_env, worker_settings, worker_threads

ROOT = Path(__file__).resolve().parents[1]
CONS = ROOT / "configs" / "consistent.toml"
cloudpickle.register_pickle_by_value(sys.modules[__name__])  # the workers run this file's functions


def test_threads_per_worker_never_oversubscribe_the_cores():
    for cores in range(1, 17):
        for workers in range(1, 20):
            t = worker_threads(workers, cores)
            assert t >= 1 and (workers * t <= cores or t == 1)
            assert workers * (t + 1) > cores  # and no core left idle that a thread more could use
    env = worker_env({"NUMBA_CACHE_DIR": "/c", "VFC_JIT": "0", "HOME": "/h", "NUMBA_NUM_THREADS": "7"})
    assert env == {"NUMBA_NUM_THREADS": "1", "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1",
                   "OPENBLAS_NUM_THREADS": "1", "NUMBA_CACHE_DIR": "/c", "VFC_JIT": "0"}  # fmt: skip


def test_local_cluster_workers_see_their_threads_and_the_numba_cache(tmp_path, monkeypatch):
    """Two worker processes, cores // 2 Dask threads each, one numba thread a task (this process's
    NUMBA_NUM_THREADS not inherited), this process's numba cache; the same results as one process."""
    cache = str(tmp_path / "numba-cache")
    monkeypatch.setenv("NUMBA_CACHE_DIR", cache)
    monkeypatch.setenv("NUMBA_NUM_THREADS", "7")
    cfg = config.with_value(config.load(CONS), "SCN_PULSE_T", 0.8)
    cfgs, _ = sample(cfg, [VarySpec.parse("VEH_MASS=rel:uniform:-0.2,0.2")], 4, 3)
    local = run(cfgs, 0.5, chunk=4)
    with local_cluster(2) as cluster, Client(cluster) as client:
        seen = client.run(worker_settings)
        pids = client.run(lambda: __import__("os").getpid())
        threads = [w["nthreads"] for w in client.scheduler_info()["workers"].values()]
        remote = run(cfgs, 0.5, chunk=1, client=client)
    assert len(seen) == 2 and len(set(pids.values())) == 2  # two worker processes
    assert threads == [worker_threads(2)] * 2 == [max(1, usable_cores() // 2)] * 2
    assert sum(threads) <= max(2, usable_cores())
    for s in seen.values():
        assert s["NUMBA_NUM_THREADS"] == "1" and s["numba.config.NUMBA_NUM_THREADS"] == 1
        assert s["numba.get_num_threads()"] == 1
        assert s["OMP_NUM_THREADS"] == s["MKL_NUM_THREADS"] == s["OPENBLAS_NUM_THREADS"] == "1"
        assert s["NUMBA_CACHE_DIR"] == cache and s["numba.config.CACHE_DIR"] == cache
    for k in local:
        np.testing.assert_array_equal(local[k], remote[k], err_msg=k)


def test_cli_local_cluster_flies_and_writes_the_same_summary(tmp_path, capsys):
    argv = ["montecarlo", "--config", str(CONS), "--n", "4", "--duration", "0.4", "--seed", "5", "--vary",
            "VEH_MASS=rel:uniform:-0.2,0.2", "--no-plots"]  # fmt: skip
    assert main([*argv, "--out", str(tmp_path / "one")]) == 0
    assert main([*argv, "--out", str(tmp_path / "dask"), "--local-cluster", "2", "--chunk", "2"]) == 0
    assert "4 vehicles" in capsys.readouterr().out
    one, dask = (json.loads((tmp_path / d / "summary.json").read_text()) for d in ("one", "dask"))
    assert (tmp_path / "one" / "runs.csv").read_text() == (tmp_path / "dask" / "runs.csv").read_text()
    assert one == dask and one["n"] == 4


def _compiled_csv_loop_cache_use() -> tuple[int, int]:
    """In a worker: call csvout's compiled loop once; (disk-cache hits, misses) of its dispatcher."""
    from vfc import csvout

    loop = csvout._compiled()
    loop(np.ones((1, 1)), np.empty(64, np.uint8), np.empty(1, np.int64), csvout._pow10())
    return sum(loop.stats.cache_hits.values()), sum(loop.stats.cache_misses.values())


def test_local_cluster_workers_load_compiled_code_from_the_shared_disk_cache(tmp_path, monkeypatch):
    """The first worker compiles (a miss) into this process's NUMBA_CACHE_DIR, the second loads it."""
    cache = tmp_path / "numba-cache"
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(cache))
    with local_cluster(2) as cluster, Client(cluster) as client:
        first, second = sorted(client.scheduler_info()["workers"])
        compiled = client.run(_compiled_csv_loop_cache_use, workers=[first])[first]
        loaded = client.run(_compiled_csv_loop_cache_use, workers=[second])[second]
    assert compiled == (0, 1) and loaded == (1, 0)
    assert any(p.suffix == ".nbi" for p in cache.rglob("*"))  # numba's index files, in that folder
