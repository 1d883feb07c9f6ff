"""telemetry.csv's writer (vfc/csvout.py): the bytes of "%.10g" % v, compiled or not, lists or arrays."""

from __future__ import annotations

import csv
import dataclasses
from pathlib import Path

import numba  # noqa: F401  (loaded, as the flight core loads it: csvout then uses its compiled loop)
import numpy as np
import pytest

from vfc import config, csvout
from vfc.sim import simulate

ROOT = Path(__file__).resolve().parents[1]
EDGES = [0.0, -0.0, np.nan, np.inf, -np.inf, 5e-324, 1e-300, 1e-290, 1e290, 1.7976931348623157e308,
         1e-5, 1e-4, 9.9999999995e-5, 9.9999999994999, 9.9999999995, 99999.999995, 999999999.95, 1e9,
         9999999999.4, 9999999999.5, 1e10, 123456789012.0, 0.5, 1.5, 2.5, 1.0000000005, -1.00000000015,
         0.1, 0.30000000000000004, 1e16, 1e22, 1e23, 1e100, -1e-100, 2.0**-1074 * 3]  # fmt: skip


def _python(columns, rows) -> bytes:
    """What telemetry.csv was before: one "%.10g" a value, Python's float formatting."""
    fmt = ",".join(["%.10g"] * len(columns))
    return ("\n".join([",".join(columns), *(fmt % tuple(r) for r in rows)]) + "\n").encode()


def _values(n: int) -> np.ndarray:
    rng = np.random.default_rng(14)
    bits = rng.integers(0, 2**63, n, dtype=np.int64).view(np.float64)  # every exponent, nan and inf
    return np.concatenate([
        np.array(EDGES),
        rng.standard_normal(n) * 10.0 ** rng.integers(-40, 40, n),
        rng.uniform(-1.0, 1.0, n),
        np.round(rng.uniform(-1000.0, 1000.0, n), 3),  # short decimals: trailing zeros dropped
        np.arange(n) * 1e-3,  # the t column
        bits,
        -bits,
    ])  # fmt: skip


@pytest.mark.parametrize("width", [1, 7])
def test_compiled_text_is_the_bytes_of_python_percent_format(width):
    v = _values(20000)
    rows = v[: v.size // width * width].reshape(-1, width)
    cols = [f"c{i}" for i in range(width)]
    assert csvout._kernel(len(rows)) is not None  # the compiled loop, not the fallback
    assert csvout.csv_bytes(cols, rows) == _python(cols, rows.tolist())


def test_rows_left_to_python_are_spliced_in_their_place():
    """A value near a rounding tie (1.0000000005), not finite or beyond 1e290 sends its row to Python;
    the rows around it stay compiled, the order and the bytes stay those of "%.10g"."""
    rows = np.array([[1.0, 2.0], [1.0000000005, 3.0], [4.0, 5.0], [np.nan, 6.0], [7.0, 1e300], [8.0, 9.0]])
    out = np.empty(rows.size * 18, np.uint8)
    ends = np.empty(len(rows), np.int64)
    left = csvout._compiled()(rows, out, ends, csvout._pow10())
    assert left == 3 and np.array_equal(np.diff(ends, prepend=0) == 0, [0, 1, 0, 1, 1, 0])
    assert csvout.csv_bytes(["a", "b"], rows) == _python(["a", "b"], rows.tolist())
    assert csvout.csv_bytes(["a", "b"], rows[:1]).endswith(b"1,2\n")


def test_without_the_jit_the_python_path_writes_the_same(monkeypatch):
    rows = _values(500)[:2000].reshape(-1, 4)
    fast = csvout.csv_bytes("abcd", rows)
    monkeypatch.setenv("VFC_JIT", "0")
    assert csvout._kernel(len(rows)) is None
    assert csvout.csv_bytes("abcd", rows) == fast == csvout.csv_bytes("abcd", rows.tolist())


def test_empty_and_misshapen_tables():
    assert csvout.csv_bytes(["a", "b"], []) == b"a,b\n" == csvout.csv_bytes(["a", "b"], np.empty((0, 2)))
    with pytest.raises(ValueError, match="3 columns"):
        csvout.csv_bytes(["a", "b", "c"], np.zeros((4, 2)))


@pytest.mark.parametrize("kind", ["list", "array"])
def test_telemetry_csv_reads_back_as_the_rows_to_10_digits(tmp_path, kind):
    """vfc sim's telemetry.csv, from rows as a list of tuples or as an (n, 23) array: the header is
    the columns, each line one row, each value its row's to 10 significant digits (and the same bytes
    as before)."""
    res = simulate(config.load(ROOT / "configs" / "consistent.toml"), 1.5)
    if kind == "array":
        res = dataclasses.replace(res, rows=np.array(res.rows))  # type: ignore[arg-type]
    path = tmp_path / "telemetry.csv"
    res.write_csv(path)
    with path.open() as fh:
        lines = list(csv.reader(fh))
    assert tuple(lines[0]) == res.columns and len(lines) == len(res.rows) + 1 == 1502
    back = np.array(lines[1:], dtype=np.float64)
    want = np.asarray(res.rows, dtype=np.float64)
    assert np.isfinite(want).all()
    np.testing.assert_allclose(back, want, rtol=5e-10, atol=0)
    assert path.read_bytes() == _python(res.columns, np.asarray(res.rows).tolist())
