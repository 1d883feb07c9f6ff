"""Float rows to CSV text, each value as the bytes of "%.10g" % v, formatted by a compiled loop.

Why: Python's "%.10g" costs about 0.2 us a value (23 a telemetry row, 4-14 us a row), more than the
compiled flight itself; numpy has no faster exact way (a vectorised version of the method below measured
no faster than Python's own formatting: its gathers and masks cost as much). The loop here (numba) splits
each value into sign, decimal exponent X and its 10 significant digits m (10^9 <= m < 10^10) by float
arithmetic and writes the layout "%.10g" chooses: fixed for -4 <= X < 10, else exponent with a sign and
at least two digits, trailing zeros dropped.

Exactness: m = rint(|v| * 10^(9 - X)). The power of ten is correctly rounded and the product rounded
once, a relative error of at most 2^-52, so at most 2.3e-6 on the 10^10 scale (floor and the fraction
s - floor(s) are exact); m is therefore the correctly rounded significand unless the scaled value lies
within 1e-5 of a half-integer. A row holding such a value (one in a few thousand telemetry rows), or a
value that is not finite or beyond 10^+-290, is formatted by Python's "%.10g" instead. The text is
byte-identical to "%.10g" % v; tests/test_csvout.py compares the two over random, edge and telemetry
values. Without numba, with the JIT switched off (VFC_JIT=0 or NUMBA_DISABLE_JIT=1), or for a table too
small to pay for loading numba when nothing has loaded it yet, every row is formatted by Python's "%":
the same bytes, 3-4x slower. The loop compiles once (about 1 s) into numba's on-disk cache.
"""

from __future__ import annotations

import functools
import math
import os
import sys
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np

_POW_OFF = 300  # POW10[k + _POW_OFF] = 10^k, k = -300 .. 300
_LIMIT = 1e290  # beyond 10^+-290 Python formats the row
_TIE = 1e-5  # distance to a half-integer under which Python formats the row (4x the error bound)
_COMMA, _NL, _MINUS, _PLUS, _DOT, _ZERO, _E = 44, 10, 45, 43, 46, 48, 101
_FIELD = 18  # at most 17 bytes of text ("-1.234567891e-100") and a separator
_BLOCK = 2048  # rows a call of the compiled loop: its buffer (about 0.8 MB) stays in cache
_PAYS_ROWS = 100_000  # rows whose Python formatting (about 4 us each) costs more than loading numba


def _put(v: float, bits: int, out: np.ndarray, p: int, pow10: np.ndarray) -> int:
    """Write "%.10g" % v at out[p:] (bits: v's IEEE 754 bits); the position after it, or -1 if Python
    must format v."""
    a = abs(v)
    if not a <= _LIMIT:  # also nan and inf
        return -1
    if math.copysign(1.0, v) < 0.0:
        out[p] = _MINUS
        p += 1
    if a == 0.0:
        out[p] = _ZERO
        return p + 1
    if a < 1.0 / _LIMIT:
        return -1
    x = math.floor((((bits >> 52) & 0x7FF) - 1023) * 0.30102999566398120)  # log10(a), maybe one low
    s = a * pow10[9 - x + _POW_OFF]
    if s < 1e9 or s >= 1e10:  # one off: move by one and scale again
        x += -1 if s < 1e9 else 1
        s = a * pow10[9 - x + _POW_OFF]
    f = math.floor(s)
    if abs(s - f - 0.5) < _TIE:
        return -1
    m = np.uint64(f) + np.uint64(1 if s - f > 0.5 else 0)
    if m >= np.uint64(10_000_000_000):  # rounded up to 10^10: the next power, one digit
        m = np.uint64(1_000_000_000)
        x += 1
    ten, zero = np.uint64(10), np.uint64(_ZERO)  # unsigned throughout (int64 + uint64 is a float)
    n = 10  # significant digits once trailing zeros are dropped
    while m % ten == 0:
        m //= ten
        n -= 1
    fixed = -4 <= x < 10
    if fixed and x < 0:  # 0.000ddd
        out[p] = _ZERO
        out[p + 1] = _DOT
        p += 2
        for _ in range(-x - 1):
            out[p] = _ZERO
            p += 1
    frac = (n - x - 1 if n > x + 1 else 0) if fixed and x >= 0 else 0 if fixed else n - 1
    end = p + n + (1 if frac > 0 else 0)
    e = end - 1
    for _ in range(frac):  # the digits, last first: the fraction's, the dot, the rest
        q = m // ten
        out[e] = zero + (m - q * ten)
        m = q
        e -= 1
    if frac > 0:
        out[e] = _DOT
        e -= 1
    for _ in range(n - frac):
        q = m // ten
        out[e] = zero + (m - q * ten)
        m = q
        e -= 1
    p = end
    if fixed:
        for _ in range(x + 1 - n):  # the integer part's trailing zeros
            out[p] = _ZERO
            p += 1
        return p
    out[p] = _E
    out[p + 1] = _MINUS if x < 0 else _PLUS
    p += 2
    ax = abs(x)
    if ax >= 100:
        out[p] = _ZERO + ax // 100
        p += 1
    out[p] = _ZERO + ax // 10 % 10
    out[p + 1] = _ZERO + ax % 10
    return p + 2


def _rows(table: np.ndarray, out: np.ndarray, ends: np.ndarray, pow10: np.ndarray) -> int:
    """Write every row of table as a CSV line into out; ends[i] is where row i's line ends. A row that
    Python must format is left empty (ends[i] == ends[i - 1]) and counted in the result."""
    bits = table.view(np.int64)  # the binary exponent is read from the bits (no libm call)
    p = 0
    left = 0
    for i in range(table.shape[0]):
        start = p
        for j in range(table.shape[1]):
            p = _put(table[i, j], bits[i, j], out, p, pow10)
            if p < 0:
                break
            out[p] = _COMMA if j < table.shape[1] - 1 else _NL
            p += 1
        if p < 0:
            p = start
            left += 1
        ends[i] = p
    return left


def _kernel(n_rows: int) -> Callable | None:
    """The compiled _rows, or None (Python's "%" then): without numba, with the JIT switched off
    (VFC_JIT=0, NUMBA_DISABLE_JIT=1), or when loading numba (about 0.3 s) would cost more than it saves
    (numba not loaded yet by the flight core and fewer than _PAYS_ROWS rows)."""
    from vfc.jit import enabled  # the flight core's switch

    if not enabled() or os.environ.get("NUMBA_DISABLE_JIT", "0") not in ("", "0"):
        return None
    if "numba" not in sys.modules and n_rows < _PAYS_ROWS:
        return None
    return _compiled()


@functools.cache
def _compiled() -> Callable | None:
    """_rows compiled by numba (cached on disk), None without numba."""
    try:
        import numba
    except ImportError:
        return None
    put = numba.njit(cache=True, nogil=True)(_put)
    rows = type(_rows)(_rows.__code__, dict(_rows.__globals__, _put=put), _rows.__name__)
    return numba.njit(cache=True, nogil=True)(rows)


@functools.cache
def _pow10() -> np.ndarray:
    return np.array([float(f"1e{k}") for k in range(-_POW_OFF, _POW_OFF + 1)])


def _python_lines(table: np.ndarray | Sequence[Sequence[float]], width: int) -> list[str]:
    fmt = ",".join(["%.10g"] * width) + "\n"
    return [fmt % tuple(r) for r in (table.tolist() if isinstance(table, np.ndarray) else table)]


def csv_bytes(columns: Sequence[str], rows: np.ndarray | Sequence[Sequence[float]]) -> bytes:
    """The CSV text of a header and float rows (a 2-D array or a sequence of tuples): each value
    "%.10g" % v, comma-separated, one line a row ending in a newline."""
    head = (",".join(columns) + "\n").encode()
    kernel = _kernel(len(rows))
    if kernel is None:
        return head + "".join(_python_lines(rows, len(columns))).encode()
    table = np.asarray(rows, dtype=np.float64)
    if table.size == 0:
        table = table.reshape(0, len(columns))
    if table.ndim != 2 or table.shape[1] != len(columns):
        raise ValueError(f"rows of shape {table.shape} for {len(columns)} columns")
    table = np.ascontiguousarray(table)
    out = np.empty(min(len(table), _BLOCK) * table.shape[1] * _FIELD, np.uint8)  # reused: stays in cache
    ends = np.empty(min(len(table), _BLOCK), np.int64)
    parts = [head]
    for b in range(0, len(table), _BLOCK):
        block = table[b : b + _BLOCK]
        left = kernel(block, out, ends, _pow10())
        p = 0
        if left:  # splice in Python's text of the rows left empty
            for i in np.flatnonzero(np.diff(ends[: len(block)], prepend=0) == 0).tolist():
                parts.append(out[p : ends[i]].tobytes())
                parts.extend(s.encode() for s in _python_lines(block[i : i + 1], len(columns)))
                p = ends[i]
        parts.append(out[p : ends[len(block) - 1]].tobytes())
    return b"".join(parts)


def write_csv(path: Path, columns: Sequence[str], rows: np.ndarray | Sequence[Sequence[float]]) -> None:
    """Write csv_bytes(columns, rows) to path."""
    Path(path).write_bytes(csv_bytes(columns, rows))
