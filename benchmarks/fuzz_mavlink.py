"""Fuzz a running `vfc run --speed 1` over loopback (127.0.0.1 only) for a bounded time and report: inputs
tried, whether the vehicle survived (heartbeats still arriving, state finite, still on its offboard
setpoint), and the late ticks of its loop (from its own stats line) against a quiet run of the same length.

    python benchmarks/fuzz_mavlink.py --seconds 20 --rate 2000 --peers 20

Inputs, round robin from `--peers` sockets: junk bytes, mutated valid frames, and well-formed frames of
every accepted message type with random fields (vfc.mavlink.fuzz). Well-formed frames of a type that may
legitimately change the flight (commands, setpoints, parameter writes, missions, SET_MODE) are addressed
to system 2, so only the parser sees them; the in-process tests (tests/test_fuzz.py) run those handlers.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import math
import os
import random
import re
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from vfc.mavlink import fuzz, pymav  # noqa: E402
from vfc.mavlink.testing import free_udp_port  # noqa: E402

TARGET = (1.0, 0.5, -2.5)


def _start(port: int) -> subprocess.Popen:
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    return subprocess.Popen(
        [sys.executable, "-m", "vfc", "run", "--config", str(ROOT / "configs" / "consistent.toml"),
         "--speed", "1", "--gcs", f"udpout:127.0.0.1:{port}", "--api", "none", "--log", "warning"],
        cwd=ROOT, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
    )  # fmt: skip


class Client:
    def __init__(self, port: int) -> None:
        self.c = pymav.mavutil().mavlink_connection(f"udpin:127.0.0.1:{port}", source_system=255)
        self.last_hb = 0.0
        self.heartbeats = 0
        self.pos: tuple[float, float, float] | None = None
        self.mode = 0
        self.vehicle_port = 0

    def pump(self, until: float, want=None):
        while time.monotonic() < until:
            m = self.c.recv_match(blocking=True, timeout=0.05)
            if m is None:
                continue
            t = m.get_type()
            if t == "HEARTBEAT" and m.get_srcSystem() == 1:
                self.last_hb, self.mode = time.monotonic(), m.custom_mode
                self.heartbeats += 1
            elif t == "LOCAL_POSITION_NED":
                self.pos = (m.x, m.y, m.z)
            if want is not None and want(m):
                return m
        return None

    def setpoint(self) -> None:
        self.c.mav.set_position_target_local_ned_send(0, 1, 1, 1, 0x0DF8, *TARGET, 0, 0, 0, 0, 0, 0, 0, 0)

    def command(self, cmd: int, *p: float) -> int:
        self.c.mav.command_long_send(1, 1, cmd, 0, *p, *([0.0] * (7 - len(p))))
        m = self.pump(time.monotonic() + 5, lambda m: m.get_type() == "COMMAND_ACK" and m.command == cmd)
        return -1 if m is None else m.result


def _fly(cl: Client) -> None:
    cl.pump(time.monotonic() + 10, lambda m: m.get_type() == "HEARTBEAT")
    assert cl.command(400, 1) == 0 and cl.command(22) == 0, "arm/take-off refused"
    end = time.monotonic() + 4
    while time.monotonic() < end:
        cl.setpoint()
        cl.pump(time.monotonic() + 0.05)
    assert cl.command(176, 1, 6, 0) == 0, "OFFBOARD refused"
    end = time.monotonic() + 4
    while time.monotonic() < end:
        cl.setpoint()
        cl.pump(time.monotonic() + 0.05)


def _late(stderr: str) -> tuple[int, int]:
    m = re.search(r"(\d+) ticks, (\d+) late", stderr)
    return (int(m.group(1)), int(m.group(2))) if m else (0, -1)


def run(seconds: float, rate: float, peers: int, seed: int) -> dict:
    d = pymav.dialect()
    rng = random.Random(seed)
    port = free_udp_port()
    cl = Client(port)
    proc = _start(port)
    socks = []
    try:
        _fly(cl)
        to = next(iter(cl.c.clients))  # the vehicle's link socket (udpin learned it from its packets)
        socks = [socket.socket(socket.AF_INET, socket.SOCK_DGRAM) for _ in range(peers)]
        for s in socks:
            s.bind(("127.0.0.1", 0))
            s.setblocking(False)
        tried = {"junk": 0, "mutated": 0, "well_formed": 0}
        t0 = time.monotonic()
        next_sp = t0
        sent = 0
        hb_before = cl.heartbeats
        worst_gap = 0.0
        while (now := time.monotonic()) - t0 < seconds:
            due = int((now - t0) * rate) - sent
            for _ in range(min(due, 500)):
                mtype = rng.choice(fuzz.ACCEPTED_TYPES)
                target = (2, 1) if mtype in fuzz.STATE_CHANGING else (1, 1)
                frame = fuzz.pack(d, fuzz.random_message(d, rng, mtype, target), sysid=rng.randint(2, 250))
                kind = rng.choice(("junk", "mutated", "well_formed"))
                if kind == "junk":
                    data = fuzz.junk(rng)
                else:
                    data = fuzz.mutate(rng, frame) if kind == "mutated" else frame
                with contextlib.suppress(OSError):  # a full socket buffer: that input is lost
                    socks[sent % peers].sendto(data, to)
                tried[kind] += 1
                sent += 1
            if now >= next_sp:
                cl.setpoint()
                next_sp += 0.05
            cl.pump(now + 0.002)
            if cl.last_hb:
                worst_gap = max(worst_gap, time.monotonic() - cl.last_hb)
        wall = time.monotonic() - t0
        hb_during = cl.heartbeats - hb_before
        end = time.monotonic() + 1.5  # read the final state, still streaming setpoints (else: Hold)
        while time.monotonic() < end:
            cl.setpoint()
            cl.pump(time.monotonic() + 0.05)
        pos = cl.pos
        on_sp = pos is not None and all(math.isfinite(v) for v in pos) and math.dist(pos, TARGET) < 0.1
        alive = proc.poll() is None and time.monotonic() - cl.last_hb < 2.0
        offboard = cl.mode == 6 << 16
    finally:
        for s in socks:
            s.close()
        if proc.poll() is None:
            proc.send_signal(signal.SIGTERM)
        _, err = proc.communicate(timeout=10)
        cl.c.close()
    ticks, late = _late(err)
    return {
        "seconds": round(wall, 2),
        "inputs_tried": sum(tried.values()),
        "by_kind": tried,
        "offered_rate_per_s": round(sum(tried.values()) / wall),
        "peers": peers,
        "heartbeats_during": hb_during,
        "worst_heartbeat_gap_s": round(worst_gap, 2),
        "survived": bool(alive and on_sp and offboard),
        "still_offboard": offboard,
        "position_ned": pos,
        "late_ticks": late,
        "ticks": ticks,
        "handler_errors": err.count("failed"),
    }


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seconds", type=float, default=20.0)
    ap.add_argument("--rate", type=float, default=2000.0, help="inputs per second offered")
    ap.add_argument("--peers", type=int, default=20, help="sending sockets (distinct source ports)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--quiet-baseline", action="store_true", help="also run once with rate 0 (late ticks)")
    a = ap.parse_args()
    out = {"fuzz": run(a.seconds, a.rate, a.peers, a.seed)}
    if a.quiet_baseline:
        out["quiet"] = run(a.seconds, 0.0, 1, a.seed)
    print(json.dumps(out, indent=2))
    return 0 if out["fuzz"]["survived"] else 1


if __name__ == "__main__":
    raise SystemExit(main())
