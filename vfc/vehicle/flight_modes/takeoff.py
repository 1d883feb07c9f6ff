"""Takeoff (PX4's AUTO_TAKEOFF): climb where the vehicle stands to NAV_TAKEOFF's altitude (at least
MIS_TAKEOFF_ALT), then Hold."""

from __future__ import annotations

from typing import TYPE_CHECKING

from vfc.flight_types import ACCEPTED, Mode, Motors, Reply, Severity
from vfc.plant.state import YAW, X, Y, Z
from vfc.vehicle.flight_modes.base import FlightMode, State
from vfc.vehicle.navigator import EPS

if TYPE_CHECKING:
    from vfc.vehicle.base import VehicleBase

TAKEOFF_DONE_M = 0.15  # Takeoff is complete within this height of its goal


class TakeoffMode(FlightMode):
    mode = Mode.TAKEOFF
    disarmed_to = Mode.HOLD

    def select(self, v: VehicleBase) -> Reply | None:
        return ACCEPTED if v.mode is Mode.TAKEOFF else v.takeoff(None)

    def arm_on_ground(self, v: VehicleBase, x: State) -> None:
        v._go((x[X], x[Y], v._takeoff_z), x[YAW])

    def step(self, v: VehicleBase, t: float, x: State, dtn: float) -> None:
        if v.motors is not Motors.FLY:
            return
        g = v._goal
        if v._ref[2] >= g[2] - EPS and abs(x[Z] - g[2]) < TAKEOFF_DONE_M:
            v._notice(Severity.INFO, "Takeoff complete, holding")
            v.mode = Mode.HOLD
