"""The configuration's choices as Enums, parsed once when a config is loaded (vfc.config). Each is a
StrEnum: its value is the word a config file and `vfc params` use; its position in the class is the
index MAVLink's PARAM protocol sends (so the order of the members is part of the wire format)."""

from __future__ import annotations

import enum


class Kinematics(enum.StrEnum):
    """attitude.kinematics: Phi' = Omega as the paper prints it, or the exact W(Phi) (gap 6)."""

    BODY = "body"
    EULER = "euler"


class LambdaForm(enum.StrEnum):
    """control.lambda_form (CTL_LAMBDA): k1, k2 as printed, or scaled by beta (C1 at e_s, gap 1)."""

    PAPER = "paper"
    SCALED = "scaled"


class AllocationKind(enum.StrEnum):
    """control.allocation (CTL_ALLOC): torque-priority desaturation or a per-rotor clip (gap 8)."""

    PRIORITY = "priority"
    CLIP = "clip"


class ControllerKind(enum.StrEnum):
    """control.controller (CTL_CONTROLLER): the paper's NFTSM cascade or the PX4-style PID baseline."""

    NFTSM = "nftsm"
    PID = "pid"


class OffboardLossAction(enum.StrEnum):
    """flight.offboard_loss_act (COM_OBL_RC_ACT)."""

    HOLD = "hold"
    LAND = "land"


class LinkLossAction(enum.StrEnum):
    """flight.link_loss_act (NAV_DLL_ACT)."""

    OFF = "off"
    HOLD = "hold"
    RTL = "rtl"
    LAND = "land"


class FenceAction(enum.StrEnum):
    """flight.fence_act (GF_ACTION), PX4's values in PX4's order."""

    NONE = "none"
    WARN = "warn"
    HOLD = "hold"
    RTL = "rtl"
    TERMINATE = "terminate"
    LAND = "land"


class OrbitYaw(enum.StrEnum):
    """flight.orbit_yaw (MC_ORBIT_YAW_MOD) and MAV_CMD_DO_ORBIT param3: MAVLink's ORBIT_YAW_BEHAVIOUR, in
    its order (the index is the wire value)."""

    CENTER = "center"  # front to the circle's centre
    INITIAL = "initial"  # hold the heading the orbit was commanded with
    UNCONTROLLED = "uncontrolled"  # no yaw setpoint
    TANGENT = "tangent"  # front along the circle
    RC = "rc"  # the yaw stick (without one: held)
