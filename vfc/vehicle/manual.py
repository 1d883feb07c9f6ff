"""Manual control: the sticks' last input (MANUAL_CONTROL from any link, decoded at the edge), its loss
after COM_RC_LOSS_T and PX4's failsafe for it (NAV_RCL_ACT after COM_FAIL_ACT_T in Hold, COM_RCL_EXCEPT),
and arming by the sticks' gesture (MAN_ARM_GESTURE, COM_RC_ARM_HYST), as PX4's ManualControl,
ManualControlSelector, Commander::arm and failsafe.cpp do them. The modes that fly the sticks are
vfc.vehicle.flight_modes.position, .altitude and .stabilized."""

from __future__ import annotations

import math

from vfc.control.manual import THROTTLE_LOW
from vfc.flight_types import ACCEPTED, CENTRED, Mode, Motors, Reply, Severity, Sticks
from vfc.vehicle.base import VehicleBase, deny
from vfc.vehicle.navigator import action_mode

MANUAL_MODES = frozenset({Mode.POSCTL, Mode.ALTCTL, Mode.STABILIZED})
GESTURE_CENTRE = 0.1  # the right stick within this of centre (both axes) for the arm gestures
GESTURE_YAW = 0.9  # yaw stick beyond this: full right arms, full left disarms
# COM_RCL_EXCEPT: bit 0 Mission, bit 1 Hold (and Takeoff), bit 2 Offboard. Return and Land keep flying.
_EXCEPT_BIT = {Mode.MISSION: 1, Mode.HOLD: 2, Mode.TAKEOFF: 2, Mode.OFFBOARD: 4}


class Manual(VehicleBase):
    """The sticks, their loss and the arm gesture."""

    def manual_input(self, sticks: Sticks) -> None:
        """One manual control input, received now (simulated time)."""
        t = self.t
        if not self.manual_ok():
            self._gesture_since.clear()  # PX4 resets the gesture hysteresis while the input is lost
            if self._rcl_t is not None and self.armed and self._rcl_t >= self._arm_t:
                self._regained()  # (a failsafe of an earlier flight is forgotten silently)
            self._rcl_t = None
        self._sticks, self._man_t = sticks, t
        self._gesture(sticks, t)

    def _regained(self) -> None:
        """Input back during the failsafe's Hold delay: the mode flown before it, with its goal, as PX4
        returns to the user's intended mode; after the action the vehicle stays in it."""
        came = self._rcl_from
        if not self._rcl_acted and self.mode is Mode.HOLD and came is not None:
            self._notice(Severity.INFO, f"Manual control regained, back to {came[0].name}")
            self._enter(came[0])
            self._go(came[1], came[2])
        else:
            self._notice(Severity.INFO, "Manual control regained")

    def manual_ok(self) -> bool:
        """A manual control input newer than COM_RC_LOSS_T (PX4's ManualControlSelector: valid)."""
        return self._sticks is not None and self.t - self._man_t < self.cfg.flight.rc_loss_t

    def sticks(self) -> Sticks:
        """The sticks now: the last input, or all centred once it is lost (PX4's Sticks: zero)."""
        s = self._sticks
        return s if s is not None and self.manual_ok() else CENTRED

    def _gesture(self, s: Sticks, t: float) -> None:
        """PX4's processStickArming: throttle low, right stick centred, yaw full right (arm) or full
        left (disarm), held COM_RC_ARM_HYST; any valid source, MAVLink included."""
        f = self.cfg.flight
        still = abs(s.pitch) < GESTURE_CENTRE and abs(s.roll) < GESTURE_CENTRE and s.throttle < THROTTLE_LOW
        hold = f.arm_hyst / 1000.0
        arm = self._held("arm", still and s.yaw > GESTURE_YAW, t, hold)
        disarm = self._held("disarm", still and s.yaw < -GESTURE_YAW, t, hold)
        if not f.arm_gesture:
            return
        reply = self._arm_by_sticks() if arm else self.disarm() if disarm and self.armed else None
        if reply is not None and not reply.ok:
            self._notice(Severity.CRITICAL, reply.text)

    def _held(self, key: str, on: bool, t: float, hold_s: float) -> bool:
        """True once when `on` has held hold_s (the rising edge of PX4's Hysteresis), again only after a
        release."""
        if not on:
            self._gesture_since.pop(key, None)
            return False
        since = self._gesture_since.setdefault(key, t)
        if t - since >= hold_s:
            self._gesture_since[key] = math.inf  # done until released
            return True
        return False

    def _arm_by_sticks(self) -> Reply:
        """Commander::arm for the stick gesture: only in a manual mode (then the usual checks)."""
        if self.armed:
            return ACCEPTED
        if self.mode not in MANUAL_MODES:
            return deny("Arming denied: switch to manual mode first")
        return self.arm()

    def _manual_loss(self, t: float, mode: Mode) -> Mode:
        """PX4's manual control loss failsafe: armed and flying, the input present at arming or since and
        now older than COM_RC_LOSS_T, the mode not excepted (COM_RCL_EXCEPT; Return and Land go on):
        Hold, then after COM_FAIL_ACT_T the NAV_RCL_ACT mode unless the pilot chose a mode meanwhile.
        Returns the mode flown from now on."""
        f = self.cfg.flight
        if self.manual_ok() or self.motors is not Motors.FLY:
            return mode
        if self._rcl_t is None or self._rcl_t < self._arm_t:  # not in this failsafe since arming
            seen = self._sticks is not None and self._man_t > self._arm_t - f.rc_loss_t
            if not seen or mode in (Mode.RTL, Mode.LAND) or f.rc_loss_except & _EXCEPT_BIT.get(mode, 0):
                return mode
            self._rcl_t, self._rcl_acted = t, False
            to = action_mode(f.rc_loss_act)
            if to is None:
                self._notice(Severity.WARNING, "Manual control lost")
                self._rcl_acted = True
                return mode
            now = Mode.HOLD if f.fail_act_t > 0.0 and to is not Mode.HOLD else to
            self._rcl_from = (mode, self._goal, self._goal_yaw)
            self._notice(Severity.WARNING, f"Failsafe: manual control lost, {now.name}")
            self._enter(now)
            self._rcl_acted = now is to
            return now
        if not self._rcl_acted and t - self._rcl_t >= f.fail_act_t:
            self._rcl_acted = True
            to = action_mode(f.rc_loss_act)
            if self.mode is Mode.HOLD and to is not None:  # the pilot did not take over: the action
                self._notice(Severity.WARNING, f"Failsafe: manual control lost, {to.name}")
                self._enter(to)
                return to
        return self.mode
