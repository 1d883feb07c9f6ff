"""Position (PX4's POSCTL, main mode 3 sub 0): the right stick asks horizontal velocity in the heading
frame (MPC_VEL_MANUAL at full stick), the throttle asks climb rate, the yaw stick yaw rate; centred
sticks hold position and height. The shaped reference is followed by the paper's position loop (the
whole cascade), as any position setpoint."""

from __future__ import annotations

from typing import TYPE_CHECKING

from vfc.control.manual import stick_velocity
from vfc.control.setpoint import Setpoint
from vfc.flight_types import Mode, Motors
from vfc.vehicle.flight_modes.base import State
from vfc.vehicle.flight_modes.manual_mode import ManualMode

if TYPE_CHECKING:
    from vfc.vehicle.base import VehicleBase


class PositionMode(ManualMode):
    mode = Mode.POSCTL
    label = "Position"

    def step(self, v: VehicleBase, t: float, x: State, dtn: float) -> None:
        if v.motors is not Motors.FLY:
            self._rest(v, x)
            return
        s, f = v.sticks(), v.cfg.flight
        yaw = self._yaw(v, s, dtn)
        self._climb(v, s, stick_velocity(s.pitch, s.roll, yaw, f.man_vel, f.xy_man_expo, f.hold_dz), dtn)
        r, rv = v._ref, v._ref_vel
        v.sp = Setpoint((r[0], r[1], r[2]), yaw, (rv[0], rv[1], rv[2]), v._ref_acc)
