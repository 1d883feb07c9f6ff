"""MAV_CMD numbers (MAVLink common.xml), the one table of them: vfc's command and mission services and
the `ground` client (through ground.mav) name commands from here."""

from __future__ import annotations

import enum


class MavCmd(enum.IntEnum):
    NAV_WAYPOINT = 16
    NAV_RETURN_TO_LAUNCH = 20
    NAV_LAND = 21
    NAV_TAKEOFF = 22
    DO_ORBIT = 34
    DO_SET_MODE = 176
    DO_CHANGE_SPEED = 178
    DO_REPOSITION = 192
    MISSION_START = 300
    COMPONENT_ARM_DISARM = 400
    GET_HOME_POSITION = 410
    INJECT_FAILURE = 420
    GET_MESSAGE_INTERVAL = 510
    SET_MESSAGE_INTERVAL = 511
    REQUEST_MESSAGE = 512
    REQUEST_AUTOPILOT_CAPABILITIES = 520
    NAV_FENCE_POLYGON_VERTEX_INCLUSION = 5001
    NAV_FENCE_POLYGON_VERTEX_EXCLUSION = 5002
    NAV_FENCE_CIRCLE_INCLUSION = 5003
    NAV_FENCE_CIRCLE_EXCLUSION = 5004
    USER_1 = 31010  # vfc: force pulse
    USER_2 = 31011  # vfc: body torque pulse
    USER_3 = 31012  # vfc: rotor torque


FIRST_DO = 176  # MAV_CMD numbers from here on are DO_ commands (not navigation items)
FORCE_ARM, FORCE_DISARM = 2989.0, 21196.0  # COMPONENT_ARM_DISARM param2 magic numbers (PX4)
FAILURE_UNIT_GPS, FAILURE_UNIT_MOTOR = 4, 101  # INJECT_FAILURE param1
ORBIT_YAW_UNCHANGED = 5  # DO_ORBIT param3 ORBIT_YAW_BEHAVIOUR_UNCHANGED (0..4: vfc.choices.OrbitYaw)
