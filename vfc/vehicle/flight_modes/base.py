"""What one flight mode is to the vehicle: what selecting it and arming in it need, what entering it
does, what it asks at every navigator step, and how it looks to the land detector.

A mode is one subclass of `FlightMode` in a file of this package, listed in
`vfc.vehicle.flight_modes.MODE_TYPES`; its wire encoding (PX4 main/sub mode, standard mode) is one line
of `vfc.mavlink.convert.VFC_MODES`. The vehicle builds one instance of each mode it flies, so a mode may
keep its own state (an orbit's centre, the sticks' last input) on `self`.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, ClassVar

from vfc.flight_types import Mode, Reply

if TYPE_CHECKING:
    from vfc.vehicle.base import VehicleBase

State = tuple[float, ...]


class FlightMode:
    """The defaults are Hold's: selectable and armable anywhere, no goal logic of its own, the
    navigator's shaped reference following the goal (`v._goal`)."""

    mode: ClassVar[Mode]
    shaped: ClassVar[bool] = True  # the navigator shapes the reference toward v._goal after step()
    disarmed_to: ClassVar[Mode | None] = None  # a disarm switches to this mode (None: stays selected)
    prevents_arming: ClassVar[bool] = False  # PX4's mode_requirements: arming refused in this mode

    def select(self, v: VehicleBase) -> Reply | None:
        """Selecting the mode (SET_MODE, DO_SET_MODE): a refusal or an answer of its own, or None to
        enter it (PX4 takes every mode disarmed; arming then checks it)."""
        return None

    def arm_denial(self, v: VehicleBase) -> str:
        """Why arming in this mode is refused ("" when it is not): PX4's mode requirements."""
        return f"Arming denied: not in {self.mode.name}" if self.prevents_arming else ""

    def needs_position(self, v: VehicleBase) -> bool:
        """PX4's mode requirement of a global position (mode_req_global_position / local_position):
        without GPS such a mode cannot be armed in, and in flight the GPS failsafe leaves it."""
        return True

    def enter(self, v: VehicleBase, prev: Mode) -> None:
        """Entered from prev (the reference already restarted at the vehicle)."""

    def arm_on_ground(self, v: VehicleBase, x: State) -> None:
        """Armed on the ground in this mode (PX4's Navigator: Takeoff climbs, Mission starts)."""

    def step(self, v: VehicleBase, t: float, x: State, dtn: float) -> None:
        """Every navigator step in this mode (before the reference is shaped): move the goal, change
        phase or mode."""

    def going_down(self, v: VehicleBase) -> bool:
        """Descending to land now (the land detector's LANDING; MPC_LAND_SPEED near the ground)."""
        return False

    def lift_height(self, v: VehicleBase) -> float:
        """The height the mode asks for while the motors idle on the ground (above GROUND_Z_M: lift off)."""
        return v._goal[2]

    def asked_height(self, v: VehicleBase) -> float:
        """The height the mode asks for in flight (at the ground and still: touchdown)."""
        return v.sp.pos_enu_m[2]

    def on_touchdown(self, v: VehicleBase) -> None:
        """The land detector found the vehicle landed in this mode."""
