"""The state the vehicle's parts share (declared once here, set up in vfc.vehicle.core) and the helpers
every part uses: time, notices, refusals."""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import TYPE_CHECKING

from vfc.config import Config
from vfc.control.controller import Controller
from vfc.control.reference import Limits
from vfc.control.setpoint import AttitudeSetpoint, RateSetpoint, Setpoint
from vfc.flight_types import (
    AttitudeTarget,
    Landed,
    MissionItem,
    Mode,
    Motors,
    OffboardTarget,
    Reply,
    Result,
    Severity,
    Sticks,
)
from vfc.plant.dynamics import Plant

if TYPE_CHECKING:
    from vfc import fence
    from vfc.core.live import LiveCore
    from vfc.vehicle.disturbances import Pulse, Schedule
    from vfc.vehicle.flight_modes import FlightMode
    from vfc.vehicle.navigator import Phase
    from vfc.vehicle.status import VehicleStatus

Vec3 = tuple[float, float, float]


def deny(text: str) -> Reply:
    return Reply(Result.DENIED, text)


class VehicleBase:
    """Shared state of the vehicle's parts (navigator, missions, offboard, land detector, disturbances)."""

    cfg: Config
    dt: float
    plant: Plant
    ctrl: Controller
    k: int
    armed: bool
    mode: Mode
    landed: Landed
    motors: Motors
    nonfinite_ticks: int
    notices: list[tuple[Severity, str]]
    reached: list[int]
    mission: tuple[MissionItem, ...]
    fence: tuple[fence.FenceZone, ...]
    mission_index: int
    speed_mps: float
    sp: Setpoint
    # When set, the controller follows it instead of sp (update_attitude, or update_rates for body rates).
    att_sp: AttitudeSetpoint | RateSetpoint | None
    gps_failed: bool
    crashed_at: float | None
    on_config: Callable[[Config], None] | None
    _modes: dict[Mode, FlightMode]  # the modes this vehicle flies (vfc.vehicle.flight_modes)
    # The navigator's reference (shaped toward the goal) and goal.
    _ref: list[float]
    _ref_vel: list[float]
    _ref_acc: Vec3
    _goal: Vec3
    _yaw_ref: float
    _goal_yaw: float
    _phase: Phase
    _hold_until: float | None
    _takeoff_z: float
    _breached: bool
    # Motor torques without the controller (idle, off), the last finite command, the steady wind.
    _idle_tau: tuple[float, float, float, float]
    _off_tau: tuple[float, float, float, float]
    _core: LiveCore  # the compiled flying tick (vfc.core.live)
    _wind: Vec3
    # Failures and disturbances.
    _failed: list[bool]
    _any_failed: bool
    _gps_off_t: float
    _schedule: Schedule
    _scenario: bool
    # Offboard.
    _ob: OffboardTarget | AttitudeTarget | None
    _ob_t: float
    _ob_since: float
    _ob_vel: list[float]
    _ob_fresh: bool
    _off: Vec3
    _off_v: Vec3
    _off_a: Vec3
    # Manual control (vfc.vehicle.manual): the last sticks, their time, the loss failsafe, the gesture.
    _sticks: Sticks | None
    _man_t: float
    _rcl_t: float | None
    _rcl_acted: bool
    _rcl_from: tuple[Mode, Vec3, float] | None  # the mode (goal, goal yaw) the failsafe interrupted
    _gesture_since: dict[str, float]
    # Ground station, arming, the land detector.
    _gcs_t: float | None
    _link_lost: bool
    _arm_t: float
    _flew: bool
    _land_t: float | None
    _still_since: float | None
    _throttled: dict[str, float]
    _status: VehicleStatus | None

    @property
    def t(self) -> float:
        """Simulated time of the current state, s."""
        return self.k * self.dt

    def _notice(self, sev: Severity, text: str, throttle_s: float = 0.0) -> None:
        if throttle_s > 0.0:
            last = self._throttled.get(text, -math.inf)
            if self.t - last < throttle_s:
                return
            self._throttled[text] = self.t
        self.notices.append((sev, text))

    # Implemented by the parts (vfc.vehicle.navigator, .modes, .missions), called across them.
    def _inside(self, p: Vec3) -> bool:
        raise NotImplementedError

    def _enter(self, mode: Mode) -> None:
        raise NotImplementedError

    def _go(self, goal: Vec3, yaw: float | None = None) -> None:
        raise NotImplementedError

    def _start_item(self) -> None:
        raise NotImplementedError

    def _next_item(self) -> None:
        raise NotImplementedError

    def _start_flying(self) -> None:
        raise NotImplementedError

    def _add_pulse(self, p: Pulse) -> None:
        raise NotImplementedError

    def _going_down(self) -> bool:
        raise NotImplementedError

    def disarm(self, force: bool = False, why: str = "") -> Reply:
        raise NotImplementedError

    def takeoff(self, z_m: float | None) -> Reply:
        raise NotImplementedError

    def set_speed(self, speed_mps: float) -> Reply:
        raise NotImplementedError

    def _arrived(self, x: tuple[float, ...], radius: float) -> bool:
        raise NotImplementedError

    def _shape(self, dtn: float) -> None:
        raise NotImplementedError

    def offboard_ready(self) -> bool:
        raise NotImplementedError

    def _limits(self, v_hor: float, v_down: float | None = None) -> Limits:
        raise NotImplementedError

    def _offboard_sp(self, dtn: float) -> None:
        raise NotImplementedError

    def _manual_loss(self, t: float, mode: Mode) -> Mode:
        raise NotImplementedError

    def manual_ok(self) -> bool:
        raise NotImplementedError

    def sticks(self) -> Sticks:
        raise NotImplementedError

    def _offboard_attitude(self, ob: AttitudeTarget) -> None:
        raise NotImplementedError

    def _mission_step(self, t: float, x: tuple[float, ...]) -> None:
        raise NotImplementedError

    def _detect_land(self, mode: Mode, t: float, x: tuple[float, ...]) -> None:
        raise NotImplementedError

    def _settle_landed(self, x: tuple[float, ...]) -> None:
        raise NotImplementedError

    @property
    def current_seq(self) -> int:
        raise NotImplementedError
