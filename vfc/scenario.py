"""The paper's scenario as inputs over simulated time: initial state, setpoint, pulse disturbance."""

from __future__ import annotations

from dataclasses import dataclass

from vfc.config import Config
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
        )

    def disturbance_at(self, t: float) -> Disturbance:
        return self.pulse if self.pulse_start_s <= t < self.pulse_end_s else self.calm
