"""The ground side's small exception hierarchy: every failure a flight can meet is a GroundError, and the
CLI prints it as one line and exits non-zero."""

from __future__ import annotations


class GroundError(Exception):
    """Base of every error the ground tools raise on purpose."""


class LinkError(GroundError):
    """No vehicle on the link, or the link went silent."""


class Timeout(GroundError):
    """A bounded wait ran out (vehicle time where the vehicle gives it)."""


class CommandRejected(GroundError):
    """The vehicle answered a command with something other than ACCEPTED."""

    def __init__(self, command: str, result: str, text: str = "") -> None:
        self.command = command
        self.result = result
        self.text = text
        super().__init__(f"{command} rejected: {result}" + (f" ({text})" if text else ""))


class FlightError(GroundError):
    """The vehicle left the state the flight needs (disarmed, mode changed by a failsafe, ...)."""


class MissionError(GroundError):
    """A mission transfer failed or a mission file could not be read."""


class FileFormatError(GroundError):
    """An input file (mission, waypoint CSV, recording) is not what it claims to be."""
