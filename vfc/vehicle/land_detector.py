"""The land detector and the motors' state on the ground: idle until the setpoint asks for height,
take-off -> in air -> landing, touchdown after LAND_DETECT_S on the ground and still, auto-disarm
(COM_DISARM_LAND, COM_DISARM_PRFLT)."""

from __future__ import annotations

from vfc.control.setpoint import Setpoint
from vfc.flight_types import Landed, Mode, Motors, Severity
from vfc.plant.state import VZ, X, Y, Z
from vfc.scenario import AIRBORNE_Z_M, LANDED_Z_M
from vfc.vehicle.base import VehicleBase

GROUND_Z_M = 0.2  # a setpoint at or below this height asks to stay on (or go to) the ground
ON_GROUND_M = LANDED_Z_M  # the vehicle this low is on the ground (when also still)
STILL_MPS = 0.3  # |vertical speed| below this: still
AIRBORNE_M = AIRBORNE_Z_M  # a take-off above this height is in the air
LIFTED_M = 0.1  # disarmed and lifted (pushed, placed) above this: in the air
LAND_DETECT_S = 0.3  # on the ground and still this long: landed


class LandDetector(VehicleBase):
    """Motors idle/fly, the landed state, touchdown and auto-disarm."""

    def _detect_land(self, mode: Mode, t: float, x: tuple[float, ...]) -> None:
        """Motors: leave the ground when the setpoint asks for height; the land detector brings back."""
        spec = self._modes[mode]
        z_sp = spec.asked_height(self)
        if self.motors is Motors.IDLE:
            if spec.lift_height(self) > GROUND_Z_M and not self._going_down():
                self._start_flying()
            else:
                self._check_disarm(t)
        elif self.motors is Motors.FLY:
            if self.landed is Landed.TAKEOFF and x[Z] > AIRBORNE_M:
                self.landed = Landed.IN_AIR
            if self.landed is Landed.IN_AIR and self._going_down():
                self.landed = Landed.LANDING
            elif self.landed is Landed.LANDING and not self._going_down():
                self.landed = Landed.IN_AIR
            if not self._scenario and z_sp <= GROUND_Z_M and x[Z] < ON_GROUND_M and abs(x[VZ]) < STILL_MPS:
                if self._still_since is None:
                    self._still_since = t
                elif t - self._still_since >= LAND_DETECT_S:
                    self._touchdown(t)
            else:
                self._still_since = None

    def _settle_landed(self, x: tuple[float, ...]) -> None:
        if self.landed is not Landed.ON_GROUND and x[Z] < ON_GROUND_M and abs(x[VZ]) < STILL_MPS:
            self.landed = Landed.ON_GROUND
        elif self.landed is Landed.ON_GROUND and x[Z] > LIFTED_M:
            self.landed = Landed.IN_AIR

    def _touchdown(self, t: float) -> None:
        self.motors = Motors.IDLE
        self.landed = Landed.ON_GROUND
        self._land_t = t
        self._still_since = None
        x = self.plant.x
        self._ref = [x[X], x[Y], 0.0]
        self._ref_vel = [0.0, 0.0, 0.0]
        self._ref_acc = (0.0, 0.0, 0.0)
        self.sp = Setpoint((x[X], x[Y], 0.0), self.sp.yaw_rad)
        self._notice(Severity.INFO, "Landing detected")
        self._modes[self.mode].on_touchdown(self)

    def _check_disarm(self, t: float) -> None:
        f = self.cfg.flight
        if self._land_t is not None and f.disarm_land > 0.0 and t - self._land_t >= f.disarm_land:
            self.disarm(why="landed")
        elif (
            self._land_t is None
            and not self._flew
            and f.disarm_preflight > 0.0
            and t - self._arm_t >= f.disarm_preflight
        ):
            self.disarm(why="no takeoff")
