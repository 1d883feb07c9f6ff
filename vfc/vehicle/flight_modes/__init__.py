"""The flight modes the vehicle flies, one file each (vfc.vehicle.flight_modes.base says what a mode
is). To add a mode: a Mode member (vfc.flight_types), a FlightMode subclass in a file here, its class in
MODE_TYPES below, and its wire encoding in vfc.mavlink.convert.VFC_MODES (docs/architecture.md)."""

from __future__ import annotations

from vfc.flight_types import Mode
from vfc.vehicle.flight_modes.altitude import AltitudeMode
from vfc.vehicle.flight_modes.base import FlightMode
from vfc.vehicle.flight_modes.hold import HoldMode
from vfc.vehicle.flight_modes.land import LandMode
from vfc.vehicle.flight_modes.mission import MissionMode
from vfc.vehicle.flight_modes.offboard import OffboardMode
from vfc.vehicle.flight_modes.orbit import OrbitMode
from vfc.vehicle.flight_modes.position import PositionMode
from vfc.vehicle.flight_modes.rtl import RtlMode
from vfc.vehicle.flight_modes.stabilized import StabilizedMode
from vfc.vehicle.flight_modes.takeoff import TakeoffMode

MODE_TYPES: tuple[type[FlightMode], ...] = (
    HoldMode,
    TakeoffMode,
    MissionMode,
    RtlMode,
    LandMode,
    OffboardMode,
    OrbitMode,
    PositionMode,
    AltitudeMode,
    StabilizedMode,
)


def build_modes() -> dict[Mode, FlightMode]:
    """One instance of each mode, for one vehicle (a mode may keep state of its own)."""
    return {cls.mode: cls() for cls in MODE_TYPES}


__all__ = ["MODE_TYPES", "FlightMode", "build_modes"]
