"""Offboard (PX4's OFFBOARD): the setpoints a client streams (vfc.vehicle.offboard takes and shapes them),
refused without a fresh one (COM_OF_LOSS_T). A position, velocity or acceleration target feeds the
position loop; an attitude or body-rate target (SET_ATTITUDE_TARGET) the loops below it (att_sp)."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

from vfc.flight_types import AttitudeTarget, Mode, Reply
from vfc.plant.state import VX, VY, VZ
from vfc.vehicle.base import deny
from vfc.vehicle.flight_modes.base import FlightMode, State

if TYPE_CHECKING:
    from vfc.vehicle.base import VehicleBase

# An attitude target's thrust below this share of the hover thrust is "low" (PX4's land detector,
# LNDMC_LOW_T_THR = 0.3): the motors idle on the ground until it is above, and touch down below it.
LOW_THRUST_OF_HOVER = 0.3


def _lifts(v: VehicleBase, ob: AttitudeTarget) -> bool:
    p = v.plant.params
    return ob.thrust_n > LOW_THRUST_OF_HOVER * p.mass * p.gravity


class OffboardMode(FlightMode):
    mode = Mode.OFFBOARD
    shaped = False  # the offboard reference is its own (vfc.vehicle.offboard)

    def select(self, v: VehicleBase) -> Reply | None:
        return None if v.offboard_ready() else deny("Offboard denied: stream setpoints first")

    def arm_denial(self, v: VehicleBase) -> str:
        return "" if v.offboard_ready() else "Arming denied: no offboard setpoints"

    def needs_position(self, v: VehicleBase) -> bool:
        """Position, velocity and acceleration targets do; attitude and rate targets do not (PX4's
        offboard mode requirements follow the setpoint type)."""
        return not isinstance(v._ob, AttitudeTarget)

    def enter(self, v: VehicleBase, prev: Mode) -> None:
        x = v.plant.x
        v._ob_vel = [x[VX], x[VY], x[VZ]]
        v._ob_fresh = True

    def step(self, v: VehicleBase, t: float, x: State, dtn: float) -> None:
        ob = v._ob
        if isinstance(ob, AttitudeTarget):
            v._offboard_attitude(ob)
            return
        v.att_sp = None  # back to the position loop after an attitude target
        v._offboard_sp(dtn)

    def lift_height(self, v: VehicleBase) -> float:
        return self.asked_height(v)

    def asked_height(self, v: VehicleBase) -> float:
        ob = v._ob
        if isinstance(ob, AttitudeTarget):  # no height asked: the thrust lifts off, or lets it land
            return math.inf if _lifts(v, ob) else 0.0
        if v.cfg.flight.sp_shape and ob is not None and ob.pos_enu_m is not None:
            return ob.pos_enu_m[2]  # the height asked, not the shaped reference on its way there
        return v.sp.pos_enu_m[2]
