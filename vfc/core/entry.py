"""The compiled core's entry points: the controller tick of either kind, and the flight loop that
`vfc sim` (one vehicle, serial) and the batch (N vehicles, numba prange) run; `warm` compiles or loads
them once per process.

A flight loop call flies ticks [k0, k1) of each vehicle, tick by tick as vfc.sim.simulate defines the
scenario: the pulse switches the held plant constants, the controller runs on the state at t, a
non-finite command is replaced by the vehicle's last good one, the plant steps (not after the last
row), and the row (layout ROW_*) is written at out[i, k - r0] (each vehicle's rows contiguous), scored
for Table 3 into ms[i] (vfc.core.scoring: the batch keeps no rows), or both.
"""

from __future__ import annotations

import math

import numpy as np

from vfc.control.cascade import nftsm_attitude_tick, nftsm_tick, rates_tick
from vfc.control.pid import pid_attitude_tick, pid_tick
from vfc.core.layout import (
    C_EULER_D,
    C_SIZE,
    C_TAU,
    G_KIND,
    G_SIZE,
    GOAL_SIZE,
    K_SIZE,
    K_TAU_B,
    K_TAU_H,
    KIND_PID,
    M_SIZE,
    ROW_EULER,
    ROW_EULER_D,
    ROW_GOAL,
    ROW_POS,
    ROW_SIZE,
    ROW_T,
    ROW_TAU,
    ROW_TAU_CMD,
    ROW_W,
    ROW_YAW_D,
    S_BAD,
    S_LOST_AT,
    S_ON_GROUND,
    S_SIZE,
    S_T,
    SP_ACC,
    SP_POS,
    SP_SIZE,
    SP_VEL,
    SP_YAW,
    STEP_LOST,
    STEP_ON_GROUND,
)
from vfc.core.scoring import score_row
from vfc.jit import jit, prange
from vfc.jit import warm as _warm
from vfc.plant.dynamics import plant_step
from vfc.plant.state import ROLL, STATE_SIZE, W1, X

NAV_DIVIDER = 4  # (vfc.control.reference.NAV_DIVIDER: the navigator's setpoint every 4th tick)


@jit
def control_tick(x, sp, c, g, dt: float) -> None:
    """The controller the gains vector names (G_KIND): the NFTSM cascade or the PID baseline."""
    if g[G_KIND] == KIND_PID:
        pid_tick(x, sp, c, g, dt)
    else:
        nftsm_tick(x, sp, c, g, dt)


LIVE_BAD_COMMAND = 8  # live_tick's bit beside plant_step's: the command was not finite (last good flown)
LIVE_POSITION, LIVE_ATTITUDE, LIVE_RATES = 0, 1, 2  # what live_tick's controller follows


@jit
def live_tick(x, nav, spf, j, what, asp, c, g, dt, lg, failed, tau, ta, kk, step) -> int:
    """One base tick of a flying live vehicle in one call: the controller of g's kind toward the
    navigator's setpoint nav (followed j ticks along its feed-forward, into the scratch spf), or toward
    the attitude or rates of asp (what: LIVE_*); a non-finite command replaced by the last good one lg
    (NaN never reaches the plant); failed motors (failed[i] != 0) at the lower torque bound; then,
    when step, the plant's RK4 step. Returns plant_step's bits | LIVE_BAD_COMMAND."""
    if what == LIVE_ATTITUDE:
        attitude_tick(x, asp, c, g, dt)
    elif what == LIVE_RATES:
        rates_tick(x, asp, c, g, dt)
    elif j != 0:
        _follow(nav, spf, j * dt)
        control_tick(x, spf, c, g, dt)
    else:
        control_tick(x, nav, c, g, dt)
    t1, t2, t3, t4 = c[C_TAU], c[C_TAU + 1], c[C_TAU + 2], c[C_TAU + 3]
    bad = 0
    if math.isfinite(t1) and math.isfinite(t2) and math.isfinite(t3) and math.isfinite(t4):
        lg[0], lg[1], lg[2], lg[3] = t1, t2, t3, t4
    else:
        bad = LIVE_BAD_COMMAND
    lo = kk[K_TAU_B]
    for i in range(4):
        tau[i] = lo if failed[i] != 0.0 else lg[i]
    if not step:
        return bad
    return plant_step(x, tau, ta, kk, dt) | bad


@jit
def attitude_tick(x, sp, c, g, dt: float) -> None:
    """The attitude tick of the controller g names (G_KIND): toward SP_ROLL, SP_PITCH, SP_YAW, SP_THRUST."""
    if g[G_KIND] == KIND_PID:
        pid_attitude_tick(x, sp, c, g, dt)
    else:
        nftsm_attitude_tick(x, sp, c, g, dt)


@jit
def _follow(nav, out, tau_s: float) -> None:
    """The navigator's setpoint nav moved tau_s along its own velocity and acceleration."""
    h = 0.5 * tau_s
    for a in range(3):
        p, v, acc = nav[SP_POS + a], nav[SP_VEL + a], nav[SP_ACC + a]
        out[SP_POS + a] = p + (v + h * acc) * tau_s
        out[SP_VEL + a] = v + acc * tau_s
        out[SP_ACC + a] = acc
    out[SP_YAW] = nav[SP_YAW]


FLY_ROWS, FLY_SCORE = 1, 2  # what a flight loop keeps of each tick: its telemetry row, its Table 3 score


@jit
def fly_vehicle(
    i, k0, k1, r0, steps, dt, what, xs, cs, gs, calm, pulse, t_on, t_off, sps, goal, last, tas, st, ms, out
):
    """Ticks [k0, k1) of vehicle i (see the module docstring); sps[i, 0] is its navigator setpoint,
    sps[i, 1] the scratch the per-tick follow writes; `what` (FLY_* bits): write each tick's row to
    out[i, k - r0], score it into ms[i] (vfc.core.scoring), or both."""
    x, c, g, ta, lg, s, m = xs[i], cs[i], gs[i], tas[i], last[i], st[i], ms[i]
    nav, spf = sps[i, 0], sps[i, 1]
    kc, kp, on, off = calm[i], pulse[i], t_on[i], t_off[i]
    rows, score = (what & FLY_ROWS) != 0, (what & FLY_SCORE) != 0
    moving = False
    for a in range(3):
        if nav[SP_VEL + a] != 0.0 or nav[SP_ACC + a] != 0.0:
            moving = True
    for k in range(k0, k1):
        t = k * dt
        kk = kp if on <= t < off else kc
        j = k % NAV_DIVIDER
        sp = nav
        if moving and j != 0:
            _follow(nav, spf, j * dt)
            sp = spf
        # (the row's values from the state at t, before the step)
        px, py, pz, roll, pitch, yaw = x[X], x[X + 1], x[X + 2], x[ROLL], x[ROLL + 1], x[ROLL + 2]
        w1, w2, w3, w4 = x[W1], x[W1 + 1], x[W1 + 2], x[W1 + 3]
        control_tick(x, sp, c, g, dt)
        t1, t2, t3, t4 = c[C_TAU], c[C_TAU + 1], c[C_TAU + 2], c[C_TAU + 3]
        if math.isfinite(t1) and math.isfinite(t2) and math.isfinite(t3) and math.isfinite(t4):
            lg[0], lg[1], lg[2], lg[3] = t1, t2, t3, t4
        else:  # NaN never reaches the plant
            t1, t2, t3, t4 = lg[0], lg[1], lg[2], lg[3]
            s[S_BAD] += 1.0
        if k < steps:
            if s[S_LOST_AT] != s[S_LOST_AT]:  # (a lost plant stays frozen, its applied torques too)
                r = plant_step(x, lg, ta, kk, dt)  # (lg: the torques just commanded, or held)
                if r & STEP_LOST:
                    s[S_LOST_AT] = s[S_T]
                else:
                    s[S_T] += dt
                    s[S_ON_GROUND] = 1.0 if r & STEP_ON_GROUND else 0.0
            a1, a2, a3, a4 = ta[0], ta[1], ta[2], ta[3]
        else:  # (the last row: what the plant would apply)
            lo, hi = kk[K_TAU_B], kk[K_TAU_H]
            a1, a2 = min(max(t1, lo), hi), min(max(t2, lo), hi)
            a3, a4 = min(max(t3, lo), hi), min(max(t4, lo), hi)
        if score:
            score_row(m, t, px, py, pz, yaw, roll, pitch, t1, t2, t3, t4, a1, a2, a3, a4)
        if rows:
            row = out[i, k - r0]
            row[ROW_T] = t
            row[ROW_POS], row[ROW_POS + 1], row[ROW_POS + 2] = px, py, pz
            row[ROW_EULER], row[ROW_EULER + 1], row[ROW_EULER + 2] = roll, pitch, yaw
            for a in range(3):
                row[ROW_GOAL + a] = goal[i, a]
                row[ROW_EULER_D + a] = c[C_EULER_D + a]
            row[ROW_YAW_D] = goal[i, 3]
            row[ROW_W], row[ROW_W + 1], row[ROW_W + 2], row[ROW_W + 3] = w1, w2, w3, w4
            for a, v in enumerate((t1, t2, t3, t4)):
                row[ROW_TAU_CMD + a] = v
            for a, v in enumerate((a1, a2, a3, a4)):
                row[ROW_TAU + a] = v


@jit
def fly(
    k0, k1, r0, steps, dt, what, xs, cs, gs, calm, pulse, t_on, t_off, sps, goal, last, tas, st, ms, out
) -> None:
    """Every vehicle of the arrays, one after the other (vfc sim: one vehicle)."""
    for i in range(xs.shape[0]):
        fly_vehicle(
            i, k0, k1, r0, steps, dt, what, xs, cs, gs, calm, pulse, t_on, t_off, sps, goal, last, tas, st,
            ms, out,
        )  # fmt: skip


@jit(parallel=True)
def fly_parallel(
    k0, k1, r0, steps, dt, what, xs, cs, gs, calm, pulse, t_on, t_off, sps, goal, last, tas, st, ms, out
) -> None:
    """Every vehicle of the arrays, spread over numba's threads (prange): the batch."""
    for i in prange(xs.shape[0]):
        fly_vehicle(
            i, k0, k1, r0, steps, dt, what, xs, cs, gs, calm, pulse, t_on, t_off, sps, goal, last, tas, st,
            ms, out,
        )  # fmt: skip


def flight_arrays(n: int, rows: int) -> dict[str, np.ndarray]:
    """Zeroed arrays of a flight of n vehicles with an out buffer of `rows` rows (names: fly's args)."""
    return {
        "xs": np.zeros((n, STATE_SIZE)),
        "cs": np.zeros((n, C_SIZE)),
        "gs": np.zeros((n, G_SIZE)),
        "calm": np.zeros((n, K_SIZE)),
        "pulse": np.zeros((n, K_SIZE)),
        "t_on": np.zeros(n),
        "t_off": np.zeros(n),
        "sps": np.zeros((n, 2, SP_SIZE)),
        "goal": np.zeros((n, GOAL_SIZE)),
        "last": np.zeros((n, 4)),
        "tas": np.zeros((n, 4)),
        "st": np.zeros((n, S_SIZE)),
        "ms": np.zeros((n, M_SIZE)),  # Table 3 scoring (vfc.batch.metrics.start sets it up)
        "out": np.zeros((n, rows, ROW_SIZE)),  # vehicles x rows x columns
    }


def _refresh() -> None:
    """vfc.jit.refresh_cache over every module holding compiled laws, keyed on layout.py and jit.py."""
    import sys

    from vfc import jit as jit_module
    from vfc.core import layout

    names = ("nftsm", "position", "attitude", "allocation", "rotor", "filters", "rate", "cascade", "pid")
    modules = [sys.modules[f"vfc.control.{n}"] for n in names]
    modules += [sys.modules["vfc.plant.dynamics"], sys.modules["vfc.core.scoring"], sys.modules[__name__]]
    jit_module.refresh_cache(modules, [layout.__file__, jit_module.__file__])


ARGS = ("xs", "cs", "gs", "calm", "pulse", "t_on", "t_off", "sps", "goal", "last", "tas", "st", "ms", "out")


_WARMED: set[bool] = set()  # the `batch` values warm was done for in this process


def warm(batch: bool = False) -> float:
    """Compile (or load from numba's cache) the core's entry points once per process: the controller
    tick, the plant step, the serial flight loop, and with batch=True the parallel one too. A cache
    compiled with another vfc/core/layout.py is forgotten first (vfc.jit.refresh_cache). Called again,
    it returns at once (every controller and plant made calls it)."""
    if batch in _WARMED or True in _WARMED:
        return 0.0
    if not getattr(fly, "signatures", True):  # (compiled, and nothing loaded yet in this process)
        _refresh()
    a = flight_arrays(1, 1)
    x, c, g, sp = a["xs"][0], a["cs"][0], a["gs"][0], a["sps"][0, 0]
    loop = (0, 0, 0, 0, 0.001, FLY_ROWS, *(a[k] for k in ARGS))
    four = tuple(a[n][0] for n in ("last", "tas", "last", "tas"))  # lg, failed, tau, ta: (4,) arrays
    calls = [
        (control_tick, (x, sp, c, g, 0.001)),
        (nftsm_tick, (x, sp, c, g, 0.001)),  # each kind's ticks, called alone by the controllers
        (pid_tick, (x, sp, c, g, 0.001)),
        (nftsm_attitude_tick, (x, sp, c, g, 0.001)),
        (pid_attitude_tick, (x, sp, c, g, 0.001)),
        (rates_tick, (x, sp, c, g, 0.001)),
        # the live vehicle's: (x, nav, spf, j, what, asp, c, g, dt, lg, failed, tau, ta, kk, step)
        (live_tick, (x, sp, sp, 0, 0, sp, c, g, 0.001, *four, a["calm"][0], True)),
        (plant_step, (x, a["last"][0], a["tas"][0], a["calm"][0], 0.001)),
        (fly, loop),
    ]
    if batch:
        calls.append((fly_parallel, loop))
    took = _warm(calls)
    _WARMED.add(batch)
    return took
