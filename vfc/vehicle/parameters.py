"""Parameters acting live: a changed configuration applied from the next tick (plant, wind, gains, the
controller swapped by vfc.control.factory when CTL_CONTROLLER changes, failsafe actions, speeds)."""

from __future__ import annotations

import logging

from vfc import config
from vfc.config import Config
from vfc.control.factory import retune
from vfc.flight_types import ACCEPTED, Reply, Severity
from vfc.plant.dynamics import Plant, PlantParams
from vfc.vehicle.base import VehicleBase, deny

IDLE_SHARE = 0.3  # armed on the ground, the rotors idle at this share of the hover speed
CONTROL_SECTIONS = frozenset({"position", "attitude", "rotor", "control", "pid"})
PLANT_SECTIONS = frozenset({"vehicle", "scenario"})
log = logging.getLogger("vfc.vehicle")


class Parameters(VehicleBase):
    """The configuration the vehicle flies, changed live."""

    def set_config(self, cfg: Config) -> Reply:
        """Apply a changed configuration from the next tick (gains, controller, plant, wind, flight).
        Parameters read at start only are refused, those that change only disarmed are refused armed."""
        old = self.cfg
        changed = config.changed(old, cfg)
        for p in changed:
            if p.live == config.LIVE_START:
                return deny(f"{p.name} is read at start only: set it in the config file")
            if p.live == config.LIVE_DISARMED and self.armed:
                return deny(f"{p.name} can change only while disarmed")
        self.cfg = cfg
        self._status = None
        sections = {p.section for p in changed}
        if sections & PLANT_SECTIONS:
            plant = Plant(PlantParams.from_config(cfg), self.plant.state())
            plant.take_over(self.plant)
            self.plant = plant
            self._set_plant_constants()
            self._schedule.next_k = self.k  # re-apply the disturbance (wind may have changed)
        if sections & (CONTROL_SECTIONS | PLANT_SECTIONS):
            self._swap_controller(cfg, sections, changed)
        if cfg.flight.cruise_speed != old.flight.cruise_speed:
            self.speed_mps = cfg.flight.cruise_speed
        if self.on_config is not None:
            try:
                self.on_config(cfg)  # vfc run --params: saved (applied here whatever happens)
            except OSError as exc:
                log.error("parameters not saved: %s", exc)
                self._notice(Severity.ERROR, f"Parameters not saved: {exc}"[:50])
        return ACCEPTED

    def _swap_controller(self, cfg: Config, sections: set[str], changed: list[config.ParamSpec]) -> None:
        """The factory's controller for cfg: retuned in place, or the other kind (CTL_CONTROLLER)."""
        ctrl = retune(self.ctrl, cfg, self.plant.x)
        kind = cfg.control.controller
        if ctrl is None and sections <= CONTROL_SECTIONS:
            names = ", ".join(p.name for p in changed)
            self._notice(Severity.INFO, f"{names}: stored; the {kind} controller does not use it")
        elif ctrl is not None and ctrl is not self.ctrl:
            self.ctrl = ctrl
            self._notice(Severity.INFO, f"Controller: {kind}")

    def _set_plant_constants(self) -> None:
        p = self.plant.params
        w = IDLE_SHARE * p.hover_speed()
        idle = min(max(p.km * w * w + p.cv * w, p.tau_b), p.tau_h)
        self._idle_tau = (idle, idle, idle, idle)
        off = min(max(0.0, p.tau_b), p.tau_h)
        self._off_tau = (off, off, off, off)
        self._any_failed = any(self._failed)
        s = self.cfg.scenario
        self._wind = (s.wind_x, s.wind_y, s.wind_z)
