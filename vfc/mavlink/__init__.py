"""The autopilot face: MAVLink links, heartbeat, telemetry streams, commands, parameters, missions and
offboard setpoints, with a PX4 identity. NED/FRD frames, degE7, mm and cdeg exist only in this package;
the vehicle behind it speaks SI, ENU/FLU. pymavlink is imported only through `vfc.mavlink.pymav`.
"""
