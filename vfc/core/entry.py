"""The compiled core's entry points: the controller tick of either kind, and the flight loop that
`vfc sim` (one vehicle, serial) and the batch (N vehicles, numba prange) run; `warm` compiles or loads
them once per process.

A flight loop call flies ticks [k0, k1) of each vehicle, tick by tick as vfc.sim.simulate defines the
scenario: the pulse switches the held plant constants, the controller runs on the state at t, a
non-finite command is replaced by the vehicle's last good one, the plant steps (not after the last
row), and the row (layout ROW_*) is written at out[i, k - r0] (each vehicle's rows contiguous).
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


@jit
def fly_vehicle(
    i, k0, k1, r0, steps, dt, xs, cs, gs, calm, pulse, t_on, t_off, sps, goal, last, tas, st, out
):
    """Ticks [k0, k1) of vehicle i (see the module docstring); sps[i, 0] is its navigator setpoint,
    sps[i, 1] the scratch the per-tick follow writes."""
    x, c, g, ta, lg, s = xs[i], cs[i], gs[i], tas[i], last[i], st[i]
    nav, spf = sps[i, 0], sps[i, 1]
    moving = False
    for a in range(3):
        if nav[SP_VEL + a] != 0.0 or nav[SP_ACC + a] != 0.0:
            moving = True
    for k in range(k0, k1):
        t = k * dt
        kk = pulse[i] if t_on[i] <= t < t_off[i] else calm[i]
        j = k % NAV_DIVIDER
        sp = nav
        if moving and j != 0:
            _follow(nav, spf, j * dt)
            sp = spf
        control_tick(x, sp, c, g, dt)
        t1, t2, t3, t4 = c[C_TAU], c[C_TAU + 1], c[C_TAU + 2], c[C_TAU + 3]
        if math.isfinite(t1) and math.isfinite(t2) and math.isfinite(t3) and math.isfinite(t4):
            lg[0], lg[1], lg[2], lg[3] = t1, t2, t3, t4
        else:  # NaN never reaches the plant
            t1, t2, t3, t4 = lg[0], lg[1], lg[2], lg[3]
            s[S_BAD] += 1.0
        row = out[i, k - r0]
        row[ROW_T] = t
        for a in range(3):
            row[ROW_POS + a] = x[X + a]
            row[ROW_EULER + a] = x[ROLL + a]
            row[ROW_GOAL + a] = goal[i, a]
            row[ROW_EULER_D + a] = c[C_EULER_D + a]
        row[ROW_YAW_D] = goal[i, 3]
        for a in range(4):
            row[ROW_W + a] = x[W1 + a]
        row[ROW_TAU_CMD], row[ROW_TAU_CMD + 1], row[ROW_TAU_CMD + 2], row[ROW_TAU_CMD + 3] = t1, t2, t3, t4
        if k < steps:
            if s[S_LOST_AT] != s[S_LOST_AT]:  # (a lost plant stays frozen, its applied torques too)
                r = plant_step(x, lg, ta, kk, dt)  # (lg: the torques just commanded, or held)
                if r & STEP_LOST:
                    s[S_LOST_AT] = s[S_T]
                else:
                    s[S_T] += dt
                    s[S_ON_GROUND] = 1.0 if r & STEP_ON_GROUND else 0.0
            for a in range(4):
                row[ROW_TAU + a] = ta[a]
        else:
            lo, hi = kk[K_TAU_B], kk[K_TAU_H]
            row[ROW_TAU] = min(max(t1, lo), hi)
            row[ROW_TAU + 1] = min(max(t2, lo), hi)
            row[ROW_TAU + 2] = min(max(t3, lo), hi)
            row[ROW_TAU + 3] = min(max(t4, lo), hi)


@jit
def fly(k0, k1, r0, steps, dt, xs, cs, gs, calm, pulse, t_on, t_off, sps, goal, last, tas, st, out) -> None:
    """Every vehicle of the arrays, one after the other (vfc sim: one vehicle)."""
    for i in range(xs.shape[0]):
        fly_vehicle(
            i, k0, k1, r0, steps, dt, xs, cs, gs, calm, pulse, t_on, t_off, sps, goal, last, tas, st, out
        )


@jit(parallel=True)
def fly_parallel(
    k0, k1, r0, steps, dt, xs, cs, gs, calm, pulse, t_on, t_off, sps, goal, last, tas, st, out
) -> None:
    """Every vehicle of the arrays, spread over numba's threads (prange): the batch."""
    for i in prange(xs.shape[0]):
        fly_vehicle(
            i, k0, k1, r0, steps, dt, xs, cs, gs, calm, pulse, t_on, t_off, sps, goal, last, tas, st, out
        )


@jit(parallel=True)
def gather_rows(out, rows: int, cols, dst) -> None:
    """dst[r, j, i] = out[i, r, cols[j]] for the first `rows` rows: the columns the batch's metrics
    read, tick by tick across the vehicles (numba's threads split the vehicles)."""
    for i in prange(out.shape[0]):
        for r in range(rows):
            for j in range(cols.shape[0]):
                dst[r, j, i] = out[i, r, cols[j]]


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
        "out": np.zeros((n, rows, ROW_SIZE)),  # vehicles x rows x columns
    }


def _refresh() -> None:
    """vfc.jit.refresh_cache over every module holding compiled laws, keyed on layout.py and jit.py."""
    import sys

    from vfc import jit as jit_module
    from vfc.core import layout

    names = ("nftsm", "position", "attitude", "allocation", "rotor", "filters", "rate", "cascade", "pid")
    modules = [sys.modules[f"vfc.control.{n}"] for n in names]
    modules += [sys.modules["vfc.plant.dynamics"], sys.modules[__name__]]
    jit_module.refresh_cache(modules, [layout.__file__, jit_module.__file__])


ARGS = ("xs", "cs", "gs", "calm", "pulse", "t_on", "t_off", "sps", "goal", "last", "tas", "st", "out")


def warm(batch: bool = False) -> float:
    """Compile (or load from numba's cache) the core's entry points once per process: the controller
    tick, the plant step, the serial flight loop, and with batch=True the parallel one too. A cache
    compiled with another vfc/core/layout.py is forgotten first (vfc.jit.refresh_cache)."""
    if not getattr(fly, "signatures", True):  # (compiled, and nothing loaded yet in this process)
        _refresh()
    a = flight_arrays(1, 1)
    x, c, g, sp = a["xs"][0], a["cs"][0], a["gs"][0], a["sps"][0, 0]
    loop = (0, 0, 0, 0, 0.001, *(a[k] for k in ARGS))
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
        cols = np.zeros(1, dtype=np.int64)
        calls += [(fly_parallel, loop), (gather_rows, (a["out"], 0, cols, np.zeros((1, 1, 1))))]
    return _warm(calls)
