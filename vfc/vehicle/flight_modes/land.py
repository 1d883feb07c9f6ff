"""Land (PX4's AUTO_LAND): descend where the vehicle is (MPC_LAND_SPEED near the ground) until the land
detector finds it landed."""

from __future__ import annotations

from typing import TYPE_CHECKING

from vfc.flight_types import Landed, Mode
from vfc.plant.state import YAW, X, Y
from vfc.vehicle.flight_modes.base import FlightMode
from vfc.vehicle.navigator import BELOW_GROUND_M

if TYPE_CHECKING:
    from vfc.vehicle.base import VehicleBase


class LandMode(FlightMode):
    mode = Mode.LAND
    disarmed_to = Mode.HOLD
    prevents_arming = True  # PX4: Land and Return cannot be armed in

    def needs_position(self, v: VehicleBase) -> bool:
        """No: Land is where a lost position falls back to (PX4 descends without one; vfc's Land
        still holds x and y, the simulated position being the truth)."""
        return False

    def enter(self, v: VehicleBase, prev: Mode) -> None:
        x = v.plant.x
        v._go((x[X], x[Y], BELOW_GROUND_M), x[YAW])
        if v.landed is Landed.ON_GROUND:
            v._land_t = v.t

    def going_down(self, v: VehicleBase) -> bool:
        return True
