"""The compile switch of the flight core: numba's njit (cached on disk, no fastmath) or, with VFC_JIT=0,
the same functions left as plain Python for debugging and coverage.

`jit` decorates a law; `prange` is numba's parallel range (plain `range` when interpreted). `warm`
compiles, or loads from numba's on-disk cache, the core's entry points once per process and, when it
had to compile, says so in one line on stderr with the time it took.
"""

from __future__ import annotations

import os
import sys
import time
from collections.abc import Callable, Sequence
from typing import Any

ENV = "VFC_JIT"


def enabled() -> bool:
    """True unless VFC_JIT=0 (read when a module of the core is imported)."""
    return os.environ.get(ENV, "1").strip() not in ("0", "false", "no", "off")


_ON = enabled()

if _ON:
    from numba import njit as _njit
    from numba import prange
else:
    prange = range


def jit(fn: Callable | None = None, *, parallel: bool = False) -> Any:
    """numba.njit(cache=True, error_model='numpy', nogil=True): a float error gives inf or NaN (IEEE),
    never an exception, and a compiled call lets other threads run (Dask's worker threads fly their
    chunks at once); or fn itself under VFC_JIT=0. Compilation is lazy: on the first call, not at import."""

    def wrap(f: Callable) -> Any:
        if not _ON:
            return f
        return _njit(cache=True, error_model="numpy", nogil=True, parallel=parallel)(f)

    return wrap if fn is None else wrap(fn)


def refresh_cache(modules: Sequence[Any], sources: Sequence[str]) -> None:
    """Forget numba's cached code of the compiled functions of `modules` when `sources` changed since
    it was cached. numba keys each function's cache on its own file only, and the laws read their
    indices from vfc/core/layout.py as constants frozen at compile time: a changed layout must not load
    code compiled with the old one. A stamp of the sources' bytes sits in each cache folder."""
    if not _ON:
        return
    import hashlib
    from pathlib import Path

    from numba.core.dispatcher import Dispatcher

    stamp = hashlib.sha256(b"".join(Path(f).read_bytes() for f in sources)).hexdigest()
    folders = {
        Path(d._cache._cache_path)
        for m in modules
        for d in vars(m).values()
        if isinstance(d, Dispatcher) and getattr(d._cache, "_cache_path", None)
    }
    for folder in folders:
        mark = folder / "vfc-layout.stamp"
        try:
            if mark.exists() and mark.read_text() == stamp:
                continue
            for index in folder.glob("*.nbi"):  # (an index gone: numba compiles and writes it anew)
                index.unlink()
            folder.mkdir(parents=True, exist_ok=True)
            mark.write_text(stamp)
        except OSError:  # a cache folder numba cannot write either: it will not use it
            continue


def _misses(fn: Any) -> int:
    stats = getattr(fn, "stats", None)
    return sum(stats.cache_misses.values()) if stats is not None else 0


def warm(calls: Sequence[tuple[Any, tuple]], stream=None) -> float:
    """Call each (compiled function, sample arguments) that has no compiled version in this process yet
    (so numba compiles it or loads it from its cache); when anything was compiled, one line on stderr.
    Returns the seconds spent (0.0 when everything was already loaded, or under VFC_JIT=0)."""
    todo = [(f, a) for f, a in calls if _ON and not f.signatures]
    if not todo:
        return 0.0
    t0 = time.perf_counter()
    before = sum(_misses(f) for f, _ in todo)
    for f, args in todo:
        f(*args)
    took = time.perf_counter() - t0
    if sum(_misses(f) for f, _ in todo) > before:
        cache = getattr(todo[0][0].stats, "cache_path", None) or "numba's cache"
        (stream or sys.stderr).write(
            f"vfc: compiled the flight core once ({took:.1f} s, cached in {cache}); later runs load it\n"
        )
    return took
