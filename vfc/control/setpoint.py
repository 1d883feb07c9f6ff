"""What the position loop is asked to follow (world ENU, SI)."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True, slots=True)
class Setpoint:
    """Desired position with optional feed-forward; every source (config, MAVLink, Zenoh) makes one."""

    pos_enu_m: tuple[float, float, float]  # P_d, world ENU, m
    yaw_rad: float = 0.0  # psi_d, ENU (from east, CCW), rad
    vel_enu_mps: tuple[float, float, float] = (0.0, 0.0, 0.0)  # P_d', m/s
    acc_enu_mps2: tuple[float, float, float] = (0.0, 0.0, 0.0)  # P_d'', m/s^2
