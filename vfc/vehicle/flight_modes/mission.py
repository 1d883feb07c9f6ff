"""Mission (PX4's AUTO_MISSION): the uploaded items one by one (vfc.vehicle.missions flies each item)."""

from __future__ import annotations

from typing import TYPE_CHECKING

from vfc.flight_types import Mode, Reply
from vfc.vehicle.base import deny
from vfc.vehicle.flight_modes.base import FlightMode, State
from vfc.vehicle.navigator import Phase

if TYPE_CHECKING:
    from vfc.vehicle.base import VehicleBase


class MissionMode(FlightMode):
    mode = Mode.MISSION

    def select(self, v: VehicleBase) -> Reply | None:
        if not v.mission and v.armed:
            return deny("Mission denied: no mission uploaded")
        return None

    def arm_denial(self, v: VehicleBase) -> str:
        return "" if v.mission else "Arming denied: no mission"

    def enter(self, v: VehicleBase, prev: Mode) -> None:
        if prev is not Mode.MISSION:
            v._start_item()

    def arm_on_ground(self, v: VehicleBase, x: State) -> None:
        if v.mission_index >= len(v.mission):  # finished: fly it again from the first item
            v.mission_index = 0
        v._start_item()

    def step(self, v: VehicleBase, t: float, x: State, dtn: float) -> None:
        v._mission_step(t, x)

    def going_down(self, v: VehicleBase) -> bool:
        return v._phase is Phase.DESCEND

    def on_touchdown(self, v: VehicleBase) -> None:
        if v._phase is Phase.DESCEND:  # a LAND item is reached on the ground
            v.reached.append(v.current_seq)
            v._next_item()
