"""What the vehicle asks of a flight controller (the NFTSM cascade or the PID baseline), and what the
faces read of it; vfc.control.factory makes one for a config and swaps it live (CTL_CONTROLLER)."""

from __future__ import annotations

from typing import Any, Protocol

from vfc.control.setpoint import AttitudeSetpoint, RateSetpoint, Setpoint

Torques = tuple[float, float, float, float]


class Controller(Protocol):
    """Three loops (position -> attitude -> rotor speed) updated every base tick."""

    gains: Any  # the frozen gains it was built with (cascade.Gains or pid.PIDGains)
    # Read by the vehicle's status after each update:
    thrust: float  # collective thrust asked, N
    euler_d: tuple[float, float, float]  # attitude asked (phi_d, theta_d, psi_d), rad
    tau_cmd: Torques  # commanded motor torques, N m
    # The rotor-speed loop both kinds share (handed over on a swap, so the torques continue):
    w_d: Torques  # rotor speed setpoints, rad/s
    w_f: Torques  # filtered w_d, rad/s
    integ: Torques  # int e of each rotor loop, rad
    z: Torques  # observer states, rad/s

    def update(self, x: tuple[float, ...], sp: Setpoint, dt: float) -> Torques:
        """One tick at state x toward sp; the commanded motor torques (before saturation)."""
        ...

    def update_attitude(self, x: tuple[float, ...], att: AttitudeSetpoint, dt: float) -> Torques:
        """One tick at state x toward an attitude and collective thrust, the position loop skipped."""
        ...

    def update_rates(self, x: tuple[float, ...], rsp: RateSetpoint, dt: float) -> Torques:
        """One tick at state x toward body rates and a collective thrust (vfc.control.rate's law)."""
        ...

    def reset(self, x: tuple[float, ...]) -> None:
        """Forget the estimates and start the filters at state x."""
        ...
