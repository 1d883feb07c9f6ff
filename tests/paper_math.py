"""The paper's kinematics written out independently of vfc, for the tests to check vfc against."""

import math

import numpy as np


def paper_R(phi: float, theta: float, psi: float) -> np.ndarray:
    """The rotation matrix B -> E exactly as printed in the paper."""
    s, c = math.sin, math.cos
    return np.array(
        [
            [c(theta) * c(psi), s(phi) * s(theta) * c(psi) - c(phi) * s(psi),
             c(phi) * s(theta) * c(psi) + s(phi) * s(psi)],
            [c(theta) * s(psi), s(phi) * s(theta) * s(psi) + c(phi) * c(psi),
             c(phi) * s(theta) * s(psi) - s(phi) * c(psi)],
            [-s(theta), s(phi) * c(theta), c(phi) * c(theta)],
        ]
    )  # fmt: skip


def euler_W(phi: float, theta: float) -> np.ndarray:
    """ZYX Euler kinematics Phi' = W(Phi) Omega (Omega in the body frame)."""
    s, c, t = math.sin, math.cos, math.tan
    return np.array(
        [
            [1.0, s(phi) * t(theta), c(phi) * t(theta)],
            [0.0, c(phi), -s(phi)],
            [0.0, s(phi) / c(theta), c(phi) / c(theta)],
        ]
    )
