"""The references of eq. (34) a case's controllers track: centred in the 0.1 Hz open-loop range, as wide as the
voltage limit allows at each frequency (the model inverse), and the samples a metric uses."""

from __future__ import annotations

import math

import numpy as np

from ..config.case import CaseConfig
from ..config.control import ControlSection
from ..errors import DeaError
from ..model import required_voltage, simulate_states, static_equilibrium
from ..signals import excitation as signals
from ..signals.reference import Reference

__all__ = [
    "after_first_cycle",
    "check_hold",
    "model_range",
    "reachable_span",
    "record_duration",
    "reference_amplitude",
    "tracking_reference",
]


def _control(case: CaseConfig) -> ControlSection:
    if case.control is None:
        raise DeaError(f"case {case.name}: the config has no `control` section")
    return case.control


def tracking_reference(
    case: CaseConfig, axis: int, f: float, duration: float, range_m: tuple[float, float] | None = None
) -> tuple[Reference, float, float, float]:
    """Eq. (34) at f on one axis (amplitude from ``reference_amplitude``) while the others hold ``hold_m``;
    returns ``(reference, C1, C2, peak voltage needed)``."""
    c, Ts = _control(case), case.rig.Ts
    C1, C2, u_need = reference_amplitude(case, axis, f, range_m)
    t = signals.sample_times(duration, Ts)
    xr = np.full((len(t), len(case.axes)), c.hold_m)
    xr[:, axis] = signals.sinusoid_reference(t, C1, C2, f)
    return Reference.from_samples(xr, Ts), C1, C2, u_need


def after_first_cycle(n: int, f: float, Ts: float) -> slice:
    """The samples a metric uses: all but the first cycle (the start from rest)."""
    return slice(min(int(round(1.0 / (f * Ts))), n - 2), n)


def record_duration(c: ControlSection, f: float) -> float:
    """Length of a tracking (or open-loop) record at f, s: ``cycles`` cycles, at least ``min_duration_s``, 2 cycles."""
    return max(c.cycles / f, c.min_duration_s, 2.0 / f)


def model_range(case: CaseConfig, axis: int) -> tuple[float, float]:
    """(min, max) of x the axis's model predicts for its 0.1 Hz open-loop record (eq. (32) at B2 -+ B1, one record
    of ``record_duration``, after the first cycle): the range the actuator would be measured in.

    Not the static equilibria at B2 -+ B1: the records that identify a model often leave its split between the
    spring p and a slow rheological unit open (a unit of tau = 240 s is a spring over a 30 s record), and the
    static range then lies far from anything the actuator reaches, while the predicted record does not."""
    si, Ts = case.experiments.sinusoid, case.rig.Ts
    t = signals.sample_times(record_duration(_control(case), 0.1), Ts)
    x = simulate_states(case.axes[axis].prediction_parameters(), signals.sinusoid_voltage(t, si.B1, si.B2, 0.1), Ts)
    keep = after_first_cycle(len(t), 0.1, Ts)
    return float(x[keep, 0].min()), float(x[keep, 0].max())


def reference_amplitude(
    case: CaseConfig, axis: int, f: float, range_m: tuple[float, float] | None = None
) -> tuple[float, float, float]:
    """``(C1, C2, peak voltage needed)`` of eq. (34) at frequency f: centred in the 0.1 Hz open-loop range,
    as wide as ``span`` of it allows while the model inverse stays within ``u_margin`` of the limit.

    ``range_m``: the open-loop range (min, max of x, m) as measured on the actuator; by default the model's
    (``model_range``)."""
    c = _control(case)
    a = case.axes[axis]
    mp, Ts = a.model.parameters(), case.rig.Ts
    lo, hi = model_range(case, axis) if range_m is None else range_m
    C2, C1 = (lo + hi) / 2, c.span * (hi - lo) / 2
    t = signals.sample_times(record_duration(c, f), Ts)
    while 0.02 * (hi - lo) < C1:
        ref = Reference.from_samples(signals.sinusoid_reference(t, C1, C2, f), Ts)
        u2 = required_voltage(mp, ref.x[:, 0], ref.v[:, 0], ref.a[:, 0], Ts)[int(1 / (f * Ts)) :]
        if u2.min() >= 0 and math.sqrt(u2.max()) <= c.u_margin * a.voltage_limit_kv:
            return C1, C2, math.sqrt(u2.max())
        C1 *= 0.9
    raise DeaError(f"axis {a.name} at {f:g} Hz: no eq. (34) reference within the voltage limit; lower the frequency")


def reachable_span(mc: CaseConfig) -> list[tuple[float, float]]:
    """Per axis, the model's static range from 0 kV to the voltage limit (up to the instability, if it comes first)."""
    out = []
    for a in mc.axes:
        try:
            hi = static_equilibrium(a.model.parameters(), a.voltage_limit_kv)
        except ValueError:  # electromechanical instability below the limit: no static bound from above
            hi = float("inf")
        out.append((0.0, hi))
    return out


def check_hold(mc: CaseConfig) -> None:
    """Refuse a ``control.hold_m`` that an axis of a multi-axis case cannot hold within its voltage limit, by the
    model (``reachable_span``): the held axis would sit at a limit for the whole record."""
    if len(mc.axes) < 2:
        return
    hold = _control(mc).hold_m
    for a, (lo, hi) in zip(mc.axes, reachable_span(mc)):
        if not lo < hold < hi:
            raise DeaError(
                f"control.hold_m = {1e3 * hold:.4g} mm: axis {a.name} cannot hold it within its "
                f"{a.voltage_limit_kv:g} kV limit (the model's static range: {1e3 * lo:.4g}-{1e3 * hi:.4g} mm); "
                "choose a hold inside it"
            )
