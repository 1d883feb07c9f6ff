"""The one place that picks the controller a config asks for (`control.controller`)."""

from __future__ import annotations

from vfc.config import Config
from vfc.control.cascade import Cascade, Gains
from vfc.control.pid import PIDCascade


def make_controller(cfg: Config, x: tuple[float, ...]) -> Cascade | PIDCascade:
    """The paper's NFTSM/DOB-SMC cascade, or the PX4-like PID baseline, started at state x."""
    if cfg.control.controller == "pid":
        return PIDCascade.from_config(cfg, x)
    return Cascade(Gains.from_config(cfg), x)
