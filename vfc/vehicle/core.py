"""The live vehicle: one tick = setpoint source -> control -> actuate -> integrate, with PX4-like flight
modes, arming, a land detector and failsafes.

It knows no MAVLink and no clock: commands arrive as method calls in SI units, world ENU (x east, y north,
z up; home is the origin), body FLU; time is the tick count (t = k * dt, the simulated truth). Every
source of setpoints (take-off, Hold, missions, RTL, land, offboard, the config's scenario) ends in one
`Setpoint` that the controller follows. Refusals and failsafes come back as `Reply` values and `notices`;
what the vehicle is and does comes back as one frozen `VehicleStatus` a tick (`status()`).

This module composes the parts (each a file of vfc.vehicle: parameters, modes, navigator, missions,
offboard, land_detector, disturbances; their shared state is declared in base) and owns the tick and
the status.
"""

from __future__ import annotations

import math
from collections.abc import Callable

from vfc import fence
from vfc.config import Config
from vfc.control.factory import make_controller
from vfc.control.reference import NAV_DIVIDER
from vfc.control.setpoint import AttitudeSetpoint, RateSetpoint, Setpoint
from vfc.core.live import LiveCore
from vfc.flight_types import AttitudeTarget, Landed, MissionItem, Mode, Motors, OffboardTarget, Severity
from vfc.plant.dynamics import Plant, PlantParams
from vfc.plant.state import YAW, State, X, Y, Z
from vfc.vehicle.disturbances import Disturbances, Schedule
from vfc.vehicle.flight_modes import build_modes
from vfc.vehicle.flight_modes.orbit import orbit_status
from vfc.vehicle.land_detector import ON_GROUND_M, LandDetector
from vfc.vehicle.manual import Manual
from vfc.vehicle.missions import Missions
from vfc.vehicle.modes import Modes
from vfc.vehicle.navigator import Navigator, Phase
from vfc.vehicle.offboard import Offboard
from vfc.vehicle.parameters import Parameters
from vfc.vehicle.status import VehicleStatus, pose_slices


def resting_state(cfg: Config) -> State:
    """The live vehicle's start: the scenario's initial position and yaw, still, rotors stopped."""
    s = cfg.scenario
    return State((s.x0, s.y0, s.z0), (0.0, 0.0, 0.0), (0.0, 0.0, s.yaw0), (0.0, 0.0, 0.0), (0.0,) * 4)  # type: ignore[arg-type]


class Vehicle(Parameters, Modes, Navigator, Missions, Offboard, Manual, LandDetector, Disturbances):
    """The plant, the controller and the flight logic; `tick()` advances one base tick of dt seconds."""

    def __init__(
        self,
        cfg: Config,
        initial: State | None = None,
        on_config: Callable[[Config], None] | None = None,
    ) -> None:
        """initial: the start state (default: resting at the scenario's start); on_config: called with
        every configuration the vehicle accepts (vfc run --params saves it; OSError: not saved)."""
        self.cfg = cfg
        self.dt = cfg.sim.dt
        self.plant = Plant(PlantParams.from_config(cfg), initial or resting_state(cfg))
        self.ctrl = make_controller(cfg, self.plant.x)  # CTL_CONTROLLER: NFTSM cascade or PID
        self.k = 0  # base ticks done; the state is at t = k * dt
        self.armed = False
        self._modes = build_modes()  # one instance of each flight mode (vfc.vehicle.flight_modes)
        self.mode = Mode.HOLD
        self.landed = Landed.ON_GROUND if self.plant.x[Z] <= ON_GROUND_M else Landed.IN_AIR
        self.motors = Motors.OFF
        self.nonfinite_ticks = 0
        self.notices: list[tuple[Severity, str]] = []  # drained by the backends
        self.reached: list[int] = []  # mission seqs reached since the last drain
        self.mission: tuple[MissionItem, ...] = ()
        self.fence: tuple[fence.FenceZone, ...] = ()  # uploaded geofence zones (mission type FENCE)
        self._breached = False  # outside the geofence since the last check (GF_ACTION taken once)
        self.mission_index = 0  # index into self.mission of the current item
        self.speed_mps = cfg.flight.cruise_speed
        x = self.plant.x
        self.sp = Setpoint((x[X], x[Y], x[Z]), x[YAW])
        self.att_sp: AttitudeSetpoint | RateSetpoint | None = None  # set by a mode that flies one
        self._ref = [x[X], x[Y], x[Z]]
        self._ref_vel = [0.0, 0.0, 0.0]
        self._ref_acc = (0.0, 0.0, 0.0)  # the reference's acceleration, m/s^2 (for the jerk limit)
        self._goal = (x[X], x[Y], x[Z])
        self._yaw_ref = x[YAW]
        self._goal_yaw = x[YAW]
        self._core = LiveCore()  # the compiled core's flying tick (vfc.core.live)
        self._failed = [False] * 4
        self.gps_failed = False  # GPS failure injected (MAV_CMD_INJECT_FAILURE, unit GPS)
        self._gps_off_t = 0.0
        self._schedule = Schedule()
        self._scenario = False
        self._ob: OffboardTarget | AttitudeTarget | None = None
        self._ob_t = -math.inf  # time of the last offboard setpoint
        self._ob_since = math.inf  # start of the current unbroken stream
        self._ob_vel = [0.0, 0.0, 0.0]  # integrated reference velocity (acceleration-only setpoints)
        self._ob_fresh = True  # a new offboard goal: restart the shaped offset from the reference
        self._off = (0.0, 0.0, 0.0)  # shaped reference - offboard goal, m (NAV_SP_SHAPE)
        self._off_v = (0.0, 0.0, 0.0)  # its rate, m/s
        self._off_a = (0.0, 0.0, 0.0)  # and its acceleration, m/s^2
        self._sticks = None  # the last manual control input (vfc.vehicle.manual)
        self._man_t = -math.inf  # its simulated time, s
        self._rcl_t: float | None = None  # start of the manual control loss failsafe
        self._rcl_acted = False
        self._rcl_from = None  # the mode the failsafe interrupted, its goal and goal yaw
        self._gesture_since: dict[str, float] = {}
        self._gcs_t: float | None = None
        self._link_lost = False
        self._arm_t = 0.0
        self._flew = False
        self._land_t: float | None = None
        self._still_since: float | None = None
        self._phase = Phase.NONE  # RTL and mission sub-phase
        self._hold_until: float | None = None
        self._takeoff_z = cfg.flight.takeoff_alt  # the altitude Takeoff mode climbs to when armed
        self._throttled: dict[str, float] = {}
        self._status: VehicleStatus | None = None
        self.on_config = on_config
        self.crashed_at: float | None = None  # time the vehicle flipped (reported until a forced arm)
        self._set_plant_constants()

    def drain_notices(self) -> list[tuple[Severity, str]]:
        out, self.notices = self.notices, []
        return out

    # ---- the tick ---------------------------------------------------------------------------------
    def tick(self) -> None:
        """One base tick: disturbances due -> navigator (every NAV_DIVIDER) -> control -> integrate."""
        k = self.k
        dt = self.dt
        if k >= self._schedule.next_k:
            self.plant.set_disturbance(self._schedule.update(k, dt, self._wind))
        if k % NAV_DIVIDER == 0:
            self._navigate(k * dt, NAV_DIVIDER * dt)
        m = self.motors
        if m is Motors.FLY:  # one compiled call: control, NaN gate, failed motors, the plant's step
            if self._core.fly(self.plant, self.ctrl, self.sp, self.att_sp, k % NAV_DIVIDER, dt):
                self.nonfinite_ticks += 1  # NaN never reaches the plant: the last good command flew
        else:
            tau = self._idle_tau if m is Motors.IDLE else self._off_tau
            if self._any_failed:
                lo = self.plant.params.tau_b
                tau = tuple(lo if f else v for v, f in zip(tau, self._failed))  # type: ignore[assignment]
            self.plant.step(tau, dt)
        self.k = k + 1

    def run_ticks(self, n: int) -> None:
        for _ in range(n):
            self.tick()

    # ---- the status -------------------------------------------------------------------------------
    def status(self) -> VehicleStatus:
        """The vehicle now, built on the first ask after a tick or a command (then shared)."""
        s = self._status
        if (
            s is not None
            and s.k == self.k
            and s.mode is self.mode
            and s.armed == self.armed
            and s.motors is self.motors
            and s.landed is self.landed
        ):
            return s
        p, c = self.plant, self.ctrl
        pos, vel, euler, rate, rotor = pose_slices(p.x)
        s = VehicleStatus(
            self.k,
            self.k * self.dt,
            pos,
            vel,
            euler,
            rate,
            rotor,
            p.tau_applied,
            c.tau_cmd,
            c.thrust,
            c.euler_d,
            self.sp,
            self.mode,
            self.armed,
            self.landed,
            self.motors,
            tuple(self._failed),  # type: ignore[arg-type]
            self.gps_failed,
            p.lost_at is not None,
            self.crashed_at is not None,
            orbit_status(self),
        )
        self._status = s
        return s
