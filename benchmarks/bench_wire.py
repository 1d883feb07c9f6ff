"""Benchmark of the telemetry path: framing a stream message with pymavlink vs vfc.mavlink.wire, and how
many datagrams one simulated second of default telemetry takes with one datagram per link per tick.

Run: python benchmarks/bench_wire.py [--config configs/consistent.toml] [--n 20000]
What is timed (time.perf_counter, best of 3, one process): for each default stream, building its message
from a vehicle in flight, framing it with pymavlink's `MAVLink_message.pack` and with `wire.Encoder.frame`
(the two give the same bytes: tests/test_wire.py). Then one simulated second of `vfc run`'s scheduler on
one link into a counting sink: frames written and datagrams flushed.
"""

from __future__ import annotations

import argparse
import platform
import sys
from pathlib import Path

from _timing import best_us  # benchmarks/_timing.py (this folder is on sys.path)

from vfc import config
from vfc.mavlink.autopilot import Autopilot
from vfc.mavlink.links import Channel
from vfc.mavlink.streams import DEFAULT_HZ
from vfc.mavlink.wire import encoder
from vfc.scenario import Scenario
from vfc.vehicle import Vehicle

ROOT = Path(__file__).resolve().parents[1]


class _Sink:
    """A link that counts what it is given: frames written, datagrams flushed."""

    def __init__(self) -> None:
        self.frames = 0
        self.datagrams = 0
        self._pending = False

    def write(self, buf: bytes) -> None:
        self.frames += 1
        self._pending = True

    def flush(self) -> None:
        if self._pending:
            self.datagrams += 1
            self._pending = False


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--config", default=str(ROOT / "configs" / "consistent.toml"))
    ap.add_argument("--n", type=int, default=20000)
    args = ap.parse_args()
    cfg = config.load(args.config)
    v = Vehicle(cfg, Scenario.from_config(cfg).initial)
    v.fly_scenario()
    v.run_ticks(1200)
    pilot = Autopilot(v, [])
    mav = Channel(0, _Sink(), pilot.d, 1).mav
    print(f"interpreter {sys.executable} (Python {platform.python_version()}); best of 3, {args.n} each")
    print(f"{'message':24s} {'Hz':>5s} {'build':>8s} {'pymavlink':>10s} {'wire':>8s}  ratio")
    per_s = {"build": 0.0, "pymavlink": 0.0, "wire": 0.0}
    for msgid, hz in DEFAULT_HZ.items():
        build = pilot.telemetry.builders[msgid]
        msg = build()
        enc = encoder(type(msg))
        b = best_us(build, args.n, 3)
        p = best_us(lambda m=msg: m.pack(mav), args.n, 3)
        w = best_us(lambda m=msg, e=enc: e.frame(m, 7, 1, 1), args.n, 3) if enc else p
        per_s["build"] += b * hz
        per_s["pymavlink"] += p * hz
        per_s["wire"] += w * hz
        print(f"{msg.get_type():24s} {hz:5.1f} {b:6.2f}us {p:8.2f}us {w:6.2f}us  {p / w:5.2f}x")
    print(
        f"one simulated second of default telemetry on one link: build {per_s['build']:.0f} us, "
        f"frame with pymavlink {per_s['pymavlink']:.0f} us, with wire {per_s['wire']:.0f} us "
        f"({per_s['pymavlink'] / per_s['wire']:.2f}x)"
    )
    sink = _Sink()
    ch = Channel(0, sink, pilot.d, 1)
    sched = pilot.scheduler
    sched.add_channel(ch, v.k)
    k0 = v.k
    ticks = round(1.0 / v.dt)
    for k in range(k0, k0 + ticks):
        sched.emit([ch], k)
        sink.flush()  # as Autopilot.emit: one datagram per link per tick
    print(
        f"one simulated second on one link: {sink.frames} frames in {sink.datagrams} datagrams "
        f"({sink.frames / sink.datagrams:.2f} frames a datagram)"
    )


if __name__ == "__main__":
    main()
