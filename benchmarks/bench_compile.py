"""Benchmark of the compiled core's start-up: cold compile, warm load, and the first HEARTBEAT of
`vfc run` with a warm cache.

Run: python benchmarks/bench_compile.py [--repeat 3] [--port 14650]
Each figure is a new interpreter (subprocess), best of --repeat except the cold compile (once):
- cold: `vfc.core.entry.warm(batch=True)` with NUMBA_CACHE_DIR an empty folder (what the first run after
  install pays: every entry point compiled, serial and parallel flight loops), seconds inside warm;
- warm: the same call again with that cache (numba loads it), and the interpreter's whole start for it;
- first HEARTBEAT: `vfc run --config consistent --gcs udpout:127.0.0.1:PORT --api none` started, the
  wall time until a pymavlink `udpin` socket on PORT receives its first HEARTBEAT (default cache, warm).
The machine may be shared: these are wall times of one machine at one moment.
"""

from __future__ import annotations

import argparse
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
WARM = (
    "import time; t = time.perf_counter(); import vfc.core.entry as e; e.warm(batch=True); "
    "print(time.perf_counter() - t)"
)
TARGET_S = 1.5  # first HEARTBEAT with a warm cache


def _warm_call(env: dict) -> tuple[float, float]:
    t0 = time.perf_counter()
    r = subprocess.run([sys.executable, "-c", WARM], env=env, capture_output=True, text=True, check=True)
    return float(r.stdout.strip().splitlines()[-1]), time.perf_counter() - t0


def first_heartbeat_s(port: int, timeout_s: float = 30.0) -> float:
    """Wall seconds from starting `vfc run` to its first HEARTBEAT on udp 127.0.0.1:port."""
    from pymavlink import mavutil

    conn = mavutil.mavlink_connection(f"udpin:127.0.0.1:{port}", source_system=255)
    cmd = [
        sys.executable,
        "-m",
        "vfc.cli",
        "run",
        "--config",
        "consistent",
        "--gcs",
        f"udpout:127.0.0.1:{port}",
        "--api",
        "none",
    ]
    t0 = time.perf_counter()
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        while time.perf_counter() - t0 < timeout_s:
            m = conn.recv_match(type="HEARTBEAT", blocking=True, timeout=0.05)
            if m is not None and m.get_srcSystem() == 1:
                return time.perf_counter() - t0
        raise TimeoutError(f"no HEARTBEAT within {timeout_s} s")
    finally:
        proc.terminate()
        proc.wait(10)
        conn.close()


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--port", type=int, default=14650)
    args = ap.parse_args()
    print(
        f"interpreter {sys.executable} (Python {platform.python_version()}); {os.cpu_count()} cpus, "
        f"load average {os.getloadavg()[0]:.2f} (shared machine)"
    )
    with tempfile.TemporaryDirectory() as cache:
        env = {**os.environ, "NUMBA_CACHE_DIR": cache}
        env.pop("VFC_JIT", None)
        cold, cold_wall = _warm_call(env)
        warm = [_warm_call(env) for _ in range(args.repeat)]
    print(
        f"cold compile (empty cache)  : {cold:.2f} s in warm(), {cold_wall:.2f} s for the whole interpreter"
    )
    print(
        f"warm load (cache present)   : {min(w for w, _ in warm):.3f} s in warm(), "
        f"{min(t for _, t in warm):.2f} s for the whole interpreter"
    )
    subprocess.run([sys.executable, "-c", WARM], check=True, capture_output=True)  # default cache warm
    hb = min(first_heartbeat_s(args.port) for _ in range(args.repeat))
    print(
        f"first HEARTBEAT of vfc run  : {hb:.2f} s (warm cache); target < {TARGET_S} s: "
        f"{'met' if hb < TARGET_S else 'NOT met'}"
    )


if __name__ == "__main__":
    main()
