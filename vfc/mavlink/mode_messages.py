"""AVAILABLE_MODES (435) and CURRENT_MODE (436): vfc's modes as PX4's standard-modes protocol lists them,
from the one mode table (vfc.mavlink.convert.VFC_MODES). Their classes come from pymavlink's `all`
dialect (its `common` lacks them); they encode on a `common` link (each carries its own CRC extra).
"""

from __future__ import annotations

from types import ModuleType
from typing import Any

from vfc.flight_types import Mode
from vfc.mavlink.convert import COMMAND_ONLY, STANDARD_MODE, VFC_MODES, px4_custom_mode
from vfc.vehicle import Vehicle

AVAILABLE_MODES_ID, CURRENT_MODE_ID = 435, 436
MODE_ADVANCED, MODE_NOT_USER_SELECTABLE = 1, 2  # PX4 marks every mode but Altitude and Position ADVANCED
_BASIC = (Mode.ALTCTL, Mode.POSCTL)  # mode_util::isAdvanced: false
_MANUAL = (Mode.ALTCTL, Mode.POSCTL, Mode.STABILIZED)  # need a manual control input


class ModeMessages:
    """Builds AVAILABLE_MODES and CURRENT_MODE of a vehicle."""

    def __init__(self, vehicle: Vehicle) -> None:
        self.v = vehicle
        self._dev: ModuleType | None = None  # pymavlink's `all` dialect, loaded on first use

    def _development(self) -> ModuleType:
        if self._dev is None:
            from vfc.mavlink import pymav

            self._dev = pymav.development()
        return self._dev

    def _selectable(self, mode: Mode) -> bool:
        """PX4's can_set_nav_states_mask: the modes whose requirements hold now (a COMMAND_ONLY mode is
        not selected by its custom mode: Orbit is entered by MAV_CMD_DO_ORBIT)."""
        v = self.v
        if mode in COMMAND_ONLY:
            return False
        if mode is Mode.OFFBOARD:
            return v.offboard_ready()
        if mode in _MANUAL:
            return v.manual_ok()
        return bool(v.mission) if mode is Mode.MISSION else True

    def available(self, index: int) -> list[Any]:
        """AVAILABLE_MODES answers to REQUEST_MESSAGE param2: 0 every mode, 1..N that one, else none."""
        n = len(VFC_MODES)
        picked = range(1, n + 1) if index == 0 else (range(index, index + 1) if 1 <= index <= n else ())
        out = []
        for i in picked:
            mode, std, name = VFC_MODES[i - 1]
            props = (0 if mode in _BASIC else MODE_ADVANCED) | (
                0 if self._selectable(mode) else MODE_NOT_USER_SELECTABLE
            )
            out.append(
                self._development().MAVLink_available_modes_message(
                    n, i, std, px4_custom_mode(mode), props, name.encode()
                )
            )
        return out

    def current(self) -> Any:
        mode = self.v.status().mode
        cm = px4_custom_mode(mode)
        return self._development().MAVLink_current_mode_message(STANDARD_MODE[mode], cm, cm)
