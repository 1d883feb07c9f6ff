"""Flight procedures shared by the `ground` subcommands and the demo: the progress line, connecting,
taking off, holding and flying a trajectory in OFFBOARD, and recording a flight. No argument parsing
here (that is ground/commands.py and ground/demo.py); world ENU, SI, as the client.
"""

from __future__ import annotations

import math
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from ground import trajectories as tj
from ground.client import Setpoint, Vehicle
from ground.errors import GroundError
from vfc import strictjson

# Streams raised for a recording: LOCAL_POSITION_NED, ATTITUDE, ACTUATOR_OUTPUT_STATUS and the vehicle's
# own POSITION_TARGET_LOCAL_NED (what its position loop follows, preferred to what we sent).
RECORD_STREAMS = (32, 30, 375, 85, 83)


class Progress:
    """One status line, rewritten in place on a terminal, printed now and then otherwise."""

    def __init__(self, stream: Any = None, every_s: float = 2.0) -> None:
        self.out = stream or sys.stderr
        self.tty = hasattr(self.out, "isatty") and self.out.isatty()
        self.every_s = every_s if not self.tty else 0.1
        self._last = -math.inf
        self._width = 0

    def update(self, text: str, force: bool = False) -> None:
        now = time.monotonic()
        if not force and now - self._last < self.every_s:
            return
        self._last = now
        if self.tty:
            self.out.write("\r" + text.ljust(self._width))
            self._width = len(text)
        else:
            self.out.write(text + "\n")
        self.out.flush()

    def line(self, text: str) -> None:
        """A line that stays (ends any status line first)."""
        if self.tty and self._width:
            self.out.write("\r" + " " * self._width + "\r")
            self._width = 0
        self.out.write(text + "\n")
        self.out.flush()


def status(v: Vehicle, head: str) -> str:
    """A status line: head, vehicle time, mode, position and (OFFBOARD) the setpoint error."""
    p = v.pose()
    pos = "" if p is None else "pos ({:.2f}, {:.2f}, {:.2f}) m".format(*p.pos_enu_m)
    sp = v.last_setpoint
    err = ""
    if p is not None and sp is not None and v.mode == "OFFBOARD":
        err = f"  error {math.dist(p.pos_enu_m, sp.pos_enu_m):.3f} m"
    return f"{head}  t {v.vtime_s or 0:.2f} s  {v.mode}  {pos}{err}"


def connect(url: str, timeout_s: float, progress: Progress | None = None) -> Vehicle:
    v = Vehicle(url, on_text=(lambda t: progress.line(f"vehicle: {t}")) if progress else None)
    v.connect(timeout_s)
    v.wait_ready(timeout_s)
    return v


def airborne(v: Vehicle, alt_m: float | None, progress: Progress) -> tuple[tuple[float, float, float], float]:
    """Take off when on the ground; returns the hold point (ENU) and yaw to start a flight from: the
    take-off goal (home x, y at the take-off height), or where the vehicle is when already flying."""
    p = v.require_pose()
    if v.in_air():
        return p.pos_enu_m, p.yaw_rad
    x, y, _ = p.pos_enu_m
    progress.line(f"ground: taking off from ({x:.2f}, {y:.2f})")
    v.takeoff(alt_m)
    return (x, y, v.takeoff_alt_m), p.yaw_rad


def hold_offboard(v: Vehicle, origin: tuple[float, float, float], yaw: float, rate_hz: float) -> None:
    """Stream a position setpoint at origin and enter OFFBOARD."""
    v.start_offboard(Setpoint(origin, None, None, yaw), rate_hz)


ARRIVED_M = 0.02  # a trajectory is flown when the vehicle is this close to its last point
ARRIVED_MPS = 0.05  # and this slow
ARRIVE_WAIT_S = 5.0  # vehicle seconds after the end (and settle_s) it may take, at the most


def fly(
    v: Vehicle, traj: tj.Trajectory, rate_hz: float, progress: Progress, settle_s: float = 1.0,
    at: Callable[[float], None] | None = None, started: Callable[[float, float], None] | None = None,
) -> tuple[float, float]:  # fmt: skip
    """Fly traj in OFFBOARD from now; returns (t0, t1) in vehicle time: the start (as the vehicle dates
    it, SYSTEM_TIME) and the end of the trajectory. It returns settle_s after the end once the vehicle
    is at the trajectory's last point (within ARRIVED_M, slower than ARRIVED_MPS), or ARRIVE_WAIT_S
    later at the most (what follows, a landing or Hold, then starts there). `at(t)` is called every
    poll with t from t0; `started(sent, t0)` once, with our newest vehicle time when the first
    setpoint went out."""
    v.check_offboard()
    sent = v.vtime_s or 0.0
    v.stream(lambda _t: traj.sample(0.0), rate_hz)  # the first setpoint goes out now
    t0 = v.vehicle_time_now()
    if started is not None:
        started(sent, t0)
    v.stream(lambda vt: traj.sample(vt - t0), rate_hz)
    t1 = t0 + traj.duration_s
    end = t1 + settle_s
    last = traj.sample(traj.duration_s).pos_enu_m

    def step() -> bool:
        v.check_offboard()
        now = v.vtime_s or 0.0
        t = (v.vtime_s or t0) - t0
        if at is not None:
            at(t)
        progress.update(status(v, f"{traj.name} {min(t, traj.duration_s):5.1f}/{traj.duration_s:.1f} s"))
        if now < end:
            return False
        p = v.pose()
        there = (
            p is not None
            and math.dist(p.pos_enu_m, last) < ARRIVED_M
            and math.hypot(*p.vel_enu_mps) < ARRIVED_MPS
        )
        return there or now >= end + ARRIVE_WAIT_S

    v.wait(step, end - t0 + ARRIVE_WAIT_S + 5.0, f"flying {traj.name}")
    return t0, t1


class Recording:
    """A tlog of everything while open, raised telemetry rates, and on close telemetry.csv + flight.json."""

    def __init__(self, v: Vehicle, out: Path, rate_hz: float | dict[int, float]) -> None:
        from ground.recorder import TlogWriter

        self.v = v
        self.out = out
        out.mkdir(parents=True, exist_ok=True)
        self.tlog = TlogWriter(out / "flight.tlog")
        self.tlog.attach(v)
        self.meta: dict[str, Any] = {}
        rates = rate_hz if isinstance(rate_hz, dict) else dict.fromkeys(RECORD_STREAMS, rate_hz)
        for msg_id, hz in rates.items():
            v.set_message_interval(msg_id, hz)
        try:
            self.meta["tau_h"] = v.get_param("SCN_TAU_H")
            self.meta["tau_b"] = v.get_param("SCN_TAU_B")
            self.meta["w_max_rads"] = _rotor_speed_cap(v, self.meta["tau_h"])
        except GroundError:
            pass  # not a vfc vehicle: no torque bounds in the report
        self.gaps: dict[str, Any] = {}

    def close(self) -> int:
        """Write telemetry.csv and flight.json; returns the rows. self.gaps: the telemetry's holes."""
        from ground.analysis import gap_summary
        from ground.recorder import tlog_rows, write_csv

        self.v.on_message = None
        self.tlog.close()
        rows, _ = tlog_rows(self.out / "flight.tlog")
        write_csv(rows, self.out / "telemetry.csv")
        self.gaps = gap_summary([r["t"] for r in rows])
        (self.out / "flight.json").write_text(strictjson.dumps(self.meta))
        return len(rows)

    def said(self) -> str:
        """What close() found, in words: its rows' gaps."""
        g = self.gaps
        if not g.get("count"):
            return "no gap"
        longest = max(b - a for a, b in g["spans_s"])
        return f"{g['count']} gap(s) in the telemetry, {g['total_s']:.3f} s in all (longest {longest:.3f} s)"


def _rotor_speed_cap(v: Vehicle, tau_h: float) -> float:
    """The allocation's rotor speed limit of a vfc vehicle, from its parameters (vfc's law)."""
    from vfc.control.allocation import rotor_speed_cap

    return rotor_speed_cap(v.get_param("VEH_KM"), v.get_param("VEH_CV"), tau_h, v.get_param("CTL_W_MARGIN"))


def summary(res: dict) -> str:
    """Two lines of what a report found."""
    parts = []
    t3 = res.get("table3")
    if t3:
        st = ", ".join(
            f"{a} {t3[a]['settling_time_s']:.3f} s" if t3[a]["settling_time_s"] is not None else f"{a} never"
            for a in ("x", "y", "z", "yaw")
        )
        parts.append(f"settling {st}; {t3['verdict']}")
    tr = res.get("tracking", {})
    if tr.get("samples"):
        parts.append(f"tracking RMSE {tr['rmse_3d_m'] * 100:.2f} cm (max {tr['max_error_m'] * 100:.2f} cm)")
    return "ground report: " + "; ".join(parts) if parts else "ground report: no metrics"
