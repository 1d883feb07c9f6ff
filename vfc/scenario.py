"""The paper's scenario as inputs over simulated time: initial state, setpoint, pulse disturbance, and
(SCN_SHAPE) the step shaped as the live vehicle shapes an OFFBOARD position step."""

from __future__ import annotations

from dataclasses import dataclass

from vfc.config import Config
from vfc.control.reference import NAV_DIVIDER, Limits, Vec, approach, step_limits
from vfc.control.setpoint import Setpoint
from vfc.plant.dynamics import PlantParams
from vfc.plant.state import Disturbance, State


@dataclass(frozen=True, slots=True)
class Scenario:
    """Initial state, constant setpoint, and the disturbance before/during the pulse."""

    initial: State
    setpoint: Setpoint
    pulse_start_s: float
    pulse_end_s: float
    calm: Disturbance  # steady wind only
    pulse: Disturbance  # wind plus the pulse
    shape: bool = False  # SCN_SHAPE: the step approached by ShapedStep (else asked raw, the paper's)

    @classmethod
    def from_config(cls, cfg: Config) -> Scenario:
        s = cfg.scenario
        w_h = PlantParams.from_config(cfg).hover_speed()
        # The paper gives no initial rotor speed: start at hover speed (on the ground, if z0 = 0).
        initial = State(
            (s.x0, s.y0, s.z0), (0.0, 0.0, 0.0), (0.0, 0.0, s.yaw0), (0.0, 0.0, 0.0), (w_h, w_h, w_h, w_h)
        )
        wind = (s.wind_x, s.wind_y, s.wind_z)
        pulse = Disturbance(
            (s.pulse_fx, s.pulse_fy, s.pulse_fz),
            (s.pulse_tx, s.pulse_ty, s.pulse_tz),
            (s.pulse_rotor,) * 4,
            wind,
        )  # type: ignore[arg-type]
        return cls(
            initial,
            Setpoint((s.x_d, s.y_d, s.z_d), s.yaw_d),
            s.pulse_time,
            s.pulse_time + s.pulse_duration,
            Disturbance(wind_enu_mps=wind),
            pulse,
            s.shape,
        )



# The live vehicle's land detector (vfc.vehicle.land_detector takes them from here) starts a vehicle at or
# below LANDED_Z_M on the ground and calls it airborne past AIRBORNE_Z_M; its navigator runs every
# NAV_DIVIDER base ticks.
LANDED_Z_M = 0.05
AIRBORNE_Z_M = 0.3


class ShapedStep:
    """The scenario's step as the live vehicle flies an OFFBOARD position setpoint with NAV_SP_SHAPE:
    the reference starts where the vehicle starts, is kept as an offset from the goal and approached
    (vfc.control.reference.approach) once a navigator tick, NAV_DIVIDER base ticks of dt; the
    horizontal reference waits at the vehicle until it is airborne (from the ground: past AIRBORNE_Z_M).
    `nav` gives the navigator's setpoint; the position law follows it every base tick along its
    feed-forward (vfc.core.entry._follow). The same arithmetic as Vehicle._offboard_shaped, value for
    value."""

    __slots__ = ("airborne", "dtn", "goal", "lim", "off", "off_a", "off_v", "ref", "yaw")

    def __init__(self, start: Vec, goal: Vec, yaw: float, lim: Limits, dtn: float) -> None:
        self.goal, self.yaw, self.lim, self.dtn = goal, yaw, lim, dtn
        self.ref = start
        self.off = (start[0] - goal[0], start[1] - goal[1], start[2] - goal[2])
        self.off_v = self.off_a = (0.0, 0.0, 0.0)
        self.airborne = start[2] > LANDED_Z_M

    @classmethod
    def from_config(cls, cfg: Config) -> ShapedStep:
        s = cfg.scenario
        dtn = NAV_DIVIDER * cfg.sim.dt
        return cls((s.x0, s.y0, s.z0), (s.x_d, s.y_d, s.z_d), s.yaw_d, step_limits(cfg.flight), dtn)

    @property
    def settled(self) -> bool:
        """At the goal, still, not accelerating, airborne: every later `nav` gives the same setpoint."""
        zero = (0.0, 0.0, 0.0)
        return self.airborne and self.off == zero and self.off_v == zero and self.off_a == zero

    def nav(self, z: float) -> tuple[Vec, Vec, Vec]:
        """One navigator tick with the vehicle at height z (m): the reference (m), its velocity (m/s) and
        acceleration (m/s^2) fed forward, world ENU."""
        g, r = self.goal, self.ref
        off, offv, offa = approach(self.off, self.off_v, self.off_a, self.lim, self.dtn)
        if not self.airborne:  # the goal does not move: its velocity and acceleration are zero
            off = (r[0] - g[0], r[1] - g[1], off[2])
            offv, offa = (-0.0, -0.0, offv[2]), (-0.0, -0.0, offa[2])
        self.off, self.off_v, self.off_a = off, offv, offa
        ref = (g[0] + off[0], g[1] + off[1], g[2] + off[2])
        vel = (0.0 + offv[0], 0.0 + offv[1], 0.0 + offv[2])
        acc = (0.0 + offa[0], 0.0 + offa[1], 0.0 + offa[2])
        self.ref = ref
        if not self.airborne and z > AIRBORNE_Z_M:  # the land detector, after the setpoint
            self.airborne = True
        return ref, vel, acc

    def setpoint(self, z: float) -> Setpoint:
        ref, vel, acc = self.nav(z)
        return Setpoint(ref, self.yaw, vel, acc)
