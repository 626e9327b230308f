"""PID baseline on U^2 (the actuation force is linear in U^2), with anti-windup by clamping the integral."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from pydantic import Field

from ...model import ModelParameters
from ...validated import Strict
from .base import ControlInput, Controller, ControllerSpec

if TYPE_CHECKING:
    from ..stability import LinearSignals

__all__ = ["PID", "SPEC", "PidGains"]


class PidGains(Strict):
    """PID gains on U^2 (the actuation force is linear in U^2)."""

    kp: float = Field(description="kV^2 per m of error")
    ki: float = Field(description="kV^2 per m s")
    kd: float = Field(0.0, description="kV^2 per m/s")


class PID(Controller):
    """``U^2 = kp e + ki int e + kd e'`` with ``e = x_r - x`` (kV^2 per m, m s, m/s)."""

    name = "pid"
    linear_states = 1

    def __init__(self, kp: float, ki: float, kd: float, u_max_kv: float, Ts: float) -> None:
        super().__init__(u_max_kv, Ts)
        self.kp, self.ki, self.kd = kp, ki, kd
        self.integral = 0.0

    def reset(self) -> None:
        super().reset()
        self.integral = 0.0

    def u_squared(self, s: ControlInput) -> float:
        e = s.x_r - s.x
        de = s.v_r - s.v
        self.last_delta = e
        u2 = self.kp * e + self.ki * (self.integral + e * self.Ts) + self.kd * de
        if 0.0 <= u2 <= self.u_max**2:  # integrate only while not saturated (anti-windup)
            self.integral += e * self.Ts
        return u2

    def linearized(self, s: LinearSignals) -> tuple[np.ndarray, np.ndarray]:
        """The PID at rest (x_r = 0), its integral its one state (the anti-windup idle inside the limits)."""
        (integral,) = s.own
        e = -s.x
        integral_next = integral + e * self.Ts
        return self.kp * e + self.ki * integral_next - self.kd * s.v, integral_next[None, :]


def _build(model: ModelParameters, g: PidGains, u_max_kv: float, Ts: float) -> PID:
    return PID(g.kp, g.ki, g.kd, u_max_kv, Ts)


SPEC = ControllerSpec("pid", "PID on U^2 (the paper's remark i baseline)", _build, PidGains, tunable=("kp", "ki"))
