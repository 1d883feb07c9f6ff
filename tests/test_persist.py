"""Parameter persistence: round trip, atomic replacement, survival of a SIGKILL mid-writing."""

from __future__ import annotations

import contextlib
import os
import signal
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from vfc import config, persist
from vfc.errors import ConfigError


def test_round_trip_all_types(tmp_path: Path) -> None:
    values = {"VEH_MASS": 0.7, "POS_M": 3, "CTL_ANTIWINDUP": True, "ATT_KINEMATICS": "euler"}
    path = tmp_path / "params.toml"
    persist.save(path, values)
    assert persist.load(path) == values
    cfg = persist.apply(config.build({}), persist.load(path))
    assert cfg.vehicle.mass == 0.7 and cfg.attitude.kinematics == "euler" and cfg.control.antiwindup


def test_float_exact_and_no_temp_left(tmp_path: Path) -> None:
    path = tmp_path / "p.toml"
    persist.save(path, {"POS_ALPHA_X": 0.1 + 0.2})
    assert persist.load(path)["POS_ALPHA_X"] == 0.1 + 0.2
    assert [p.name for p in tmp_path.iterdir()] == ["p.toml"]


def test_bad_persisted_value_names_file_and_key(tmp_path: Path) -> None:
    path = tmp_path / "p.toml"
    path.write_text("[vehicle]\nmass = -1.0\n")
    with pytest.raises(ConfigError) as err:
        persist.load(path)
    assert str(path) in str(err.value) and "vehicle.mass" in str(err.value)


def test_nan_is_never_written(tmp_path: Path) -> None:
    with pytest.raises(ValueError):
        persist.save(tmp_path / "p.toml", {"VEH_MASS": float("nan")})
    assert not (tmp_path / "p.toml").exists()


def test_sigkill_while_rewriting_leaves_a_whole_file(tmp_path: Path) -> None:
    """A writer killed at a random moment of a rewrite loop leaves the old or new content, never torn."""
    path = tmp_path / "p.toml"
    persist.save(path, {"VEH_MASS": 0.5})
    script = textwrap.dedent(f"""
        import sys
        from pathlib import Path
        from vfc import persist
        path = Path({str(path)!r})
        sys.stdout.write("go\\n"); sys.stdout.flush()
        i = 0
        while True:
            i += 1
            persist.save(path, {{"VEH_MASS": 0.5 + (i % 1000) * 1e-4, "POS_ALPHA_X": float(i % 97 + 1)}})
    """)
    proc = subprocess.Popen([sys.executable, "-c", script], stdout=subprocess.PIPE, text=True)
    assert proc.stdout is not None and proc.stdout.readline() == "go\n"
    # Let it rewrite for a bounded number of file generations, then kill it mid-loop.
    seen = set()
    for _ in range(200000):
        with contextlib.suppress(FileNotFoundError):
            seen.add(path.stat().st_mtime_ns)
        if len(seen) > 20:
            break
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait(timeout=10)
    values = persist.load(path)
    assert 0.5 <= values["VEH_MASS"] < 0.6
