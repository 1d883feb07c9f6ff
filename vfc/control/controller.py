"""What the vehicle asks of a flight controller (the NFTSM cascade or the PID baseline), and what the
faces read of it; vfc.control.factory makes one for a config and swaps it live (CTL_CONTROLLER).
`CompiledController` is what both kinds are: a compiled tick over a state vector with named views."""

from __future__ import annotations

from typing import Any, Protocol

import numpy as np

from vfc.control.setpoint import AttitudeSetpoint, RateSetpoint, Setpoint
from vfc.core import layout as L
from vfc.plant.state import EULER, ROTORS, STATE_SIZE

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


def _vec(start: int, n: int, doc: str) -> property:
    """A named slice of the controller state vector, read as a tuple of floats, written from any."""

    def get(self) -> tuple[float, ...]:
        return tuple(self.c[start : start + n].tolist())

    def put(self, v) -> None:
        self.c[start : start + n] = v

    return property(get, put, doc=doc)


class CompiledController:
    """A controller whose tick is one compiled function (`_tick`) over its packed gains and its state
    vector `c` (vfc.core.layout C_*); the attributes the vehicle reads are named views of `c`."""

    _tick: Any  # the compiled tick (a staticmethod): (x, sp, c, g, dt) -> None, writing c
    _att_tick: Any  # the same without the position loop (AttitudeSetpoint in sp's SP_ROLL.. SP_THRUST)
    _rate_tick: Any  # the body-rate law's tick (RateSetpoint in SP_RATE, SP_THRUST)

    def __init__(self, gains: Any, x: tuple[float, ...]) -> None:
        from vfc.core.entry import warm  # (vfc.core.entry imports the controllers)

        warm()
        self.c = np.zeros(L.C_SIZE)
        self._x = np.zeros(STATE_SIZE)
        self._sp = np.zeros(L.SP_SIZE)
        self._sp_of: Setpoint | None = None
        self._asp = np.zeros(L.SP_SIZE)  # the attitude or rate setpoint of the other two ticks
        self.gains = gains
        self.reset(x)

    @property
    def gains(self) -> Any:
        """The frozen gains it was built with; setting them repacks the vector the tick reads."""
        return self._gains

    @gains.setter
    def gains(self, gains: Any) -> None:
        self._gains = gains
        self.g = gains.packed()

    def reset(self, x) -> None:
        """Forget the estimates and start the filters at state x (rotor filters at its rotor speeds)."""
        c = self.c
        c[:] = 0.0
        c[L.C_WF : L.C_WF + 4] = x[ROTORS]
        c[L.C_WD : L.C_WD + 4] = x[ROTORS]
        c[L.C_EULER_D : L.C_EULER_D + 3] = x[EULER]
        self._reset_own(x)

    def _reset_own(self, x) -> None:
        raise NotImplementedError

    def update(self, x, sp: Setpoint, dt: float) -> Torques:
        """One tick at state x toward sp; the commanded motor torques (before saturation)."""
        if sp is not self._sp_of:
            L.pack_setpoint(self._sp, sp)
            self._sp_of = sp
        xa = self._x
        xa[:] = x
        self._tick(xa, self._sp, self.c, self.g, dt)
        return self.tau_cmd  # type: ignore[return-value]

    def update_attitude(self, x, att: AttitudeSetpoint, dt: float) -> Torques:
        """One tick toward an attitude and collective thrust, the position loop skipped."""
        a = self._asp
        L.pack_inner(a, att)
        xa = self._x
        xa[:] = x
        self._att_tick(xa, a, self.c, self.g, dt)
        return self.tau_cmd  # type: ignore[return-value]

    def update_rates(self, x, rsp: RateSetpoint, dt: float) -> Torques:
        """One tick of the body-rate law (vfc.control.rate) toward body rates and a collective thrust."""
        a = self._asp
        L.pack_inner(a, rsp)
        xa = self._x
        xa[:] = x
        self._rate_tick(xa, a, self.c, self.g, dt)
        return self.tau_cmd  # type: ignore[return-value]

    @property
    def thrust(self) -> float:
        """Collective thrust asked, N."""
        return float(self.c[L.C_THRUST])

    @thrust.setter
    def thrust(self, v: float) -> None:
        self.c[L.C_THRUST] = v

    euler_d = _vec(L.C_EULER_D, 3, "attitude asked (phi_d, theta_d, psi_d), rad")
    torque_d = _vec(L.C_TORQUE_D, 3, "tau_a asked of the allocation, N m")
    w_d = _vec(L.C_WD, 4, "rotor speed setpoints, rad/s")
    tau_cmd = _vec(L.C_TAU, 4, "commanded motor torques, N m")
    w_f = _vec(L.C_WF, 4, "filtered w_d, rad/s")
    integ = _vec(L.C_INTEG, 4, "int e of each rotor loop, rad")
    z = _vec(L.C_Z, 4, "observer states, rad/s")
    d1 = _vec(L.C_D1, 3, "NFTSM: d_hat_1, m/s^2")
    d2 = _vec(L.C_D2, 3, "NFTSM: d_hat_2, rad/s^2")
