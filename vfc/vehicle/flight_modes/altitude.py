"""Altitude (PX4's ALTCTL, main mode 2): the right stick tilts the vehicle (a horizontal acceleration of
g tan(MPC_MAN_TILT_MAX) at full stick, PX4's StickTiltXY), the throttle asks climb rate, centred throttle
holds the height, the yaw stick asks yaw rate. Flown by the paper's laws without its x/y position loop:
the z axis of the position law (with its own adaptive estimate) gives the vertical thrust, the thrust
inversion turns it and the stick's acceleration into (T, phi_d, theta_d), the attitude loop follows
(v.att_sp; vfc.control.manual.altitude_attitude)."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from vfc.config import Config
from vfc.control.manual import altitude_attitude, stick_tilt_acc
from vfc.control.position import PositionGains, adapt
from vfc.control.setpoint import AttitudeSetpoint, Setpoint
from vfc.core.layout import P_AXES
from vfc.flight_types import Mode, Motors
from vfc.plant.state import POS, VEL, VX, VY, X, Y
from vfc.vehicle.flight_modes.base import State
from vfc.vehicle.flight_modes.manual_mode import ManualMode

if TYPE_CHECKING:
    from vfc.vehicle.base import VehicleBase


class AltitudeMode(ManualMode):
    mode = Mode.ALTCTL
    label = "Altitude"

    def __init__(self) -> None:
        super().__init__()
        self._cfg: Config | None = None
        self._gains: PositionGains | None = None
        self._packed: np.ndarray | None = None  # the gains as the compiled laws read them
        self._dz = 0.0  # d_hat_{1,z} of the z law, m/s^2

    def needs_position(self, v: VehicleBase) -> bool:
        """No: it holds the height alone (a barometer's; here the true one), as PX4 does without GPS."""
        return False

    def _position_gains(self, v: VehicleBase) -> PositionGains:
        if self._gains is None or self._cfg is not v.cfg:
            self._cfg, self._gains = v.cfg, PositionGains.from_config(v.cfg)
            self._packed = self._gains.packed()
        return self._gains

    def enter(self, v: VehicleBase, prev: Mode) -> None:
        super().enter(v, prev)
        d1 = getattr(v.ctrl, "d1", None)  # the cascade's estimate carries over (the PID has none)
        self._dz = d1[2] if d1 is not None else 0.0

    def step(self, v: VehicleBase, t: float, x: State, dtn: float) -> None:
        if v.motors is not Motors.FLY:
            self._rest(v, x)
            return
        s, f, gp = v.sticks(), v.cfg.flight, self._position_gains(v)
        yaw = self._yaw(v, s, dtn)
        self._climb(v, s, (0.0, 0.0), dtn)
        r, rv, ra = v._ref, v._ref_vel, v._ref_acc
        v._ref[0], v._ref[1], v._ref_vel[0], v._ref_vel[1] = x[X], x[Y], x[VX], x[VY]  # no x/y loop
        pitch, roll = self._tilt_stick(v, s, dtn)
        acc = stick_tilt_acc(pitch, roll, yaw, math.radians(f.man_tilt_max), gp.gravity)
        thrust, roll_d, pitch_d, s_z, limited = altitude_attitude(
            x[POS], x[VEL], (r[2], rv[2], ra[2]), acc, yaw, self._dz, gp, self._packed
        )
        if not (limited and gp.antiwindup):
            self._dz = adapt((0.0, 0.0, self._dz), (0.0, 0.0, s_z), self._packed, P_AXES, dtn)[2]
        v.att_sp = AttitudeSetpoint((roll_d, pitch_d, yaw), thrust)
        v.sp = Setpoint((x[X], x[Y], r[2]), yaw, (0.0, 0.0, rv[2]))
