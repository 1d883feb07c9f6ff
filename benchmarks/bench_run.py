"""Benchmark of `vfc run`: CPU at --speed 1, tick lateness, real-time factor at --speed max, start-up.

How it measures (one run, figures printed with their targets):
- start to first HEARTBEAT: wall time from spawning `python -m vfc run` to the first HEARTBEAT datagram
  on the GCS link (target < 1.5 s);
- CPU at --speed 1, 1 kHz, default telemetry on both default links (GCS and API), each drained by a
  raw UDP listener: the process's user+system CPU time (from /proc/PID/stat) over a steady window after
  start-up, as a share of one core (target <= 3 %, issue 14; it was <= 15 %), over --cpu-runs runs
  (each figure and their median: the same run scatters by about +-30 % in this VM);
- worst tick lateness and late ticks (started more than one tick late): from vfc run's exit statistics;
- real-time factor at --speed max with the same telemetry: from vfc run's exit statistics (target >= 100,
  issue 14; it was >= 20).
Every figure is taken flying `--scenario` (all three loops every tick); CPU and lateness are also
printed for a disarmed vehicle idling on the ground, for comparison. The header gives the interpreter,
the machine and the pure-Python reference step (benchmarks/_timing.py); benchmarks/bench_cli.py reuses
run() for its `vfc run` part.

Usage: python benchmarks/bench_run.py [--config configs/consistent.toml] [--seconds 20] [--cpu-runs 3]
"""

from __future__ import annotations

import argparse
import os
import re
import socket
import statistics
import subprocess
import sys
import threading
import time
from pathlib import Path

from _timing import header  # benchmarks/ is on sys.path when run as a script

ROOT = Path(__file__).resolve().parents[1]
STATS = re.compile(
    r"sim ([\d.]+) s in ([\d.]+) s wall, real-time factor ([\d.]+), (\d+) ticks, (\d+) late, "
    r"worst lateness ([\d.]+) ms"
)


class Drain:
    """A UDP listener that counts datagrams (no parsing: keeps the benchmark's own CPU out of the way)."""

    def __init__(self) -> None:
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", 0))
        self.sock.settimeout(0.2)
        self.port = self.sock.getsockname()[1]
        self.count = 0
        self.first_heartbeat: float | None = None
        self._stop = False
        self._t = threading.Thread(target=self._run, daemon=True)
        self._t.start()

    def _run(self) -> None:
        while not self._stop:
            try:
                data = self.sock.recv(65535)
            except TimeoutError:
                continue
            except OSError:
                return
            self.count += 1
            if self.first_heartbeat is None and _has_heartbeat(data):
                self.first_heartbeat = time.perf_counter()

    def close(self) -> None:
        self._stop = True
        self._t.join(timeout=1)
        self.sock.close()


def _has_heartbeat(data: bytes) -> bool:
    """Walk the MAVLink 2 frames of a datagram (vfc sends one tick's frames together): any HEARTBEAT?"""
    i = 0
    while i + 10 <= len(data) and data[i] == 0xFD:
        if data[i + 7 : i + 10] == b"\0\0\0":  # msgid 0
            return True
        i += 12 + data[i + 1] + (13 if data[i + 2] & 1 else 0)  # header + payload + CRC (+ signature)
    return False


def cpu_s(pid: int) -> float:
    """User + system CPU seconds of a process so far (/proc/PID/stat)."""
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def run_env() -> dict[str, str]:
    """The environment of a spawned `python -m vfc`: this checkout first on PYTHONPATH."""
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join(filter(None, (str(ROOT), env.get("PYTHONPATH"))))
    return env


def run(
    config: str, speed: str, seconds: float, sample: bool, flying: bool = True, links: bool = True
) -> dict:
    gcs, api = Drain(), Drain()
    env = run_env()
    cmd = [
        sys.executable,
        "-m",
        "vfc",
        "run",
        "--config",
        config,
        "--speed",
        speed,
        "--duration",
        str(seconds),
        "--gcs",
        f"udpout:127.0.0.1:{gcs.port}" if links else "none",
        "--api",
        f"udpout:127.0.0.1:{api.port}" if links else "none",
        "--log",
        "warning",
        *(["--scenario"] if flying else []),
    ]
    t0 = time.perf_counter()
    proc = subprocess.Popen(
        cmd, cwd=ROOT, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True
    )
    out: dict = {}
    try:
        if sample:
            while gcs.first_heartbeat is None and proc.poll() is None and time.perf_counter() - t0 < 10:
                time.sleep(0.01)
            time.sleep(2.0)  # let start-up settle
            c0, w0 = cpu_s(proc.pid), time.perf_counter()
            window = max(1.0, seconds - 4.0)
            time.sleep(window)
            c1, w1 = cpu_s(proc.pid), time.perf_counter()
            out["cpu_share"] = (c1 - c0) / (w1 - w0)
            out["cpu_window_s"] = w1 - w0
        _, err = proc.communicate(timeout=seconds * 5 + 60)
    finally:
        if proc.poll() is None:
            proc.kill()
        gcs.close()
        api.close()
    m = STATS.search(err)
    if proc.returncode != 0 or m is None:
        raise SystemExit(f"bench_run: vfc run failed ({proc.returncode}):\n{err}")
    out.update(
        sim_s=float(m.group(1)),
        wall_s=float(m.group(2)),
        rtf=float(m.group(3)),
        ticks=int(m.group(4)),
        late=int(m.group(5)),
        worst_ms=float(m.group(6)),
        datagrams=gcs.count + api.count,
        first_heartbeat_s=None if gcs.first_heartbeat is None else gcs.first_heartbeat - t0,
    )
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--config", default=str(ROOT / "configs" / "consistent.toml"))
    ap.add_argument("--seconds", type=float, default=20.0, help="simulated seconds per run (default: 20)")
    ap.add_argument(
        "--cpu-runs", type=int, default=3, help="--speed 1 runs flying for the CPU figure (default: 3)"
    )
    args = ap.parse_args()
    header(f"vfc run benchmark ({args.config}, 1 kHz base tick, default telemetry on GCS + API links)")
    rts = [run(args.config, "1", args.seconds, sample=True) for _ in range(max(1, args.cpu_runs))]
    rt = rts[0]
    shares = [r["cpu_share"] for r in rts]
    median = statistics.median(shares)
    fast = run(args.config, "max", args.seconds, sample=False)
    bare = run(args.config, "max", args.seconds, sample=False, links=False)
    idle = run(args.config, "1", args.seconds, sample=True, flying=False)
    hb = rt["first_heartbeat_s"]
    print("  flying the config's scenario (--scenario: armed, OFFBOARD on its setpoint, pulse at 5 s),")
    print("  so all three control loops run every tick:")
    print(f"  start to first HEARTBEAT:   {hb:.3f} s   (target < 1.5 s; ratio {hb / 1.5:.2f})")
    each = ", ".join(f"{r['cpu_share'] * 100:.1f}" for r in rts)
    print(
        f"  CPU at --speed 1:           median {median * 100:.1f} % of one core over {len(rts)} runs"
        f" ({each} %, {rt['cpu_window_s']:.1f} s windows)   (target <= 3 %; ratio {median / 0.03:.2f})"
    )
    late, ticks = sum(r["late"] for r in rts), sum(r["ticks"] for r in rts)
    print(
        f"  lateness at --speed 1:      worst {max(r['worst_ms'] for r in rts):.2f} ms,"
        f" {late} late ticks of {ticks}"
        f" ({late / ticks * 100:.3f} %), real-time factor {rt['rtf']:.3f}"
    )
    print(
        f"  real-time factor, max:      {fast['rtf']:.1f}   (target >= 100; ratio {fast['rtf'] / 100:.2f}); "
        f"{fast['datagrams']} datagrams sent in {fast['wall_s']:.2f} s"
    )
    print(
        f"  the same with no links:     {bare['rtf']:.1f}   (so telemetry and link polling take"
        f" {(1 - fast['rtf'] / bare['rtf']) * 100:.0f} % of the wall time with links)"
    )
    print(
        f"  idle on the ground (disarmed, no control loops): CPU {idle['cpu_share'] * 100:.1f} % of one core,"
        f" {idle['late']} late ticks of {idle['ticks']}, worst {idle['worst_ms']:.2f} ms"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
