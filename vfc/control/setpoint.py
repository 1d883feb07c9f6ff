"""What the controller is asked to follow (world ENU, body FLU, SI): a position with its feed-forward
(the position loop), an attitude with a collective thrust (the loops below it), or body rates with a
collective thrust (the rate law of vfc.control.rate, then allocation and rotor loop)."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True, slots=True)
class Setpoint:
    """Desired position with optional feed-forward; every source (config, MAVLink, Zenoh) makes one."""

    pos_enu_m: tuple[float, float, float]  # P_d, world ENU, m
    yaw_rad: float = 0.0  # psi_d, ENU (from east, CCW), rad
    vel_enu_mps: tuple[float, float, float] = (0.0, 0.0, 0.0)  # P_d', m/s
    acc_enu_mps2: tuple[float, float, float] = (0.0, 0.0, 0.0)  # P_d'', m/s^2

    @property
    def moving(self) -> bool:
        """True when it has any velocity or acceleration feed-forward."""
        return self.vel_enu_mps != (0.0, 0.0, 0.0) or self.acc_enu_mps2 != (0.0, 0.0, 0.0)


@dataclass(frozen=True, slots=True)
class AttitudeSetpoint:
    """Attitude and collective thrust asked directly, without the position loop (the manual modes,
    SET_ATTITUDE_TARGET): the controller's `update_attitude` follows it."""

    euler_rad: tuple[float, float, float]  # (phi_d, theta_d, psi_d): roll, pitch about FLU, yaw ENU, rad
    thrust_n: float  # T, the collective thrust, N


@dataclass(frozen=True, slots=True)
class RateSetpoint:
    """Body rates and collective thrust asked directly (SET_ATTITUDE_TARGET with the attitude ignored):
    the controller's `update_rates` follows it with the rate law of vfc.control.rate."""

    rate_body_rads: tuple[float, float, float]  # (p, q, r) asked about body FLU, rad/s
    thrust_n: float  # T, the collective thrust, N
