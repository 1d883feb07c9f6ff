"""The navigator (every NAV_DIVIDER base ticks): failsafes, the geofence, the current mode's step
(vfc.vehicle.flight_modes) and the shaped reference toward its goal (vfc.control.reference)."""

from __future__ import annotations

import math
from enum import Enum

from vfc import fence
from vfc.choices import FenceAction, LinkLossAction, OffboardLossAction
from vfc.control.reference import Limits, approach, step_limits
from vfc.control.setpoint import Setpoint
from vfc.flight_types import Mode, Motors, Severity
from vfc.metrics import LOST_TILT_RAD as CRASH_TILT_RAD  # roll or pitch beyond it in flight: crashed
from vfc.numeric import wrap_pi
from vfc.plant.state import PITCH, ROLL, X, Y, Z
from vfc.vehicle.base import Vec3, VehicleBase

YAW_RATE_NAV_RADS = 1.5  # yaw rate of the navigator's own moves (take-off, missions, RTL)
GPS_LOSS_S = 5.0  # without GPS this long in flight, no position (PX4's EKF2_NOAID_TOUT): failsafe
BELOW_GROUND_M = -0.5  # the goal of a descent: below the ground, so the land detector ends it
LAND_SLOW_BELOW_M = 2.0  # a descent below this height flies at MPC_LAND_SPEED
ARRIVE_Z_MIN_M = 0.2  # an arrival needs the height within max(radius, this)
NAV_RADIUS_M = 0.3  # RTL's return and a mission's climb or landing approach: arrived within this
EPS = 1e-9  # the reference has reached its goal (float slack)


class Phase(Enum):
    """Sub-phase of RTL and of a mission item."""

    NONE = ""
    CLIMB = "climb"  # RTL: to RTL_RETURN_ALT from here; MISSION: to the take-off height from the ground
    CLIMBING = "climbing"  # RTL: on the way up
    RETURN = "return"  # RTL: home at that height
    LAND = "land"  # RTL: down at home
    APPROACH = "approach"  # mission LAND item: to the point at the current height
    DESCEND = "descend"  # mission LAND item: down there


Action = OffboardLossAction | LinkLossAction | FenceAction  # the configured choices (vfc.choices)
_ACTION_MODE: dict[str, Mode] = {"hold": Mode.HOLD, "rtl": Mode.RTL, "land": Mode.LAND}


def action_mode(act: Action) -> Mode | None:
    """The mode a failsafe's or the geofence's action switches to (None: it switches none)."""
    return _ACTION_MODE.get(act.value)


class Navigator(VehicleBase):
    """Failsafes, the geofence and the goal of each mode, shaped into the setpoint."""

    def _inside(self, p: Vec3) -> bool:
        """Inside the parameter fence (GF_MAX_HOR_DIST, GF_MAX_VER_DIST) and the uploaded zones."""
        f = self.cfg.flight
        if f.fence_radius > 0.0 and math.hypot(p[0], p[1]) > f.fence_radius:
            return False
        if f.fence_alt > 0.0 and p[2] > f.fence_alt:
            return False
        return not self.fence or fence.allowed(self.fence, p[0], p[1])

    def _navigate(self, t: float, dtn: float) -> None:
        """Failsafes, mode logic, the land detector and the setpoint (every NAV_DIVIDER ticks)."""
        x = self.plant.x
        if self.plant.lost_at is not None and self.armed:
            self._notice(Severity.EMERGENCY, "Vehicle lost: the simulation diverged")
            self.disarm(force=True, why="vehicle lost")
        if self.armed and self.motors is Motors.FLY and max(abs(x[ROLL]), abs(x[PITCH])) > CRASH_TILT_RAD:
            self.crashed_at = t  # flipped: a disturbance or failure beyond what the controller rejects
            self._notice(Severity.EMERGENCY, "Crash: vehicle flipped, motors off")
            self.disarm(force=True, why="crash")
        if not self.armed:
            self.motors = Motors.OFF
            self._settle_landed(x)
            return
        mode = self._failsafes(t, x)
        if not self.armed:  # GF_ACTION terminate
            return
        self._mode_setpoint(mode, t, x, dtn)
        self._detect_land(mode, t, x)

    def _failsafes(self, t: float, x: tuple[float, ...]) -> Mode:
        """Offboard loss, manual control loss, link loss, GPS loss and the geofence; returns the mode
        flown from now on."""
        f = self.cfg.flight
        mode = self.mode
        if mode is Mode.OFFBOARD and not self._scenario and t - self._ob_t > f.offboard_loss_t:
            to = Mode.LAND if f.offboard_loss_act is OffboardLossAction.LAND else Mode.HOLD
            self._notice(Severity.WARNING, f"Failsafe: offboard setpoints lost, {to.name}")
            self._enter(to)
            mode = to
        mode = self._manual_loss(t, mode)  # COM_RC_LOSS_T, NAV_RCL_ACT (vfc.vehicle.manual)
        if (
            f.link_loss_act is not LinkLossAction.OFF
            and self._gcs_t is not None
            and not self._link_lost
            and self.motors is Motors.FLY
            and t - self._gcs_t > f.link_loss_t
        ):
            self._link_lost = True
            to = action_mode(f.link_loss_act) or Mode.HOLD
            self._notice(Severity.WARNING, f"Failsafe: ground station link lost, {to.name}")
            self._enter(to)
            mode = to
        if (
            self.gps_failed
            and self.motors is Motors.FLY
            and t - self._gps_off_t >= GPS_LOSS_S
            and self._modes[mode].needs_position(self)
        ):  # (PX4's mode fallback: Position -> Altitude, any other mode needing a position -> Land)
            to = Mode.ALTCTL if mode is Mode.POSCTL else Mode.LAND
            self._notice(Severity.CRITICAL, f"Failsafe: no global position (GPS lost), {to.name}")
            self._enter(to)
            mode = to
        return self._check_fence(x, mode)

    def _check_fence(self, x: tuple[float, ...], mode: Mode) -> Mode:
        """GF_ACTION once per breach, when the vehicle itself (pushed, or flown by velocity) is outside the
        geofence in flight; returns the mode flown from now on."""
        if self.motors is not Motors.FLY or self._inside((x[X], x[Y], x[Z])):
            self._breached = False
            return mode
        act = self.cfg.flight.fence_act
        if self._breached or act is FenceAction.NONE:
            return mode
        self._breached = True
        what = act.value.upper() if act is not FenceAction.WARN else "warning"
        self._notice(Severity.CRITICAL, f"Geofence breached: {what}")
        to = action_mode(act)
        if act is FenceAction.TERMINATE:
            self.disarm(force=True, why="geofence breach: flight termination")
        elif to is not None and mode is not to and not (to is Mode.RTL and mode is Mode.LAND):
            self._enter(to)
            return to
        return self.mode

    def _mode_setpoint(self, mode: Mode, t: float, x: tuple[float, ...], dtn: float) -> None:
        """The setpoint of the mode: offboard's own, or the mode's goal shaped."""
        spec = self._modes[mode]
        spec.step(self, t, x, dtn)
        if spec.shaped and self.motors is Motors.FLY:
            self._shape(dtn)

    def _going_down(self) -> bool:
        return self._modes[self.mode].going_down(self)

    def _limits(self, v_hor: float, v_down: float | None = None) -> Limits:
        """The reference's bounds: v_hor horizontally, MPC_Z_VEL_MAX_UP/DN (or v_down), MPC_ACC_*."""
        return step_limits(self.cfg.flight, v_hor, v_down)

    def _shape(self, dtn: float) -> None:
        """Move the reference toward the goal: speed limited (cruise, climb, descent), acceleration limited
        (MPC_ACC_HOR, MPC_ACC_UP_MAX, MPC_ACC_DOWN_MAX) and braking in time (vfc.control.reference),
        velocity and acceleration fed forward."""
        r, g = self._ref, self._goal
        land = r[2] < LAND_SLOW_BELOW_M and self._going_down()
        f = self.cfg.flight
        lim = self._limits(min(self.speed_mps, f.xy_vel_max), f.land_speed if land else None)
        v, a = self._ref_vel, self._ref_acc
        off, vel, acc = approach((r[0] - g[0], r[1] - g[1], r[2] - g[2]), (v[0], v[1], v[2]), a, lim, dtn)
        self._ref_acc = acc
        self._ref = [g[0] + off[0], g[1] + off[1], g[2] + off[2]]
        self._ref_vel = [vel[0], vel[1], vel[2]]
        e = wrap_pi(self._goal_yaw - self._yaw_ref)
        step = YAW_RATE_NAV_RADS * dtn
        self._yaw_ref = self._goal_yaw if abs(e) <= step else wrap_pi(self._yaw_ref + math.copysign(step, e))
        self.sp = Setpoint((self._ref[0], self._ref[1], self._ref[2]), self._yaw_ref, vel, acc)

    def _arrived(self, x: tuple[float, ...], radius: float) -> bool:
        g, r = self._goal, self._ref
        if (r[0], r[1], r[2]) != g:
            return False
        near = math.hypot(x[X] - g[0], x[Y] - g[1]) <= radius
        return near and abs(x[Z] - g[2]) <= max(radius, ARRIVE_Z_MIN_M)
