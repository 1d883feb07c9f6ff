"""Geofence zones uploaded by a ground station (mission type FENCE), as PX4 checks them: a point is
allowed when it is outside every exclusion zone and, if there is any inclusion zone, inside at least one.

Zones are in world ENU metres about home (polygons by their vertices, circles by centre and radius);
heights are the parameter fence's (GF_MAX_VER_DIST). Pure functions and a value type, nothing else.
"""

from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass(frozen=True, slots=True)
class FenceZone:
    """A polygon (three or more vertices) or a circle (radius > 0), to stay inside of or out of."""

    inclusion: bool
    vertices: tuple[tuple[float, float], ...] = ()  # world ENU (x east, y north), m
    center: tuple[float, float] = (0.0, 0.0)  # a circle's centre, world ENU, m
    radius_m: float = 0.0  # > 0 for a circle

    def contains(self, x: float, y: float) -> bool:
        if self.radius_m > 0.0:
            return math.hypot(x - self.center[0], y - self.center[1]) <= self.radius_m
        return inside_polygon(self.vertices, x, y)


def inside_polygon(vertices: tuple[tuple[float, float], ...], x: float, y: float) -> bool:
    """Even-odd ray casting: True when (x, y) is inside the closed polygon."""
    inside = False
    n = len(vertices)
    for i in range(n):
        xi, yi = vertices[i]
        xj, yj = vertices[i - 1]
        if (yi > y) != (yj > y) and x < (xj - xi) * (y - yi) / (yj - yi) + xi:
            inside = not inside
    return inside


def allowed(zones: tuple[FenceZone, ...], x: float, y: float) -> bool:
    """PX4's rule: outside all exclusion zones, and inside one inclusion zone if any exists."""
    any_inclusion = False
    inside_inclusion = False
    for z in zones:
        if z.inclusion:
            any_inclusion = True
            if not inside_inclusion and z.contains(x, y):
                inside_inclusion = True
        elif z.contains(x, y):
            return False
    return inside_inclusion or not any_inclusion
