"""Backend ``sim``: a simulated rig, DAC -> amplifier -> DEA plant (eq. 4 per axis) -> laser sensor -> ADC.

Every stage works at the sampling time Ts, so the voltage the plant sees is constant over each sample
and is reported as ``Reading.u``: a recorded run can be replayed through the model exactly.
"""

from __future__ import annotations

import math
from typing import ClassVar

import numpy as np

from ..config import CaseConfig
from ..plant import PlantArrays, Stepper
from ..sections import Converter, Unmodeled
from .base import Channel, Reading, Rig

__all__ = ["Amplifier", "LaserSensor", "SimRig", "open_sim_rig", "plant_arrays", "quantize"]

_NOISE_BLOCK = 4096


def quantize(v: np.ndarray, conv: Converter, *, toward_zero: bool = False) -> np.ndarray:
    """Analog values (V) to the converter's codes, saturating at its range; nearest code, or the code
    nearer zero with ``toward_zero`` (so the output never exceeds the request in magnitude)."""
    lo, hi = conv.range_v
    lsb = (hi - lo) / 2**conv.bits
    steps = (np.asarray(v) - lo) / lsb
    if toward_zero:
        steps = np.where(np.asarray(v) >= 0, np.floor(steps + 1e-9), np.ceil(steps - 1e-9))
    code = np.minimum(np.maximum(np.round(steps), 0.0), 2**conv.bits - 1.0)
    return lo + code * lsb


class Amplifier:
    """High-voltage amplifier: gain, first-order bandwidth, slew-rate limit and output clamp, per sample."""

    def __init__(self, n: int, gain: float, limit_kv: float, bandwidth_hz: float, slew_kv_s: float, Ts: float):
        self.gain_kv_per_v = gain / 1000.0
        self.limit = limit_kv
        self.alpha = 1.0 - math.exp(-2 * math.pi * bandwidth_hz * Ts)
        self.max_step = slew_kv_s * Ts
        self.out = np.zeros(n)

    def reset(self) -> None:
        self.out[:] = 0.0

    def step(self, v_in: np.ndarray) -> np.ndarray:
        target = v_in * self.gain_kv_per_v
        delta = np.minimum(np.maximum(self.alpha * (target - self.out), -self.max_step), self.max_step)
        self.out = np.minimum(np.maximum(self.out + delta, -self.limit), self.limit)
        return self.out


class LaserSensor:
    """Displacement sensor: optional first-order lag, Gaussian noise, analog scaling, ADC, range flag."""

    def __init__(self, case: CaseConfig, lag_s: np.ndarray, rng: np.random.Generator):
        s, Ts = case.rig.sensor, case.rig.Ts
        self.r_lo, self.r_hi = s.range_m
        self.a_lo, self.a_hi = s.analog_range_v
        self.adc = case.rig.adc
        self.noise_std = case.plant.sensor.noise_std
        self.beta = np.where(lag_s > 0, 1.0 - np.exp(-Ts / np.maximum(lag_s, 1e-300)), 1.0)
        self.rng = rng
        self.n = len(lag_s)
        self.filtered = np.zeros(self.n)
        self._noise = np.zeros((0, self.n))
        self._i = 0

    def reset(self) -> None:
        self.filtered[:] = 0.0

    def _next_noise(self) -> np.ndarray:
        if self._i >= len(self._noise):
            self._noise = self.rng.normal(0.0, 1.0, (_NOISE_BLOCK, self.n)) * self.noise_std
            self._i = 0
        self._i += 1
        return self._noise[self._i - 1]

    def read(self, x_true: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        self.filtered += self.beta * (x_true - self.filtered)
        x = self.filtered + self._next_noise()
        in_range = (x >= self.r_lo) & (x <= self.r_hi)
        volts = self.a_lo + (x - self.r_lo) * (self.a_hi - self.a_lo) / (self.r_hi - self.r_lo)
        volts = quantize(np.minimum(np.maximum(volts, self.a_lo), self.a_hi), self.adc)
        x_meas = self.r_lo + (volts - self.a_lo) * (self.r_hi - self.r_lo) / (self.a_hi - self.a_lo)
        return x_meas, in_range


def plant_arrays(case: CaseConfig) -> PlantArrays:
    """The simulated actuator: the config's models, its cross-coupling and, for profile lab, the effects."""
    lab = case.plant.profile == "lab"
    eff = [case.plant.lab.get(a.name, Unmodeled()) if lab else Unmodeled() for a in case.axes]
    second = []
    for a, e in zip(case.axes, eff):
        if e.second_mode is None:
            second.append((0.0, 0.0, 0.0))
            continue
        m2 = e.second_mode.mass_ratio * a.model.m
        w = 2 * math.pi * e.second_mode.frequency_hz
        second.append((m2, m2 * w * w, 2 * e.second_mode.damping_ratio * m2 * w))
    return PlantArrays.from_models(
        [a.model.parameters() for a in case.axes],
        cubic=[e.cubic for e in eff],
        second_mode=second,
        extra_units=[[(u.k, u.eta) for u in e.extra_units] for e in eff],
        kappa=np.array(case.plant.coupling) if case.plant.coupling is not None else None,
    )


class SimRig(Rig):
    """The simulated rig of a case config (seeded, reproducible)."""

    name = "sim"
    extra_units: ClassVar[dict[str, str]] = {"x_true": "m", "v_true": "m/s", "z_true": "m"}

    def __init__(self, case: CaseConfig, seed: int | None = None) -> None:
        self.case = case
        self.seed = case.plant.seed if seed is None else int(seed)
        rig = case.rig
        n = len(case.axes)
        self._channels = tuple(Channel(a.name, a.voltage_limit_kv) for a in case.axes)
        self._Ts = rig.Ts
        self.plant = plant_arrays(case)
        self.stepper = Stepper(self.plant, rig.Ts)
        self.amp = Amplifier(
            n,
            rig.amplifier.gain,
            rig.amplifier.output_limit_kv,
            case.plant.amplifier.bandwidth_hz,
            case.plant.amplifier.slew_rate_kv_per_s,
            rig.Ts,
        )
        lab = case.plant.profile == "lab"
        lags = np.array(
            [case.plant.lab[a.name].sensor_lag_s if lab and a.name in case.plant.lab else 0.0 for a in case.axes]
        )
        self.sensor = LaserSensor(case, lags, np.random.default_rng(self.seed))
        self._nz = self.plant.n_units

    @property
    def channels(self) -> tuple[Channel, ...]:
        return self._channels

    @property
    def Ts(self) -> float:
        return self._Ts

    def info(self) -> dict[str, str | float | int]:
        return {
            "plant_profile": self.case.plant.profile,
            "plant_seed": self.seed,
            "rk4_substeps": self.stepper.nsub,
            "plant_units": self._nz,  # columns of z_true: the model's units first, then the lab's extra ones
            "model_units": max(a.model.parameters().rheological_units for a in self.case.axes),
        }

    def _reading(self, u: np.ndarray) -> Reading:
        s = self.stepper.state
        x_meas, in_range = self.sensor.read(s[:, 0])
        return Reading(
            x_meas,
            u.copy(),
            in_range,
            {"x_true": s[:, 0].copy(), "v_true": s[:, 1].copy(), "z_true": s[:, 2 : 2 + self._nz].copy()},
        )

    def arm(self) -> Reading:
        self.stepper.reset()
        self.amp.reset()
        self.sensor.reset()
        return self._reading(np.zeros(len(self._channels)))

    def make_step(self, u_kv: np.ndarray) -> Reading:
        v_dac = quantize(np.asarray(u_kv, dtype=float) / self.amp.gain_kv_per_v, self.case.rig.dac, toward_zero=True)
        u = self.amp.step(v_dac)
        self.stepper.step(u)
        return self._reading(u)

    def safe_stop(self) -> None:
        self.amp.reset()


def open_sim_rig(case: CaseConfig, seed: int | None = None) -> SimRig:
    """Entry point of backend ``sim``."""
    return SimRig(case, seed)
