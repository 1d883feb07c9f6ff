"""The live vehicle's driver of the compiled core: one `live_tick` call a flying base tick (controller,
NaN gate, failed motors, plant step), its setpoints packed into small arrays only when they change.

The vehicle (vfc.vehicle.core) hands it its plant and controller each tick; what it keeps is per
vehicle: the navigator's setpoint as the core reads it, the attitude or rate setpoint, the last good
command and the failed-motor mask.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from vfc.control.controller import CompiledController
from vfc.control.setpoint import AttitudeSetpoint, RateSetpoint, Setpoint
from vfc.core import layout as L
from vfc.core.entry import LIVE_ATTITUDE, LIVE_BAD_COMMAND, LIVE_POSITION, LIVE_RATES, live_tick
from vfc.plant.dynamics import Plant


class LiveCore:
    """One vehicle's arrays around vfc.core.entry.live_tick."""

    def __init__(self) -> None:
        self.nav = np.zeros(L.SP_SIZE)  # the navigator's Setpoint
        self.spf = np.zeros(L.SP_SIZE)  # it followed along its feed-forward (scratch)
        self.asp = np.zeros(L.SP_SIZE)  # an attitude or rate setpoint
        self.last_good = np.zeros(4)  # the last finite command, N m
        self.failed = np.zeros(4)  # 1.0: that motor failed
        self._sp: Setpoint | None = None
        self._moving = False

    def set_failed(self, failed: Sequence[bool]) -> None:
        self.failed[:] = [1.0 if f else 0.0 for f in failed]

    def fly(
        self,
        plant: Plant,
        ctrl: CompiledController,
        sp: Setpoint,
        att: AttitudeSetpoint | RateSetpoint | None,
        j: int,
        dt: float,
    ) -> bool:
        """One flying tick toward att (when set) or sp, followed j ticks along its feed-forward; the
        plant steps unless lost. Returns True when the command was not finite (the last good one flew)."""
        if att is None:
            what = LIVE_POSITION
            if sp is not self._sp:
                L.pack_setpoint(self.nav, sp)
                self._sp, self._moving = sp, sp.moving
            if not self._moving:
                j = 0
        else:
            what = LIVE_RATES if isinstance(att, RateSetpoint) else LIVE_ATTITUDE
            L.pack_inner(self.asp, att)
        step = plant.lost_at is None
        r = live_tick(
            plant.xa, self.nav, self.spf, j, what, self.asp, ctrl.c, ctrl.g, dt, self.last_good,
            self.failed, plant._tau, plant._ta, plant.k, step,
        )  # fmt: skip
        if step:
            plant.stepped(r, dt)
        return bool(r & LIVE_BAD_COMMAND)
