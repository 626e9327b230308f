"""The sections of a case config that describe the rig, the axes with their models, the experiments and the
simulated plant (pydantic models, unknown keys rejected); ``dea_cli.config.case`` assembles them.

Units are SI with voltages in kV: x in m, force in N, m in kg, time in s, frequency in Hz.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Annotated, Literal

from pydantic import Field, model_validator

from ..limits import MAX_LIST, MAX_SEED
from ..model import ModelParameters
from ..model.power_law import power_law_units
from ..names import PROFILES
from ..validated import FieldProblem, NonNeg, Pos, Strict

__all__ = [
    "PROFILES",
    "Axis",
    "AxisCoupling",
    "BeyondEq4",
    "ExperimentsSection",
    "ModelSection",
    "PlantSection",
    "RigSection",
    "SecondMode",
    "SinusoidSection",
    "SweepSection",
    "Unmodeled",
    "check_range",
    "prediction_parameters",
]


def check_range(lo_hi: tuple[float, float], what: str) -> None:
    """Refuse a ``[low, high]`` pair that is not increasing, naming the field ``what``."""
    if not lo_hi[0] < lo_hi[1]:
        raise FieldProblem(what, f"must be [low, high] with low < high, got {list(lo_hi)}")


class ModelSection(Strict):
    """Parameters of eq. (4), Table I layout; ``k`` and ``eta`` list the n rheological units."""

    m: Pos = Field(description="moving mass, kg")
    eta0: NonNeg = Field(description="damping, N s/m")
    p: Pos = Field(description="linear stiffness of f(x) = p x + q x^2, N/m")
    q: float = Field(description="quadratic stiffness, N/m^2")
    a: float = Field(description="actuation coefficient of U^2 x^2, N/(kV^2 m^2)")
    b: float = Field(description="actuation coefficient of U^2 x, N/(kV^2 m)")
    c: Pos = Field(description="actuation coefficient of U^2, N/kV^2")
    k: list[Pos] = Field(min_length=1, max_length=16, description="spring stiffness of each rheological unit, N/m")
    eta: list[Pos] = Field(min_length=1, max_length=16, description="damper of each rheological unit, N s/m")

    @model_validator(mode="after")
    def _same_units(self) -> ModelSection:
        if len(self.k) != len(self.eta):
            raise FieldProblem(
                "eta", f"lists {len(self.eta)} rheological units but k lists {len(self.k)}; they must match"
            )
        return self

    def parameters(self) -> ModelParameters:
        return ModelParameters(
            self.m, self.eta0, self.p, self.q, self.a, self.b, self.c, tuple(self.k), tuple(self.eta)
        )


class Converter(Strict):
    bits: int = Field(16, ge=8, le=24, description="resolution")
    range_v: tuple[float, float] = Field((-10.0, 10.0), description="analog range, V")

    @model_validator(mode="after")
    def _range(self) -> Converter:
        check_range(self.range_v, "range_v")
        return self


class Amplifier(Strict):
    gain: Pos = Field(1000.0, description="high-voltage amplifier gain, V/V")
    output_limit_kv: Pos = Field(10.0, description="largest output of the amplifier, kV")


class Sensor(Strict):
    range_m: tuple[float, float] = Field((-0.02, 0.02), description="measuring range, m")
    analog_range_v: tuple[float, float] = Field((-10.0, 10.0), description="analog output for range_m, V")

    @model_validator(mode="after")
    def _ranges(self) -> Sensor:
        check_range(self.range_m, "range_m")
        check_range(self.analog_range_v, "analog_range_v")
        return self


class Realtime(Strict):
    """How `--realtime` paces a loop and when it stops safely (dea_cli.rig.pacing)."""

    spin_s: NonNeg = Field(0.002, le=1.0, description="spin on the clock for this last stretch of a sample, s")
    late_after_s: Pos | None = Field(None, description="a sample ending later than this is late, s (default Ts/2)")
    max_late_fraction: float = Field(
        0.01, gt=0, le=1, description="stop safely when more of the last `window` samples were late"
    )
    window: int = Field(1000, ge=10, le=1_000_000, description="samples the late fraction is counted over")
    priority: int | None = Field(
        None,
        ge=1,
        le=99,
        description="run paced segments under SCHED_FIFO at this priority (Linux; needs CAP_SYS_NICE or an rtprio "
        "limit); none: the normal scheduler",
    )
    cpu: int | None = Field(None, ge=0, description="pin the process to this CPU while a segment is paced")


class UdpLink(Strict):
    """Where the `udp` backend finds its real-time I/O target (dea-udp v1), and when it gives up."""

    host: str = Field("127.0.0.1", min_length=1, description="the target's address")
    port: int = Field(47800, ge=1, le=65535, description="the target's UDP port")
    timeout_samples: float = Field(3.0, gt=0, le=1000, description="wait this many samples for a reading")
    max_lost: int = Field(10, ge=1, le=100000, description="stop safely after this many readings lost in a row")
    max_lost_fraction: float = Field(
        0.01, gt=0, le=1, description="stop safely when more of the last 1000 readings were lost or late"
    )
    warn_lost_fraction: float = Field(
        0.001, gt=0, le=1, description="warn at the end of a run when more of its readings were lost or late"
    )


class RigSection(Strict):
    """The rig as built: sampling, converters, amplifier, displacement sensor."""

    Ts: float = Field(0.001, gt=0, le=0.1, description="sampling time, s")
    dac: Converter = Converter()
    adc: Converter = Converter()
    amplifier: Amplifier = Amplifier()
    sensor: Sensor = Sensor()
    realtime: Realtime = Realtime()
    udp: UdpLink = UdpLink()

    @model_validator(mode="after")
    def _realtime_sleeps(self) -> RigSection:
        r = self.realtime
        if r.priority is not None and r.spin_s > 0.8 * self.Ts:
            raise FieldProblem(
                "realtime.spin_s",
                f"must be at most 0.8 Ts = {0.8 * self.Ts:g} s with realtime.priority set (a SCHED_FIFO task that "
                f"spins the whole sample is throttled by the kernel), got {r.spin_s:g}",
            )
        return self


class SecondMode(Strict):
    """A secondary mass m2 = mass_ratio * m hung on the end effector (spring and damper)."""

    frequency_hz: Pos
    damping_ratio: Pos
    mass_ratio: Pos

    def physical(self, m: float) -> tuple[float, float, float]:
        """``(m2, k2, c2)`` on a moving mass ``m``."""
        m2 = self.mass_ratio * m
        w = 2 * math.pi * self.frequency_hz
        return m2, m2 * w * w, 2 * self.damping_ratio * m2 * w


class Hysteresis(Strict):
    """Rate-independent hysteresis: a Bouc-Wen spring (n = 1, A = 1, beta = gamma = 1 / (2 yield_m)) in parallel
    with eq. (4)'s: stiffness ``stiffness`` after each reversal, saturating at the force ``stiffness * yield_m``."""

    stiffness: Pos = Field(description="N/m")
    yield_m: float = Field(ge=1e-6, description="displacement over which it saturates, m (at least 1 um)")


class BeyondEq4(Strict):
    """Terms beyond eq. (4) that an identification found (`identify.structure: auto`). They serve prediction,
    the `twin` profile's plant and the tuning ensembles; controllers and observers use `model` (eq. 4) only."""

    cubic: float = Field(0.0, description="cubic stiffening: extra spring force cubic * x^3, N/m^3")
    second_mode: SecondMode | None = None
    hysteresis: Hysteresis | None = None


class AxisCoupling(Strict):
    """The model's cross-coupling onto an axis from another (a term beyond eq. (4), eq. (36)'s C_m and C_rms): the
    force ``fraction * F_j + stiffness * x_j`` of the other axis j (its actuation force F_j of eq. (3), its
    displacement x_j) acting on this one."""

    fraction: float = Field(ge=-1.0, le=1.0, description="fraction of the other axis's actuation force acting here")
    stiffness: float = Field(0.0, description="force here per displacement of the other axis, N/m (0: none)")
    ci95: tuple[float, float] | None = Field(None, description="the identification's 95 % interval of fraction")
    source: str = Field("", description="where the values come from (e.g. the identification that found them)")


class Axis(Strict):
    """One actuator axis: its name, the highest voltage its channel may receive (and how far below the model's
    pull-in voltage that must lie), its eq. (4) model, and the terms beyond it that serve prediction (none by
    default)."""

    name: str = Field(pattern=r"^[a-z][a-z0-9_]*$", description="axis name, e.g. x")
    voltage_limit_kv: Pos = Field(description="largest voltage this channel may ever receive, kV")
    pull_in_margin: float = Field(
        0.1,
        ge=0,
        le=100,
        description="smallest margin of the model's pull-in (electromechanical instability) voltage over the highest "
        "voltage a run can command here (voltage_limit_kv for a closed loop, a record's peak in open loop), as the "
        "fraction (U_pull - U) / U; a run with less is refused before arming (--allow-pull-in runs it)",
    )
    model: ModelSection
    beyond_eq4: BeyondEq4 | None = Field(
        None, description="terms beyond eq. (4) for prediction, the twin plant and tuning (not for the controllers)"
    )
    coupling: dict[str, AxisCoupling] | None = Field(
        None,
        max_length=7,
        description="the model's cross-coupling onto this axis, per other axis's name (2-DOF: prediction and the "
        "eerlsmc_coupl controller's feedforward; the simulated plant's own is plant.coupling)",
    )

    def prediction_parameters(self) -> ModelParameters:
        """The eq. (4) model with the terms beyond it (what predictions simulate)."""
        return prediction_parameters(self.model, self.beyond_eq4)


def prediction_parameters(model: ModelSection, extra: BeyondEq4 | None) -> ModelParameters:
    """An eq. (4) model section with the terms beyond it (none: ``extra`` None) as one ``ModelParameters``."""
    mp = model.parameters()
    if extra is None:
        return mp
    mode = extra.second_mode.physical(mp.m) if extra.second_mode else ()
    h = extra.hysteresis
    hyst = (h.stiffness, h.yield_m) if h else ()
    return dataclasses.replace(mp, cubic=extra.cubic, second_mode=mode, hysteresis=hyst)


class SweepSection(Strict):
    """Eq. (31): V = A1 sin(pi t ((f2 - f1)/T t + f1) - pi/2) + A2, kV."""

    A1: Pos = Field(description="amplitude, kV")
    A2: NonNeg = Field(description="offset, kV")
    f1: Pos = Field(description="start parameter, Hz (instantaneous frequency starts at f1/2)")
    f2: Pos = Field(description="end parameter, Hz (instantaneous frequency ends at f2 - f1/2)")
    T: Pos = Field(description="duration, s")

    @model_validator(mode="after")
    def _order(self) -> SweepSection:
        if self.f2 <= self.f1:
            raise FieldProblem("f2", f"must be above f1, got f1={self.f1}, f2={self.f2}")
        if self.A2 < self.A1:
            raise FieldProblem("A2", f"must be at least A1 so the voltage stays >= 0, got A1={self.A1}, A2={self.A2}")
        return self


class SinusoidSection(Strict):
    """Eq. (32): V = B1 sin(2 pi f t - pi/2) + B2, kV, at each frequency."""

    B1: Pos = Field(description="amplitude, kV")
    B2: NonNeg = Field(description="offset, kV")
    frequencies_hz: list[Pos] = Field(min_length=1, max_length=MAX_LIST, description="frequencies, Hz")
    cycles: Pos = Field(3.0, description="cycles recorded at each frequency")
    min_duration_s: Pos = Field(10.0, description="shortest record at any frequency, s (shows the creep)")

    @model_validator(mode="after")
    def _positive(self) -> SinusoidSection:
        if self.B2 < self.B1:
            raise FieldProblem("B2", f"must be at least B1 so the voltage stays >= 0, got B1={self.B1}, B2={self.B2}")
        return self

    def duration(self, f: float) -> float:
        return max(self.cycles / f, self.min_duration_s)


class ExperimentsSection(Strict):
    """Section IV-B's characterization experiments: the eq. (31) sweep and the eq. (32) sinusoids."""

    sweep: SweepSection
    sinusoid: SinusoidSection


class PlantAmplifier(Strict):
    bandwidth_hz: Pos = Field(2000.0, description="first-order bandwidth of the amplifier, Hz")
    slew_rate_kv_per_s: Pos = Field(500.0, description="slew-rate limit of the amplifier, kV/s")


class PlantSensor(Strict):
    noise_std: NonNeg = Field(5e-7, description="Gaussian sensor noise, standard deviation, m")


MAX_POWER_LAW_UNITS = 40
"""The most Maxwell units a power law may be simulated with (six decades at six per decade)."""


class ExtraUnit(Strict):
    k: Pos = Field(description="N/m")
    eta: Pos = Field(description="N s/m")


class PowerLaw(Strict):
    """Power-law (fractional) viscoelasticity: a relaxation ``k (t / 1 s)^-exponent`` between ``tau_min_s`` and
    ``tau_max_s``, simulated as the Maxwell units that sample its spectrum (``dea_cli.model.power_law``)."""

    k: Pos = Field(description="the relaxation's stiffness at t = 1 s, N/m")
    exponent: float = Field(gt=0.0, lt=1.0, description="the fractional order: 0 elastic, 1 viscous")
    tau_min_s: Pos = Field(0.002, description="shortest relaxation time of the spectrum, s")
    tau_max_s: Pos = Field(300.0, description="longest relaxation time of the spectrum, s")
    per_decade: int = Field(3, ge=1, le=6, description="Maxwell units per decade of relaxation time")

    @model_validator(mode="after")
    def _span(self) -> PowerLaw:
        if not self.tau_max_s > self.tau_min_s:
            raise FieldProblem("tau_max_s", f"must exceed tau_min_s = {self.tau_min_s:g} s, got {self.tau_max_s:g}")
        if len(self.units()) > MAX_POWER_LAW_UNITS:
            raise FieldProblem(
                "per_decade",
                f"{self.per_decade} per decade over {self.tau_min_s:g}-{self.tau_max_s:g} s makes "
                f"{len(self.units())} units; at most {MAX_POWER_LAW_UNITS}: fewer per decade or a narrower span",
            )
        return self

    def units(self) -> list[tuple[float, float]]:
        """The Maxwell units ``(k, eta)`` that simulate it."""
        return power_law_units(self.k, self.exponent, self.tau_min_s, self.tau_max_s, self.per_decade)


class Drift(Strict):
    """Slow drift with use (the film warms and softens): the level d follows ``(U / voltage_kv)^2`` with the lag
    ``time_constant_s`` and is kept between records; the actuation force is scaled by ``1 + gain * d`` and the
    stiffness p by ``1 + stiffness_gain * d``."""

    gain: float = Field(ge=-0.9, le=10.0, description="fractional change of the actuation force at d = 1")
    stiffness_gain: float = Field(
        0.0, ge=-0.9, le=10.0, description="fractional change of the stiffness p at d = 1 (negative: softens)"
    )
    time_constant_s: Pos = Field(description="s")
    voltage_kv: Pos = Field(description="voltage that, held, drives d to 1, kV")


class Unmodeled(Strict):
    """Effects a real actuator has and eq. (4) does not; used by the simulated plant only."""

    extra_units: list[ExtraUnit] = Field(
        default_factory=list, max_length=16, description="rheological units beyond the model's"
    )
    cubic: float = Field(0.0, description="cubic stiffening: extra spring force cubic * x^3, N/m^3")
    second_mode: SecondMode | None = None
    hysteresis: Hysteresis | None = None
    power_law: PowerLaw | None = None
    drift: Drift | None = None
    sensor_lag_s: NonNeg = Field(0.0, description="first-order lag of the displacement sensor, s")
    electrode_rc_s: float = Field(
        0.0,
        ge=0.0,
        le=1.0,
        description="the electrodes' RC: first-order lag from the amplifier's output (what the rig records) to the "
        "voltage across the film, s",
    )

    def units(self) -> list[tuple[float, float]]:
        """Every rheological unit ``(k, eta)`` it adds to eq. (4)'s: the extra units, then the power law's."""
        return [(u.k, u.eta) for u in self.extra_units] + (self.power_law.units() if self.power_law else [])


class PlantSection(Strict):
    """The simulated plant behind the `sim` backend (ignored by hardware backends)."""

    profile: Literal[PROFILES] = Field(  # type: ignore[valid-type]
        "twin",
        description="twin: the model exactly (with its axes' beyond_eq4 terms; plus rig and coupling); lab, "
        "paper: the eq. (4) model and the effects under `lab` or `paper` instead",
    )
    seed: int = Field(0, ge=0, le=MAX_SEED, description="seed of the sensor noise")
    amplifier: PlantAmplifier = PlantAmplifier()
    sensor: PlantSensor = PlantSensor()
    coupling: list[Annotated[list[float], Field(max_length=8)]] | None = Field(
        None, max_length=8, description="coupling[i][j]: fraction of axis j's actuation force acting on axis i"
    )
    lab: dict[str, Unmodeled] = Field(default_factory=dict, description="per axis name: effects of profile lab")
    paper: dict[str, Unmodeled] = Field(
        default_factory=dict, description="per axis name: effects of profile paper (calibrated to Tables II, IV, V)"
    )

    def effects(self, axis: str) -> Unmodeled:
        """The unmodeled effects of ``axis`` under the chosen profile (none for twin)."""
        return {"lab": self.lab, "paper": self.paper}.get(self.profile, {}).get(axis, Unmodeled())
