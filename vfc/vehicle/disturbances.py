"""Disturbances and injected failures: pulses of force, torque and rotor torque held over simulated time
(the scenario's pulse, MAV_CMD_USER_1/2/3, the Zenoh disturb keys), failed motors and GPS loss."""

from __future__ import annotations

import math
from dataclasses import dataclass

from vfc.flight_types import ACCEPTED, Reply, Severity
from vfc.numeric import finite
from vfc.plant.state import Disturbance
from vfc.scenario import Scenario
from vfc.vehicle.base import VehicleBase, deny

MAX_FORCE_N = 1e3  # |F| of a force pulse
MAX_TORQUE_NM = 10.0  # |T| of a torque pulse, |d_i| of a rotor torque
MAX_PULSE_S = 1e3  # longest pulse
NEVER_K = 1 << 62  # "no change due" as a tick number


@dataclass(frozen=True, slots=True)
class Pulse:
    """A disturbance held on over [start_s, end_s) of simulated time."""

    start_s: float
    end_s: float
    force_enu_n: tuple[float, float, float] = (0.0, 0.0, 0.0)
    torque_body_nm: tuple[float, float, float] = (0.0, 0.0, 0.0)
    rotor_torque_nm: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0)
    rotor: bool = False  # a rotor torque disturbance (a newer one replaces it)

    @classmethod
    def of_scenario(cls, scn: Scenario) -> Pulse:
        """The scenario's pulse (vfc.scenario: the window and the inputs `vfc sim` applies)."""
        d = scn.pulse
        return cls(scn.pulse_start_s, scn.pulse_end_s, d.force_enu_n, d.torque_body_nm, d.rotor_torque_nm)


class Schedule:
    """The pulses in force or still to come, and the first tick at which the sum may change."""

    def __init__(self) -> None:
        self.pulses: list[Pulse] = []
        self.next_k = 0  # tick of the next possible change (the vehicle re-applies from there)

    def add(self, p: Pulse, k: int) -> None:
        if p.rotor:
            self.pulses = [q for q in self.pulses if not q.rotor]
        self.pulses.append(p)
        self.next_k = k

    def update(self, k: int, dt: float, wind: tuple[float, float, float]) -> Disturbance:
        """The pulses active at t = k dt (same comparisons as vfc.sim) summed; finds the next change."""
        t = k * dt
        self.pulses = [p for p in self.pulses if t < p.end_s]
        active = [p for p in self.pulses if p.start_s <= t]
        if len(active) == 1:
            p = active[0]
            d = Disturbance(p.force_enu_n, p.torque_body_nm, p.rotor_torque_nm, wind)
        else:
            f = [0.0, 0.0, 0.0]
            tq = [0.0, 0.0, 0.0]
            rt = [0.0, 0.0, 0.0, 0.0]
            for p in active:
                for i in range(3):
                    f[i] += p.force_enu_n[i]
                    tq[i] += p.torque_body_nm[i]
                for i in range(4):
                    rt[i] += p.rotor_torque_nm[i]
            d = Disturbance(tuple(f), tuple(tq), tuple(rt), wind)  # type: ignore[arg-type]
        bounds = [b for p in self.pulses for b in (p.start_s, p.end_s) if b > t and math.isfinite(b)]
        if not bounds:
            self.next_k = NEVER_K
        else:
            # Land two ticks early, then compare exactly tick by tick (float k*dt never misses a boundary).
            self.next_k = max(k + 1, int(min(bounds) / dt) - 1)
        return d


class Disturbances(VehicleBase):
    """The vehicle's commands that inject disturbances and failures."""

    def _add_pulse(self, p: Pulse) -> None:
        self._schedule.add(p, self.k)

    def force_pulse(self, force_enu_n: tuple[float, float, float], duration_s: float) -> Reply:
        """A force on the body's centre, world ENU, N, for duration_s from now (scenario.pulse_f*)."""
        return self._timed("force", "force_enu_n", force_enu_n, MAX_FORCE_N, "|F| <= 1000 N", duration_s)

    def torque_pulse(self, torque_body_nm: tuple[float, float, float], duration_s: float) -> Reply:
        """A torque about the body axes (FLU), N m, for duration_s from now (scenario.pulse_t*)."""
        return self._timed(
            "torque", "torque_body_nm", torque_body_nm, MAX_TORQUE_NM, "|T| <= 10 N m", duration_s
        )

    def _timed(
        self, what: str, field: str, vec: tuple[float, ...], limit: float, bound: str, duration_s: float
    ) -> Reply:
        """A force or torque pulse of duration_s from now, checked: finite, |vec| <= limit."""
        if not finite(*vec, duration_s) or max(map(abs, vec)) > limit:
            return deny(f"{what} pulse: {what} must be finite, {bound}")
        if not 0.0 < duration_s <= MAX_PULSE_S:
            return deny(f"{what} pulse: duration must be in (0, 1000] s")
        self._add_pulse(Pulse(self.t, self.t + duration_s, **{field: tuple(vec)}))  # type: ignore[arg-type]
        self._notice(Severity.INFO, f"Disturbance: {what} pulse {duration_s:g} s")
        return ACCEPTED

    def rotor_torque(self, d_nm: tuple[float, float, float, float], duration_s: float) -> Reply:
        """Torque d_i on each rotor, N m (scenario.pulse_rotor), for duration_s (0: until replaced)."""
        if not finite(*d_nm, duration_s) or max(map(abs, d_nm)) > MAX_TORQUE_NM:
            return deny("rotor torque: values must be finite, |d| <= 10 N m")
        if not 0.0 <= duration_s <= MAX_PULSE_S:
            return deny("rotor torque: duration must be in [0, 1000] s (0: steady)")
        end = self.t + duration_s if duration_s > 0.0 else math.inf
        self._add_pulse(Pulse(self.t, end, rotor_torque_nm=tuple(d_nm), rotor=True))  # type: ignore[arg-type]
        self._notice(Severity.INFO, "Disturbance: rotor torque " + ("cleared" if not any(d_nm) else "set"))
        return ACCEPTED

    def fail_motor(self, motor: int, failed: bool) -> Reply:
        """Motor failure: motor 1..4 (0: all) produces no torque until restored."""
        if motor not in range(5):
            return deny(f"motor {motor}: must be 1..4 or 0 for all")
        for i in range(4):
            if motor in (0, i + 1):
                self._failed[i] = failed
        self._any_failed = any(self._failed)
        self._core.set_failed(self._failed)
        self._status = None
        self._notice(
            Severity.WARNING, f"Failure injected: motor {motor or 'all'} {'off' if failed else 'ok'}"
        )
        return ACCEPTED

    def fail_gps(self, failed: bool) -> Reply:
        """GPS off (or back): no fix; in flight, after GPS_LOSS_S without it, a mode that needs a position
        falls back (vfc.vehicle.navigator: Position to Altitude, the others to Land)."""
        if failed and not self.gps_failed:
            self._gps_off_t = self.t
        self.gps_failed = failed
        self._status = None
        self._notice(Severity.WARNING, f"Failure injected: GPS {'off' if failed else 'ok'}")
        return ACCEPTED
