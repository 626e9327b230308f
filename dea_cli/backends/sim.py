"""Backend ``sim``: a simulated rig, DAC -> amplifier -> DEA plant (eq. 4 per axis) -> laser sensor -> ADC.

Every stage works at the sampling time Ts, so the voltage the plant sees is constant over each sample
and is reported as ``Reading.u``: a recorded run can be replayed through the model exactly.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping

import numpy as np

from ..config.case import CaseConfig
from ..errors import ConfigError
from ..limits import MAX_SUBSTEPS
from ..rig.base import Block, Channel, Reading, Rig
from ..sim.fastloop import LoopState
from ..sim.plant import PlantArrays, Stepper, substeps_for
from ..sim.rig_kernels import RigSlot, drive, play_open_loop, sense

__all__ = ["NoiseSource", "SimRig", "open_sim_rig", "plant_arrays", "rig_params"]

_NOISE_BLOCK = 4096


def rig_params(case: CaseConfig) -> np.ndarray:
    """The rig of a case as the parameter vector of the compiled kernels (slots: ``RigSlot``)."""
    r, amp = case.rig, case.plant.amplifier
    rp = np.zeros(len(RigSlot))
    rp[RigSlot.DAC_LO], dhi = r.dac.range_v
    rp[RigSlot.DAC_LSB] = (dhi - rp[RigSlot.DAC_LO]) / 2**r.dac.bits
    rp[RigSlot.DAC_NMAX] = 2.0**r.dac.bits - 1
    rp[RigSlot.GAIN_KV_PER_V] = r.amplifier.gain / 1000.0
    rp[RigSlot.AMP_ALPHA] = 1.0 - math.exp(-2 * math.pi * amp.bandwidth_hz * r.Ts)
    rp[RigSlot.AMP_MAX_STEP] = amp.slew_rate_kv_per_s * r.Ts
    rp[RigSlot.AMP_LIMIT] = r.amplifier.output_limit_kv
    rp[RigSlot.RANGE_LO], rp[RigSlot.RANGE_HI] = r.sensor.range_m
    rp[RigSlot.ANALOG_LO], rp[RigSlot.ANALOG_HI] = r.sensor.analog_range_v
    rp[RigSlot.ADC_LO], ahi = r.adc.range_v
    rp[RigSlot.ADC_LSB] = (ahi - rp[RigSlot.ADC_LO]) / 2**r.adc.bits
    rp[RigSlot.ADC_NMAX] = 2.0**r.adc.bits - 1
    return rp


class NoiseSource:
    """Seeded Gaussian sensor noise drawn in blocks, the same sequence for the rig and the compiled loop."""

    def __init__(self, rng: np.random.Generator, n: int, std: float) -> None:
        self.rng, self.n, self.std = rng, n, std
        self._block = np.zeros((0, n))
        self._i = 0

    def next(self) -> np.ndarray:
        if self._i >= len(self._block):
            self._block = self.rng.normal(0.0, 1.0, (_NOISE_BLOCK, self.n)) * self.std
            self._i = 0
        self._i += 1
        return self._block[self._i - 1]

    def take(self, rows: int) -> np.ndarray:
        """The next ``rows`` draws at once (the same sequence as ``rows`` calls of ``next``)."""
        out = np.empty((rows, self.n))
        done = 0
        while done < rows:
            if self._i >= len(self._block):
                self._block = self.rng.normal(0.0, 1.0, (_NOISE_BLOCK, self.n)) * self.std
                self._i = 0
            k = min(rows - done, len(self._block) - self._i)
            out[done : done + k] = self._block[self._i : self._i + k]
            self._i += k
            done += k
        return out


def plant_arrays(case: CaseConfig) -> PlantArrays:
    """The simulated actuator: the config's models, its cross-coupling and the effects of its profile (under
    ``twin``, the axes' own terms beyond eq. (4), ``CaseConfig.effects``)."""
    eff = [case.effects(a) for a in case.axes]
    second = [e.second_mode.physical(a.model.m) if e.second_mode else (0.0, 0.0, 0.0) for a, e in zip(case.axes, eff)]
    return PlantArrays.from_models(
        [a.model.parameters() for a in case.axes],
        cubic=[e.cubic for e in eff],
        second_mode=second,
        extra_units=[e.units() for e in eff],
        kappa=np.array(case.plant.coupling) if case.plant.coupling is not None else None,
        hysteresis=[(h.stiffness, h.yield_m) if (h := e.hysteresis) else (0.0, 0.0) for e in eff],
        drift=[
            (d.gain, d.time_constant_s, d.voltage_kv, d.stiffness_gain) if (d := e.drift) else (0.0, 0.0, 0.0, 0.0)
            for e in eff
        ],
        electrode_rc=[e.electrode_rc_s for e in eff],
    )


def _substeps(plant: PlantArrays, Ts: float, profile: str) -> int:
    """The plant's RK4 sub-steps per sample, refused above the limit (the models are checked by the config:
    what is left is the profile's effects)."""
    try:
        n = substeps_for(plant, Ts)
    except ValueError as e:
        raise ConfigError(f"plant.{profile}: {e}") from None
    if n > MAX_SUBSTEPS:
        raise ConfigError(
            f"plant.{profile}: the {profile} profile's effects need {n} RK4 sub-steps per sample "
            f"of the simulated plant, at most {MAX_SUBSTEPS} are allowed; make their time constants longer"
        )
    return n


class SimRig(Rig):
    """The simulated rig of a case config (seeded, reproducible)."""

    name = "sim"
    extra_units: Mapping[str, str] = {"x_true": "m", "v_true": "m/s", "z_true": "m"}

    def __init__(self, case: CaseConfig, seed: int | None = None) -> None:
        self.case = case
        self.seed = case.plant.seed if seed is None else int(seed)
        rig = case.rig
        n = len(case.axes)
        self._channels = tuple(Channel(a.name, a.voltage_limit_kv) for a in case.axes)
        self._Ts = rig.Ts
        self.plant = plant_arrays(case)
        self.stepper = Stepper(self.plant, rig.Ts, _substeps(self.plant, rig.Ts, case.plant.profile))
        self.rp = rig_params(case)
        self.amp_out = np.zeros(n)
        lags = np.array([case.effects(a).sensor_lag_s for a in case.axes])
        self.beta = np.where(lags > 0, 1.0 - np.exp(-rig.Ts / np.maximum(lags, 1e-300)), 1.0)
        self.filtered = np.zeros(n)
        self.noise = NoiseSource(np.random.default_rng(self.seed), n, case.plant.sensor.noise_std)
        self._x = np.zeros(n)
        self._ok = np.zeros(n, dtype=np.bool_)
        self._nz = self.plant.n_units
        drive(np.zeros(n), self.rp, np.zeros(n))  # compiled kernels loaded now, not on the first (paced) sample
        self.stepper.step(np.zeros(n))
        self.stepper.reset()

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
        sense(s[:, 0].copy(), self.rp, self.beta, self.filtered, self.noise.next(), self._x, self._ok)
        return Reading(
            self._x.copy(),
            u.copy(),
            self._ok.copy(),
            {"x_true": s[:, 0].copy(), "v_true": s[:, 1].copy(), "z_true": s[:, 2 : 2 + self._nz].copy()},
        )

    def arm(self) -> Reading:
        self.stepper.reset()
        self.amp_out[:] = 0.0
        self.filtered[:] = 0.0
        return self._reading(np.zeros(len(self._channels)))

    def make_step(self, u_kv: np.ndarray) -> Reading:
        drive(np.asarray(u_kv, dtype=float), self.rp, self.amp_out)
        self.stepper.step(self.amp_out)
        return self._reading(self.amp_out)

    def play_block(self, u_kv: np.ndarray, stop: Callable[[], bool] | None = None) -> Block:
        """The block in one compiled loop: the same samples, noise and state as one make_step per row (played
        whole: it takes no wall time, so ``stop`` is not asked)."""
        u = np.ascontiguousarray(u_kv, dtype=float)
        n, na = u.shape
        if n == 0:
            return Block.of_readings([], na)
        st, p = self.stepper, self.plant
        x, ua, zt = np.empty((n, na)), np.empty((n, na)), np.empty((n, na, self._nz))
        ok, xt, vt = np.empty((n, na), dtype=np.bool_), np.empty((n, na)), np.empty((n, na))
        noise = self.noise.take(n)
        rows = play_open_loop(
            u, self.rp, self.beta, self.filtered, self.amp_out, st.state, p.scal, p.k, p.eta, p.kappa,
            st.h, st.nsub, st.work, noise, x, ua, ok, xt, vt, zt,
        )  # fmt: skip
        self._x[:], self._ok[:] = x[rows - 1], ok[rows - 1]
        return Block(x, ua, ok, {"x_true": xt, "v_true": vt, "z_true": zt}).head(rows)

    def loop_state(self, samples: int) -> LoopState:
        """Its state for the compiled loop (``dea_cli.sim.fastloop``) of ``samples`` samples from rest; the noise
        source advances by them."""
        limits = np.array([c.voltage_limit_kv for c in self._channels])
        return LoopState(self._Ts, limits, self.rp, self.beta, self.stepper, self.noise.take(samples + 1))

    def safe_stop(self) -> None:
        self.amp_out[:] = 0.0


def open_sim_rig(case: CaseConfig, seed: int | None = None) -> SimRig:
    """Entry point of backend ``sim``."""
    return SimRig(case, seed)
