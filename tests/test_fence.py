"""Geofence zones: PX4's rule (outside every exclusion, inside one inclusion if any) and the geometry."""

from __future__ import annotations

from vfc.fence import FenceZone, allowed, inside_polygon

L_SHAPE = ((0.0, 0.0), (10.0, 0.0), (10.0, 4.0), (4.0, 4.0), (4.0, 10.0), (0.0, 10.0))  # concave


def test_point_in_a_concave_polygon() -> None:
    assert inside_polygon(L_SHAPE, 2.0, 8.0) and inside_polygon(L_SHAPE, 8.0, 2.0)
    assert not inside_polygon(L_SHAPE, 8.0, 8.0)  # in the notch
    assert not inside_polygon(L_SHAPE, -1.0, 5.0) and not inside_polygon(L_SHAPE, 5.0, 11.0)


def test_no_zone_allows_everything() -> None:
    assert allowed((), 1e4, -1e4)


def test_inside_any_one_inclusion_and_outside_every_exclusion() -> None:
    a = FenceZone(True, vertices=L_SHAPE)
    b = FenceZone(True, center=(30.0, 0.0), radius_m=5.0)
    hole = FenceZone(False, center=(2.0, 2.0), radius_m=1.0)
    zones = (a, b, hole)
    assert allowed(zones, 8.0, 2.0)  # in a only
    assert allowed(zones, 32.0, 1.0)  # in b only
    assert not allowed(zones, 20.0, 0.0)  # in neither inclusion
    assert not allowed(zones, 2.2, 2.1)  # in a, but in the exclusion
    assert not allowed((hole,), 2.0, 2.0) and allowed((hole,), 5.0, 5.0)  # only an exclusion


def test_the_vehicle_refuses_setpoints_and_takeoff_past_uploaded_zones() -> None:
    from vfc import config
    from vfc.flight_types import OffboardTarget
    from vfc.vehicle import Vehicle

    v = Vehicle(config.load("configs/consistent.toml"))
    assert v.set_fence((FenceZone(True, center=(0.0, 0.0), radius_m=8.0),)).ok
    assert not v.offboard_setpoint(OffboardTarget(pos_enu_m=(9.0, 0.0, 2.0))).ok
    assert v.offboard_setpoint(OffboardTarget(pos_enu_m=(5.0, 5.0, 2.0))).ok
    assert v.set_fence((FenceZone(False, center=(0.0, 0.0), radius_m=3.0),)).ok  # home excluded
    assert v.arm().ok
    assert "geofence" in v.takeoff(2.0).text
    assert not v.set_fence((FenceZone(True, vertices=((0.0, 0.0), (1.0, 1.0))),)).ok  # degenerate
    assert not v.set_fence((FenceZone(True, center=(float("nan"), 0.0), radius_m=3.0),)).ok
    assert len(v.fence) == 1 and not v.fence[0].inclusion  # a refused fence keeps the old one
