"""Benchmark of whole `vfc` commands timed from outside (issue 14, "Must show"): what a user waits for.

Parts (--part, default all), each printed with how it was measured:
- sim: `vfc sim --no-plots` (telemetry.csv, metrics.json and summary written) for a 22 s and a 2 s
  flight, wall time of the whole process (spawn to exit), best of --repeat each; the marginal cost is
  (t22 - t2) / 20 s of simulated time, so start-up (interpreter, imports, loading compiled code) cancels
  out; printed as a real-time factor (target >= 100).
- montecarlo: `vfc montecarlo --n N --duration 10 --chunk ceil(N / K)` for each N of --mc-n and each
  --workers K of --mc-workers (a chunk a process), the whole command (plots included unless
  --mc-no-plots) timed from spawn to exit, best of --repeat, and once more on one core (`--workers 1`,
  the process pinned to CPU 0 with NUMBA_NUM_THREADS=1); vehicle-steps/s = N x (ticks of a 10 s
  flight, t = 0 included) / wall (target >= 3M on both cores at N = 1000).
- run: `vfc run` flying its scenario with default telemetry on both links (benchmarks/bench_run.py's
  run(): a raw UDP drain on each): CPU of one core at --speed 1 over a steady window (/proc/PID/stat)
  (target <= 3 %), real-time factor at --speed max from vfc run's exit statistics (target >= 100).
- swarm: `vfc swarm --count 20 --speed 1 --log info` (vehicles disarmed on the ground, each a `vfc run`
  client of the swarm's Zenoh router), after all are heard on the bus: the vehicles' CPU over --seconds
  from /proc, per vehicle; late ticks from each vehicle's exit statistics (SIGTERM), whole life and
  from its 10 s periodic log on (start-up excluded), against the quiet baseline: one `vfc run`,
  disarmed, alone, for --seconds.
Every run spawns `python -m vfc` from this checkout (PYTHONPATH), so it measures the code installed here.
The machine may be shared with other jobs: compare figures as ratios within one run, and with the
reference step printed in the header (benchmarks/_timing.py).

Usage: python benchmarks/bench_cli.py [--part all|sim|montecarlo|run|swarm] [--repeat 2] [--seconds 20]
       [--mc-n 1000] [--mc-workers 1,2] [--mc-no-plots] [--count 20] [--config configs/consistent.toml]
"""

from __future__ import annotations

import argparse
import math
import os
import re
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from _timing import best_s, header  # benchmarks/ is on sys.path when run as a script
from bench_run import ROOT, STATS, cpu_s, run_env
from bench_run import run as run_vehicle

sys.path.insert(0, str(ROOT))
from vfc import config


def _vfc(args: list[str], timeout: float, one_core: bool = False) -> float:
    """Wall seconds of one `python -m vfc ARGS` from spawn to exit; a failure ends the benchmark.
    one_core: the process pinned to CPU 0 (sched_setaffinity) with NUMBA_NUM_THREADS=1."""
    env = run_env() | ({"NUMBA_NUM_THREADS": "1"} if one_core else {})
    pin = (lambda: os.sched_setaffinity(0, {0})) if one_core else None
    t0 = time.perf_counter()
    p = subprocess.run([sys.executable, "-m", "vfc", *args], cwd=ROOT, env=env, capture_output=True,
                       text=True, timeout=timeout, preexec_fn=pin)  # fmt: skip
    wall = time.perf_counter() - t0
    if p.returncode != 0:
        last = (p.stderr.strip().splitlines() or ["(no output)"])[-1]
        raise SystemExit(f"bench_cli: vfc {' '.join(args)} failed ({p.returncode}): {last}")
    return wall


def bench_sim(cfg_path: str, repeat: int, ref_us: float) -> None:
    with tempfile.TemporaryDirectory() as tmp:
        walls = {}
        for dur in (2.0, 22.0):
            argv = ["sim", "--config", cfg_path, "--out", str(Path(tmp) / f"s{dur:g}"), "--duration",
                    f"{dur:g}", "--no-plots"]  # fmt: skip
            walls[dur] = best_s(lambda argv=argv: _vfc(argv, 600), repeat)
    marginal = (walls[22.0] - walls[2.0]) / 20.0
    dt = config.load(cfg_path).sim.dt
    tick_us = marginal * dt * 1e6
    print(f"vfc sim --no-plots, whole command (spawn to exit), best of {repeat}: "
          f"2 s flight {walls[2.0]:.3f} s, 22 s flight {walls[22.0]:.3f} s")  # fmt: skip
    if marginal <= 0:
        print("  marginal cost not measurable (the 22 s run was not slower than the 2 s run: too noisy)")
        return
    print(f"  marginal: {marginal * 1e3:.2f} ms per simulated s = real-time factor {1 / marginal:.1f} "
          f"(target >= 100), {tick_us:.2f} us a {dt * 1e3:g} ms tick incl. its telemetry.csv row "
          f"= {tick_us / ref_us:.2f} ref")  # fmt: skip


def bench_montecarlo(
    cfg_path: str, sizes: list[int], workers: list[int], repeat: int, plots: bool, ref_us: float
) -> None:
    ticks = round(10.0 / config.load(cfg_path).sim.dt) + 1
    print(f"vfc montecarlo --duration 10 ({ticks} ticks a vehicle), whole command (spawn to exit, "
          f"{'plots included' if plots else '--no-plots'}), best of {repeat}:")  # fmt: skip
    with tempfile.TemporaryDirectory() as tmp:
        for n in sizes:
            for k, one in [(k, False) for k in workers] + [(1, True)]:
                chunk = -(-n // k)  # one chunk a worker process
                argv = ["montecarlo", "--config", cfg_path, "--n", str(n), "--duration", "10", "--out",
                        str(Path(tmp) / f"m{n}_{k}"), "--vary", "VEH_MASS=rel:uniform:-0.2,0.2",
                        "--workers", str(k), "--chunk", str(chunk)]  # fmt: skip
                argv += [] if plots else ["--no-plots"]
                wall = best_s(lambda argv=argv, one=one: _vfc(argv, 3600, one), repeat)
                us = wall / (n * ticks) * 1e6
                what = "one core (CPU 0 only, NUMBA_NUM_THREADS=1)" if one else "all cores"
                target = "; target >= 3,000,000 on both cores" if n == 1000 and not one else ""
                print(f"  N = {n:6d}, --workers {k} --chunk {chunk}, {what}: {wall:7.2f} s, "
                      f"{1e6 / us:12,.0f} vehicle-steps/s ({us:.3f} us a vehicle-step = {us / ref_us:.3f} "
                      f"ref{target})")  # fmt: skip


def bench_run(cfg_path: str, seconds: float, ref_us: float) -> None:
    rt = run_vehicle(cfg_path, "1", seconds, sample=True)
    fast = run_vehicle(cfg_path, "max", seconds, sample=False)
    print("vfc run --scenario (flying), default telemetry on GCS and API links, each drained by UDP:")
    print(f"  --speed 1: CPU {rt['cpu_share'] * 100:.2f} % of one core (user+system from /proc over "
          f"{rt['cpu_window_s']:.1f} s after start-up; target <= 3 %), {rt['late']} late ticks of "
          f"{rt['ticks']}, worst {rt['worst_ms']:.2f} ms")  # fmt: skip
    per_tick_us = 1e6 / fast["rtf"] * config.load(cfg_path).sim.dt
    print(f"  --speed max: real-time factor {fast['rtf']:.1f} (vfc run's exit statistics; target >= 100), "
          f"{per_tick_us:.1f} us a tick = {per_tick_us / ref_us:.2f} ref, {fast['datagrams']} datagrams "
          "received")  # fmt: skip


def _children(pid: int) -> list[int]:
    kids = []
    for d in Path("/proc").iterdir():
        if d.name.isdigit():
            try:
                stat = (d / "stat").read_text()
            except OSError:
                continue
            if int(stat.rsplit(")", 1)[1].split()[1]) == pid:
                kids.append(int(d.name))
    return kids


def bench_swarm(cfg_path: str, count: int, seconds: float) -> None:
    from ground.bus import GroundBus, wait_for
    from vfc.bus.session import BusConfig
    from vfc.bus.testing import free_tcp_port

    ep, ns = f"tcp/127.0.0.1:{free_tcp_port()}", f"benchcli{os.getpid()}"
    cmd = [sys.executable, "-m", "vfc", "swarm", "--config", cfg_path, "--count", str(count), "--speed", "1",
           "--zenoh-listen", ep, "--zenoh-namespace", ns, "--log", "info"]  # fmt: skip
    swarm = subprocess.Popen(cmd, cwd=ROOT, env=run_env(), stdin=subprocess.DEVNULL,
                             stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)  # fmt: skip
    try:
        g = GroundBus(BusConfig(mode="client", connect=(ep,), namespace=ns))
        wait_for(lambda: _opened(g), 30.0, "the swarm's router")
        with g:
            wait_for(lambda: len(g.alive(0.5)) == count, 120.0, f"{count} vehicles alive")
        kids = _children(swarm.pid)
        c0, w0 = sum(cpu_s(k) for k in kids), time.perf_counter()
        time.sleep(seconds)
        c1, w1 = sum(cpu_s(k) for k in kids), time.perf_counter()
    finally:
        swarm.send_signal(signal.SIGTERM)
        _, err = swarm.communicate(timeout=60)
    # Each vehicle logs its loop statistics (cumulative) every 10 s of wall time (--log info) and at
    # exit: the first `count` periodic lines are the vehicles' 10 s marks, so exit minus those sums is
    # the late ticks from each vehicle's 10th second on, start-up excluded.
    lines = err.splitlines()
    marks = [m for m in (STATS.search(x) for x in lines if "vfc: loop: sim" in x) if m][:count]
    ends = [m for m in (STATS.search(x) for x in lines if "vfc run: sim" in x) if m]
    late = [int(m.group(5)) for m in ends]
    ticks = sum(int(m.group(4)) for m in ends)
    steady_late = sum(late) - sum(int(m.group(5)) for m in marks)
    steady_ticks = ticks - sum(int(m.group(4)) for m in marks)
    share = (c1 - c0) / (w1 - w0)
    base = run_vehicle(cfg_path, "1", seconds, sample=True, flying=False)
    print(f"vfc swarm --count {count} --speed 1 (vehicles disarmed, Zenoh state at 100 Hz each):")
    each = share / max(len(kids), 1) * 100
    print(f"  CPU: {share * 100:.1f} % of one core for {len(kids)} vehicle processes over {w1 - w0:.1f} s "
          f"once all were heard on the bus = {each:.2f} % per vehicle (/proc)")  # fmt: skip
    print(f"  late ticks (each vehicle's exit statistics, whole life incl. start-up): {sum(late)} of {ticks} "
          f"in {len(late)} vehicles, per vehicle {late}")  # fmt: skip
    if len(marks) == count == len(ends):
        print(f"  late ticks from each vehicle's 10 s mark (its periodic log) to its exit: {steady_late} of "
              f"{steady_ticks} ({steady_late / max(steady_ticks, 1) * 100:.3f} %)")  # fmt: skip
    else:
        print(f"  (found exit statistics of {len(ends)} and 10 s marks of {len(marks)} of the {count} "
              "vehicles: the rest were killed after the 5 s grace or did not log at 10 s)")  # fmt: skip
    print(f"  quiet baseline, one `vfc run` disarmed alone for {seconds:g} s: {base['late']} late of "
          f"{base['ticks']} ({base['late'] / max(base['ticks'], 1) * 100:.3f} %, whole life), "
          f"CPU {base['cpu_share'] * 100:.2f} % of one core")  # fmt: skip
    if len(marks) == count == len(ends):
        # The baseline sees 20x fewer ticks: its rate is known only to within its counting error, so the
        # swarm's rate is set against the baseline's one-sided 95 % upper bound (Poisson).
        bound = poisson_upper(base["late"]) / max(base["ticks"], 1)
        rate = steady_late / max(steady_ticks, 1)
        verdict = "met" if rate <= bound else "NOT met"
        print(f"  no late ticks beyond the quiet baseline: swarm {rate * 100:.4f} % against the baseline's "
              f"95 % upper bound {bound * 100:.4f} %: {verdict}")  # fmt: skip


def poisson_upper(x: int, confidence: float = 0.95) -> float:
    """The one-sided upper confidence bound of a Poisson mean after x events (3.0 for none)."""
    def cdf(lam: float) -> float:
        term = total = math.exp(-lam)
        for i in range(1, x + 1):
            term *= lam / i
            total += term
        return total

    lo, hi = float(x), float(x) + 10.0 * math.sqrt(x + 1) + 10.0
    for _ in range(100):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if cdf(mid) > 1.0 - confidence else (lo, mid)
    return hi


def _opened(g) -> bool:
    from vfc.errors import ConfigError

    try:
        g.__enter__()
    except ConfigError:
        return False
    g.__exit__(None, None, None)
    return True


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--part", default="all", choices=("all", "sim", "montecarlo", "run", "swarm"),
                    help="which commands (default: all)")  # fmt: skip
    ap.add_argument(
        "--config", default=str(ROOT / "configs" / "consistent.toml"), help="config (default: %(default)s)"
    )
    ap.add_argument(
        "--repeat", type=int, default=2, help="runs of each timed command, best kept (default: 2)"
    )
    ap.add_argument(
        "--seconds", type=float, default=20.0, help="s of each vfc run / swarm window (default: 20)"
    )
    ap.add_argument("--mc-n", default="1000", help="comma-separated vehicle counts (default: 1000)")
    ap.add_argument("--mc-workers", default="1,2", help="comma-separated --workers values (default: 1,2)")
    ap.add_argument(
        "--mc-no-plots", action="store_true", help="time montecarlo with --no-plots (default: off)"
    )
    ap.add_argument("--count", type=int, default=20, help="swarm vehicles (default: 20)")
    args = ap.parse_args()
    ref = header(f"bench_cli: whole vfc commands timed from outside ({args.config})")
    parts = ("sim", "montecarlo", "run", "swarm") if args.part == "all" else (args.part,)
    if "sim" in parts:
        bench_sim(args.config, args.repeat, ref)
    if "montecarlo" in parts:
        sizes = [int(s) for s in re.split(r"[, ]+", args.mc_n.strip())]
        workers = [int(s) for s in re.split(r"[, ]+", args.mc_workers.strip())]
        bench_montecarlo(args.config, sizes, workers, args.repeat, not args.mc_no_plots, ref)
    if "run" in parts:
        bench_run(args.config, args.seconds, ref)
    if "swarm" in parts:
        bench_swarm(args.config, args.count, args.seconds)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
