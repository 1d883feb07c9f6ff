"""Hold (PX4's AUTO_LOITER): stay where the vehicle is, or fly to a reposition's point and stay there."""

from __future__ import annotations

from typing import TYPE_CHECKING

from vfc.flight_types import Mode
from vfc.plant.state import YAW, X, Y, Z
from vfc.vehicle.flight_modes.base import FlightMode

if TYPE_CHECKING:
    from vfc.vehicle.base import VehicleBase


class HoldMode(FlightMode):
    mode = Mode.HOLD

    def enter(self, v: VehicleBase, prev: Mode) -> None:
        x = v.plant.x
        v._go((x[X], x[Y], x[Z]), x[YAW])
