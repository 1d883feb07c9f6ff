"""Arming and the flight modes a command selects (PX4's commander: pre-arm checks, mode requirements),
take-off, reposition, speed, the ground station's heartbeat."""

from __future__ import annotations

import math

from vfc.flight_types import ACCEPTED, MAX_POS_M, Landed, Mode, Motors, Reply, Severity
from vfc.numeric import finite
from vfc.plant.state import VX, VY, VZ, YAW, X, Y, Z
from vfc.vehicle.base import Vec3, VehicleBase, deny
from vfc.vehicle.navigator import Phase

MAX_SPEED_MPS = 20.0  # DO_CHANGE_SPEED accepts (0, this]


class Modes(VehicleBase):
    """Arming, disarming and mode changes."""

    def arm(self, force: bool = False) -> Reply:
        if self.armed:
            return ACCEPTED
        if not force:
            if self.plant.lost_at is not None:
                return deny("Arming denied: vehicle lost (restart vfc)")
            if self.crashed_at is not None:
                return deny("Arming denied: crashed (force-arm to fly again)")
            if self.landed is not Landed.ON_GROUND:
                return deny("Arming denied: not landed")
            if any(self._failed):
                return deny("Arming denied: motor failure")
            if self.gps_failed and self._modes[self.mode].needs_position(self):
                return deny(f"Arming denied: no GPS ({self.mode.name} needs a position)")
            why = self._modes[self.mode].arm_denial(self)  # PX4's mode requirements
            if why:
                return deny(why)
        self.armed = True
        self.crashed_at = None
        self._arm_t = self.t
        self._flew = False
        self._land_t = None
        self.motors = Motors.IDLE if self.landed is Landed.ON_GROUND else Motors.FLY
        if self.motors is Motors.FLY:
            self.ctrl.reset(self.plant.x)
        x = self.plant.x
        self._ref = [x[X], x[Y], x[Z]]
        self._ref_vel = [0.0, 0.0, 0.0]
        self._ref_acc = (0.0, 0.0, 0.0)
        self._goal = (x[X], x[Y], x[Z])
        self._yaw_ref = self._goal_yaw = x[YAW]
        self._notice(Severity.INFO, "Armed" + (" (forced)" if force else ""))
        if self.motors is Motors.IDLE:  # what arming on the ground starts is the mode's (Hold: nothing)
            self._modes[self.mode].arm_on_ground(self, x)
        return ACCEPTED

    def disarm(self, force: bool = False, why: str = "") -> Reply:
        if not self.armed:
            return ACCEPTED
        if not force and self.landed is not Landed.ON_GROUND:
            return deny("Disarming denied: not landed")
        self.armed = False
        self.motors = Motors.OFF
        self._scenario = False
        to = self._modes[self.mode].disarmed_to
        if to is not None:
            self.mode = to
        self._notice(Severity.INFO, "Disarmed" + (f" ({why})" if why else ""))
        return ACCEPTED

    def set_mode(self, mode: Mode) -> Reply:
        """Select a mode. Disarmed, PX4 takes every mode (UserModeIntention: "always allow mode change
        while disarmed"; arming then checks the mode); armed, only a mode that can run (the mode's own
        select())."""
        spec = self._modes.get(mode)
        if spec is None:
            return deny(f"Mode {mode.name} not supported")
        answer = spec.select(self)
        if answer is not None:
            return answer
        self._enter(mode)
        return ACCEPTED

    def _enter(self, mode: Mode) -> None:
        """Switch to mode: the reference restarts at the vehicle, then the mode's enter() sets its goal."""
        x = self.plant.x
        prev = self.mode
        self.mode = mode
        self._phase = Phase.NONE
        self._hold_until = None
        self._scenario = self._scenario and mode is Mode.OFFBOARD
        self.att_sp = None  # position control unless the new mode asks an attitude
        self._ref = [x[X], x[Y], x[Z]]
        self._ref_vel = [x[VX], x[VY], x[VZ]]
        self._ref_acc = (0.0, 0.0, 0.0)
        self._yaw_ref = x[YAW]
        self._modes[mode].enter(self, prev)

    def _go(self, goal: Vec3, yaw: float | None = None) -> None:
        self._goal = goal
        if yaw is not None:
            self._goal_yaw = yaw

    def _start_flying(self) -> None:
        self.ctrl.reset(self.plant.x)
        self.motors = Motors.FLY
        self.landed = Landed.TAKEOFF
        self._flew = True
        self._land_t = None
        self._still_since = None

    def takeoff(self, z_m: float | None) -> Reply:
        """Takeoff mode to z_m above home (None or below MIS_TAKEOFF_ALT: that), where the vehicle stands.
        Armed on the ground it climbs now; disarmed (QGC's takeoff, PX4's NAV_TAKEOFF) it keeps the
        altitude and climbs when armed."""
        if z_m is not None and not math.isfinite(z_m):
            return deny("Takeoff denied: altitude not finite")
        if self.landed is not Landed.ON_GROUND:
            return deny("Takeoff denied: already flying")
        z = max(self.cfg.flight.takeoff_alt, z_m if z_m is not None else -math.inf)
        if z > MAX_POS_M:
            return deny("Takeoff denied: altitude absurd")
        x = self.plant.x
        if not self._inside((x[X], x[Y], z)):
            return deny("Takeoff denied: outside the geofence")
        self.mode = Mode.TAKEOFF
        self._scenario = False
        self._takeoff_z = z
        if self.armed:
            self._go((x[X], x[Y], z), x[YAW])
        self._notice(Severity.INFO, f"Takeoff to {z:.1f} m" + ("" if self.armed else " when armed"))
        return ACCEPTED

    def land(self) -> Reply:
        return self.set_mode(Mode.LAND)

    def rtl(self) -> Reply:
        return self.set_mode(Mode.RTL)

    def reposition(
        self, xy_enu_m: tuple[float, float] | None, z_m: float | None, yaw_rad: float | None
    ) -> Reply:
        """Go to a point and hold there (None: keep that coordinate)."""
        if not self.armed or self.motors is not Motors.FLY:
            return deny("Reposition denied: not flying")
        x = self.plant.x
        gx, gy = xy_enu_m if xy_enu_m is not None else (x[X], x[Y])
        gz = z_m if z_m is not None else x[Z]
        if not finite(gx, gy, gz) or (yaw_rad is not None and not math.isfinite(yaw_rad)):
            return deny("Reposition denied: target not finite")
        if max(abs(gx), abs(gy), abs(gz)) > MAX_POS_M:
            return deny("Reposition denied: target absurd")
        if not self._inside((gx, gy, gz)):
            return deny("Reposition denied: target outside the geofence")
        self._enter(Mode.HOLD)
        self._go((gx, gy, max(gz, 0.0)), yaw_rad)
        return ACCEPTED

    def set_speed(self, speed_mps: float) -> Reply:
        if not (math.isfinite(speed_mps) and 0.0 < speed_mps <= MAX_SPEED_MPS):
            return deny("Speed denied: must be in (0, 20] m/s")
        self.speed_mps = speed_mps
        return ACCEPTED

    def gcs_heartbeat(self) -> None:
        """A ground station is alive (for the link-loss failsafe)."""
        self._gcs_t = self.t
        if self._link_lost:
            self._link_lost = False
            self._notice(Severity.INFO, "Ground station link regained")
