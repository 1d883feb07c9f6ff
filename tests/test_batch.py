"""batch == sequential, bit for bit, vehicle by vehicle (the cases are in batch_cases.py).

The flights are the same compiled tick (vfc.core.entry.fly_vehicle) either way, so their telemetry is
equal by construction. The metrics accumulator is numpy, whose SIMD builds of cos and arccos (AVX2 /
AVX-512 dispatch) differ from libm in the last bit on some inputs (peak_tilt_rad by one ulp): the
strict comparison with flight_metrics is made with numpy's CPU dispatch held at its baseline (the same
elementary functions as `math`), in a child interpreter with NPY_DISABLE_CPU_FEATURES naming the targets
this machine dispatches to. Production runs keep the fast paths.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent


def _dispatched() -> list[str]:
    """numpy's dispatch targets above its baseline that this CPU has."""
    try:
        from numpy._core import _multiarray_umath as mu
    except ImportError:  # numpy 1.x
        from numpy.core import _multiarray_umath as mu  # type: ignore[no-redef]
    return [f for f in mu.__cpu_dispatch__ if mu.__cpu_features__.get(f)]


FEATURES = [] if os.environ.get("NPY_DISABLE_CPU_FEATURES") else _dispatched()

if FEATURES:

    def test_batch_equals_sequential_with_numpy_at_its_baseline_dispatch():
        env = {**os.environ, "NPY_DISABLE_CPU_FEATURES": " ".join(FEATURES)}
        cmd = [sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", str(HERE / "batch_cases.py")]
        r = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=600, check=False)
        assert r.returncode == 0 and " passed" in r.stdout, r.stdout[-4000:] + r.stderr[-2000:]

else:
    from batch_cases import *  # noqa: F403  (the cases themselves, run here)
