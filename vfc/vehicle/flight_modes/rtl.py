"""Return (PX4's AUTO_RTL): climb to RTL_RETURN_ALT where the vehicle is, fly home at that height, land."""

from __future__ import annotations

from typing import TYPE_CHECKING

from vfc.flight_types import Landed, Mode, Motors, Severity
from vfc.plant.state import YAW, X, Y, Z
from vfc.vehicle.flight_modes.base import FlightMode, State
from vfc.vehicle.navigator import BELOW_GROUND_M, NAV_RADIUS_M, Phase

if TYPE_CHECKING:
    from vfc.vehicle.base import VehicleBase

RTL_CLIMB_RADIUS_M = 0.5  # RTL's climb is done within this of its goal


class RtlMode(FlightMode):
    mode = Mode.RTL
    disarmed_to = Mode.HOLD
    prevents_arming = True  # PX4: Land and Return cannot be armed in

    def enter(self, v: VehicleBase, prev: Mode) -> None:
        v._phase = Phase.CLIMB
        v._goal_yaw = v.plant.x[YAW]
        if v.landed is Landed.ON_GROUND:
            v._land_t = v.t

    def step(self, v: VehicleBase, t: float, x: State, dtn: float) -> None:
        if v.motors is not Motors.FLY:
            return
        ph = v._phase
        if ph is Phase.CLIMB:
            v._go((x[X], x[Y], max(x[Z], v.cfg.flight.rtl_alt)))
            v._phase = Phase.CLIMBING
        elif ph is Phase.CLIMBING and v._arrived(x, RTL_CLIMB_RADIUS_M):
            v._go((0.0, 0.0, v._goal[2]))
            v._phase = Phase.RETURN
            v._notice(Severity.INFO, "RTL: returning home")
        elif ph is Phase.RETURN and v._arrived(x, NAV_RADIUS_M):
            v._go((0.0, 0.0, BELOW_GROUND_M))
            v._phase = Phase.LAND

    def going_down(self, v: VehicleBase) -> bool:
        return v._phase is Phase.LAND
