"""Stabilized (PX4's STABILIZED, main mode 7): the right stick asks roll and pitch (MPC_MAN_TILT_MAX at
full stick), the yaw stick a yaw rate (MPC_MAN_Y_MAX, integrated into the yaw setpoint as PX4's
mc_att_control does), the throttle is the collective thrust (PX4's throttle_curve: MPC_MANTHR_MIN at the
bottom, hover at the centre, MPC_THR_MAX at the top). Flown by the paper's attitude loop alone
(v.att_sp): no position or height is held."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

from vfc.control.manual import THROTTLE_LOW, stick_attitude, throttle_thrust
from vfc.control.setpoint import AttitudeSetpoint, Setpoint
from vfc.flight_types import Mode, Motors
from vfc.numeric import wrap_pi
from vfc.plant.state import X, Y, Z
from vfc.vehicle.flight_modes.base import State
from vfc.vehicle.flight_modes.manual_mode import ManualMode

if TYPE_CHECKING:
    from vfc.vehicle.base import VehicleBase


class StabilizedMode(ManualMode):
    mode = Mode.STABILIZED
    label = "Stabilized"
    climb_rate_mode = False

    def needs_position(self, v: VehicleBase) -> bool:
        """No: it flies on the attitude alone (PX4 keeps it without GPS)."""
        return False

    def lift_height(self, v: VehicleBase) -> float:
        """The motors follow the throttle as soon as it leaves the bottom."""
        return 1.0 if v.sticks().throttle >= THROTTLE_LOW else 0.0

    def asked_height(self, v: VehicleBase) -> float:
        """Throttle low: the pilot asks for the ground (the land detector may find it landed)."""
        return 0.0 if v.sticks().throttle < THROTTLE_LOW else v.plant.x[Z] + 1.0

    def step(self, v: VehicleBase, t: float, x: State, dtn: float) -> None:
        if v.motors is not Motors.FLY:
            self._rest(v, x)
            return
        s, f, p = v.sticks(), v.cfg.flight, v.plant.params
        pitch, roll = self._tilt_stick(v, s, dtn)
        roll_d, pitch_d = stick_attitude(pitch, roll, math.radians(f.man_tilt_max))
        v._yaw_ref = yaw = wrap_pi(v._yaw_ref - s.yaw * math.radians(f.man_yaw_max) * dtn)
        norm = throttle_thrust(s.throttle, f.manthr_min, f.thr_hover, f.thr_max)
        thrust = norm / f.thr_hover * p.mass * p.gravity  # the hover thrust is MPC_THR_HOVER of full
        v.att_sp = AttitudeSetpoint((roll_d, pitch_d, yaw), thrust)
        v.sp = Setpoint((x[X], x[Y], x[Z]), yaw)
