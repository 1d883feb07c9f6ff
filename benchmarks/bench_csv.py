"""Benchmark of writing telemetry.csv: microseconds a row, Python's "%.10g" (the writer before) against
vfc/csvout.py's compiled loop (the same bytes), measured in one run on the rows of a real flight.

Run: python benchmarks/bench_csv.py [--config configs/consistent.toml] [--duration 22] [--repeat 5]
What is timed (time.perf_counter, best of --repeat): the text of all rows, header included, built in
memory (the file write is the same for both and is timed apart, once, as SimResult.write_csv):
- old: one "%.10g" format a row over the rows as a list of tuples (SimResult.write_csv before);
- new, from a list of tuples (today's SimResult.rows) and from an (n, 23) float array (a compiled
  flight's rows): vfc.csvout.csv_bytes, the compiled loop (numba is imported first, as the compiled
  flight core imports it; without it csvout falls back to the old way).
Also printed: the first call of the compiled loop in this process (loading it from numba's disk cache,
or compiling it when the cache is cold) and whether the bytes are identical.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numba  # noqa: F401  (loaded as the compiled flight core loads it)
import numpy as np
from _timing import best_s, header  # benchmarks/ is on sys.path when run as a script

from vfc import config, csvout
from vfc.sim import simulate

ROOT = Path(__file__).resolve().parents[1]


def old_text(columns: tuple[str, ...], rows: list[tuple[float, ...]]) -> bytes:
    """SimResult.write_csv's text before vfc/csvout.py: one % format a row."""
    fmt = ",".join(["%.10g"] * len(columns))
    lines = [",".join(columns)]
    lines.extend([fmt % r for r in rows])
    return ("\n".join(lines) + "\n").encode()


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument(
        "--config", default=str(ROOT / "configs" / "consistent.toml"), help="(default: %(default)s)"
    )
    ap.add_argument(
        "--duration", type=float, default=22.0, help="s of flight whose rows are written (default: 22)"
    )
    ap.add_argument("--repeat", type=int, default=5, help="runs of each, best kept (default: 5)")
    args = ap.parse_args()
    ref = header(
        f"bench_csv: telemetry.csv text, old vs new, rows of {args.config} flown {args.duration:g} s"
    )
    res = simulate(config.load(args.config), args.duration)
    rows, cols = res.rows, res.columns
    table = np.array(rows)
    n = len(rows)
    t0 = time.perf_counter()
    kernel = csvout._kernel(n)
    if kernel is None:
        print("compiled loop: NOT available (no numba, or VFC_JIT=0): 'new' is Python's % as well")
    else:
        kernel(
            table[:1].copy(), np.empty(64 * table.shape[1], np.uint8), np.empty(1, np.int64), csvout._pow10()
        )
        print(f"compiled loop: first call in this process {time.perf_counter() - t0:.3f} s "
              "(numba's disk cache loaded, or compiled if cold)")  # fmt: skip
    same = csvout.csv_bytes(cols, rows) == old_text(cols, rows) == csvout.csv_bytes(cols, table)
    old = best_s(lambda: old_text(cols, rows), args.repeat) / n * 1e6
    new_list = best_s(lambda: csvout.csv_bytes(cols, rows), args.repeat) / n * 1e6
    new_arr = best_s(lambda: csvout.csv_bytes(cols, table), args.repeat) / n * 1e6
    with tempfile.TemporaryDirectory() as tmp:
        whole = best_s(lambda: res.write_csv(Path(tmp) / "telemetry.csv"), args.repeat) / n * 1e6
    print(f"{n} rows x {len(cols)} columns, best of {args.repeat}; bytes identical old/new: {same}")
    print(f"  old, '%.10g' a row (list of tuples):  {old:6.3f} us a row = {old / ref:.3f} ref")
    print(f"  new, compiled, from a list of tuples: {new_list:6.3f} us a row = {new_list / ref:.3f} ref "
          f"({old / new_list:.1f}x faster)")  # fmt: skip
    print(f"  new, compiled, from an (n, 23) array: {new_arr:6.3f} us a row = {new_arr / ref:.3f} ref "
          f"({old / new_arr:.1f}x faster)")  # fmt: skip
    print(f"  SimResult.write_csv (list, file written): {whole:6.3f} us a row")
    return 0 if same else 1


if __name__ == "__main__":
    raise SystemExit(main())
