"""The controllers' attitude entry (`update_attitude`: the position loop skipped, the attitude loop,
allocation and rotor loop toward an attitude and a collective thrust), in closed loop with the plant:
what the manual modes and SET_ATTITUDE_TARGET fly. Simulated time only."""

from __future__ import annotations

from pathlib import Path

import pytest

from vfc import config
from vfc.control.factory import make_controller
from vfc.control.setpoint import AttitudeSetpoint
from vfc.plant.dynamics import Plant, PlantParams
from vfc.plant.state import PITCH, ROLL, VZ, YAW, State

ROOT = Path(__file__).resolve().parents[1]
CONSISTENT = config.load(ROOT / "configs" / "consistent.toml")


def _hover(cfg: config.Config) -> Plant:
    p = PlantParams.from_config(cfg)
    w = p.hover_speed()
    return Plant(p, State((0.0, 0.0, 20.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (w, w, w, w)))


@pytest.mark.parametrize("kind", ["nftsm", "pid"])
def test_a_roll_and_yaw_step_at_hover_thrust_is_tracked(kind):
    cfg = config.with_value(CONSISTENT, "CTL_CONTROLLER", kind)
    plant = _hover(cfg)
    ctrl = make_controller(cfg, plant.x)
    dt = cfg.sim.dt
    hover_n = plant.params.mass * plant.params.gravity
    level = AttitudeSetpoint((0.0, 0.0, 0.0), hover_n)
    for _ in range(500):  # 0.5 s level at hover thrust: it stays level and nearly still
        plant.step(ctrl.update_attitude(plant.x, level, dt), dt)
    assert max(abs(plant.x[ROLL]), abs(plant.x[PITCH])) < 1e-3 and abs(plant.x[VZ]) < 0.05
    step = AttitudeSetpoint((0.2, -0.1, 0.3), hover_n)
    for _ in range(3000):
        plant.step(ctrl.update_attitude(plant.x, step, dt), dt)
    x = plant.x
    assert abs(x[ROLL] - 0.2) < 0.01 and abs(x[PITCH] + 0.1) < 0.01 and abs(x[YAW] - 0.3) < 0.01
    assert ctrl.thrust == hover_n and ctrl.euler_d == (0.2, -0.1, 0.3)  # what the status reports
