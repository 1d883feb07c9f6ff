"""The compiled flight core: its layouts name every field, the interpreted switch (VFC_JIT=0) flies the
same source to the same telemetry, and the compile is said once and cached."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from vfc import config
from vfc.control.allocation import Allocation
from vfc.control.attitude import AttitudeGains
from vfc.control.nftsm import Axis
from vfc.control.pid import PIDGains
from vfc.control.position import PositionGains
from vfc.control.rate import RateGains
from vfc.control.rotor import RotorGains
from vfc.core import layout as L
from vfc.core.layout import flat, offsets
from vfc.sim import simulate

ROOT = Path(__file__).resolve().parents[1]
CHILD_TIMEOUT_S = 300  # a cold numba cache compiles the core first (about 10 s on a quiet machine)


def _cfg(preset: str = "consistent", **values):
    cfg = config.load(ROOT / "configs" / f"{preset}.toml")
    for name, v in values.items():
        cfg = config.with_value(cfg, name, v)
    return cfg


@pytest.mark.parametrize(
    ("make", "prefix", "size"),
    [
        (lambda c: PositionGains.from_config(c).axes[0], "AX_", L.AXIS_SIZE),
        (PositionGains.from_config, "P_", L.P_SIZE),
        (AttitudeGains.from_config, "A_", L.A_SIZE),
        (RotorGains.from_config, "R_", L.R_SIZE),
        (Allocation.from_config, "AL_", L.AL_SIZE),
        (RateGains.from_config, "RG_", L.RG_SIZE),
    ],
)
def test_each_block_layout_names_its_dataclass_fields_at_their_packed_index(make, prefix, size):
    g = make(_cfg())
    at = offsets(g)
    assert len(flat(g)) == size
    for field, i in at.items():
        name = prefix + field.upper()
        assert getattr(L, name) == i, name
        first = flat(getattr(g, field))[0]
        assert g.packed()[getattr(L, name)] == first, name


def test_pid_layout_names_its_own_gains_and_the_gains_vector_carries_every_block():
    g = PIDGains.from_config(_cfg(CTL_CONTROLLER="pid"))
    at = offsets(g)
    for field in (
        "pos_p",
        "vel_max_xy",
        "vel_max_z",
        "vel_p",
        "vel_i",
        "vel_d",
        "vel_i_max",
        "att_p",
        "rate_max",
        "rate_p",
        "rate_i",
        "rate_d",
        "rate_i_max",
        "inertia",
        "gravity",
    ):
        assert getattr(L, "PID_" + field.upper()) == at[field], field
    v = g.packed()
    assert v.shape == (L.G_SIZE,) and v[L.G_KIND] == L.KIND_PID
    assert v[L.G_PID + L.PID_GRAVITY] == g.gravity and v[L.G_POS + L.P_MASS] == g.pos.mass
    assert v[L.G_ROT + L.R_KAPPA] == g.rot.kappa and v[L.G_ALLOC + L.AL_WSQ_MAX] == g.alloc.wsq_max
    assert isinstance(PositionGains.from_config(_cfg()).axes[0], Axis)


# Flights of the interpreted-vs-compiled comparison: NFTSM raw, PID, a shaped step, the paper's preset.
FLIGHTS = [
    {},
    {"CTL_CONTROLLER": "pid"},
    {"SCN_SHAPE": True, "SCN_Z0": 3.0, "SCN_X_D": 4.0, "SCN_Y_D": -2.0, "SCN_Z_D": 3.5},
    {"preset": "paper"},
]
DURATION = 0.6  # s: the take-off transient, where every law is active


def _fly_all() -> list[list[list[float]]]:
    out = []
    for f in FLIGHTS:
        f = dict(f)
        preset = f.pop("preset", "consistent")
        out.append(simulate(_cfg(preset, **f), DURATION).table.tolist())
    return out


def _python(code: str, env: dict) -> subprocess.CompletedProcess:
    """`python -c code` in a child interpreter with env (a timeout fails the test)."""
    cmd = [sys.executable, "-c", code]
    return subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=CHILD_TIMEOUT_S, check=False)


def test_interpreted_mode_flies_the_same_source_to_the_same_telemetry(tmp_path):
    """VFC_JIT=0 in a child interpreter: the decorated laws stay Python (no numba imported) and the
    telemetry equals the compiled flight's."""
    here, out = str(Path(__file__).parent), str(tmp_path / "py.json")
    code = (
        f"import json, sys; sys.path.insert(0, {here!r}); import test_core, vfc.jit as j; "
        "assert not j._ON and 'numba' not in sys.modules; "
        f"json.dump(test_core._fly_all(), open({out!r}, 'w')); print('numba' in sys.modules)"
    )
    r = _python(code, {**os.environ, "VFC_JIT": "0"})
    assert r.returncode == 0, r.stderr[-3000:]
    assert r.stdout.strip() == "False"  # interpreted all the way: numba never imported
    interpreted = json.loads((tmp_path / "py.json").read_text())
    compiled = _fly_all()
    for f, a, b in zip(FLIGHTS, interpreted, compiled):
        a, b = np.array(a), np.array(b)
        assert a.shape == b.shape == (round(DURATION / 0.001) + 1, 23)
        assert np.max(np.abs(a - b)) <= 1e-9, f


def test_the_first_compile_is_said_once_and_the_next_run_loads_the_cache(tmp_path):
    """An empty numba cache (NUMBA_CACHE_DIR): the first run prints one line saying it compiled the
    flight core and how long it took; the second run, same cache, prints nothing and flies the same;
    a cache stamped with another vfc/core/layout.py is compiled again."""
    cfg = str(ROOT / "configs" / "consistent.toml")
    code = (
        "from vfc import config; from vfc.sim import simulate; "
        f"r = simulate(config.load({cfg!r}), 0.05); print(r.rows[-1])"
    )
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path / "cache")}
    env.pop("VFC_JIT", None)
    runs = [_python(code, env) for _ in range(2)]
    # A cache made with another layout (its stamp differs) is forgotten and compiled again.
    for mark in (tmp_path / "cache").rglob("vfc-layout.stamp"):
        mark.write_text("another layout")
    runs.append(_python(code, env))
    for r in runs:
        assert r.returncode == 0, r.stderr[-3000:]
    said = [ln for ln in runs[0].stderr.splitlines() if "compiled the flight core once" in ln]
    assert len(said) == 1 and " s, cached in " in said[0], runs[0].stderr
    assert "compiled" not in runs[1].stderr, runs[1].stderr
    assert "compiled the flight core once" in runs[2].stderr, runs[2].stderr
    assert runs[0].stdout == runs[1].stdout == runs[2].stdout
    assert any((tmp_path / "cache").rglob("*.nbi"))  # numba's index files are there


def test_the_compiled_tick_allocates_nothing():
    """numba's runtime counts its allocations (NUMBA_NRT_STATS=1): a flight loop call of 2000 ticks
    makes exactly as many as one of 10 (the call boundary's array wrappers), none a tick, rows and
    scores both kept."""
    cfg = str(ROOT / "configs" / "consistent.toml")
    code = (
        "from numba.core.runtime import rtsys; from vfc import config; "
        "from vfc.core.entry import ARGS, FLY_ROWS, FLY_SCORE, flight_arrays, fly, warm; "
        "from vfc.sim import load_vehicle; w = FLY_ROWS | FLY_SCORE; "
        f"warm(); a = flight_arrays(1, 2021); load_vehicle(a, 0, config.load({cfg!r})); "
        "args = [a[k] for k in ARGS]; fly(0, 1, 0, 2020, 0.001, w, *args); d = []\n"
        "for k0, k1 in ((1, 11), (11, 2011)):\n"
        "    s0 = rtsys.get_allocation_stats(); fly(k0, k1, 0, 2020, 0.001, w, *args)\n"
        "    s1 = rtsys.get_allocation_stats(); d.append((s1.alloc - s0.alloc, s1.mi_alloc - s0.mi_alloc))\n"
        "print(d)"
    )
    r = _python(code, {**os.environ, "NUMBA_NRT_STATS": "1"})
    assert r.returncode == 0, r.stderr[-3000:]
    short, long_ = json.loads(r.stdout.strip().replace("(", "[").replace(")", "]"))
    assert short == long_, (short, long_)
