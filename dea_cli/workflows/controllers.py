"""The control numerics of a case: its controllers (from the registry and the config's gains), observers and
the discrete-time checks of the EERLSMC (Section III-B)."""

from __future__ import annotations

import math
from typing import Any

from ..config.case import CaseConfig
from ..config.control import GAIN_SETS, ControlSection
from ..control.controllers import CONTROLLERS, Controller, ControllerSpec, EerlsmcGains, SlidingModeController
from ..control.controllers.sliding import discrete_gain, reaching_time_bound
from ..control.observer import RheologicalObserver, make_velocity
from ..errors import DeaError
from ..validated import Strict
from .references import reference_amplitude

__all__ = [
    "DISCRETE_GAIN_LIMIT",
    "analyze",
    "control_section",
    "controller_choices",
    "controller_gains",
    "controller_spec",
    "default_controllers",
    "gain_warnings",
    "make_controller",
    "make_controllers",
    "make_observers",
    "sampled_radius",
]

DISCRETE_GAIN_LIMIT = 1.5  # g Ts of the boundary layer above which a 1 kHz loop rings (the Euler limit is 2)


def control_section(case: CaseConfig) -> ControlSection:
    """The case's `control` section (a clear error when it has none)."""
    if case.control is None:
        raise DeaError(f"case {case.name}: the config has no `control` section")
    return case.control


def controller_choices() -> list[str]:
    """Every name ``--controller`` takes: the registered controllers and the EERLSMC's gain sets."""
    return [*CONTROLLERS.names(), *(f"eerlsmc:{g}" for g in GAIN_SETS)]


def default_controllers(case: CaseConfig) -> list[str]:
    """What `dea control` runs without --controller: EERLSMC with Table III and, where shipped, retuned gains."""
    c = control_section(case)
    both = c.retuned and all(a.name in c.retuned for a in case.axes)
    return ["eerlsmc:table_iii", "eerlsmc:retuned"] if both else ["eerlsmc"]


def controller_spec(name: str) -> ControllerSpec:
    """The registry entry of ``name`` (``eerlsmc:retuned`` names the EERLSMC with one gain set)."""
    base, colon, which = name.partition(":")
    spec = CONTROLLERS.get(base, option="--controller")
    if colon and (base != "eerlsmc" or which not in GAIN_SETS):
        raise DeaError(f"--controller {name}: a gain set is eerlsmc:{' or eerlsmc:'.join(GAIN_SETS)}")
    return spec


def controller_gains(case: CaseConfig, axis: int, name: str) -> Strict:
    """One axis's gains of controller ``name`` from the config: ``control.<section>.<axis>``; for the EERLSMC
    family the set ``control.gains`` selects (or the one named: ``eerlsmc:table_iii``, ``eerlsmc:retuned``), also
    for its variants (e.g. ``eerlsmc_dob``) where their own section gives none for the axis."""
    c, a = control_section(case), case.axes[axis]
    spec, which = controller_spec(name), name.partition(":")[2]
    section = spec.gains_section
    if section != "eerlsmc" and a.name in c.section_gains(section):
        return c.section_gains(section)[a.name]
    variant = issubclass(spec.gains, EerlsmcGains) and section != "eerlsmc"
    if variant and a.name in c.section_gains("eerlsmc"):  # a variant of the paper's law: its selected gains
        return spec.gains.model_validate(c.gain_set(a.name).model_dump())
    if a.name not in c.section_gains(section):
        raise DeaError(f"--controller {name}: control.{section} has no gains for axis {a.name}")
    if which == "retuned" and a.name not in c.retuned:
        raise DeaError(f"--controller eerlsmc:retuned: control.retuned has no gains for axis {a.name}")
    return c.gain_set(a.name, which or None)


def make_controller(case: CaseConfig, axis: int, name: str) -> Controller:
    """A controller of one axis, by name, built on the axis's model with the config's gains."""
    a = case.axes[axis]
    gains = controller_gains(case, axis, name)
    spec = controller_spec(name)
    where = f"--controller {name}, axis {a.name} (control.{spec.gains_section}.{a.name})"
    try:
        model = a.prediction_parameters() if spec.beyond_eq4 else a.model.parameters()
        ctl = spec.build(model, gains, a.voltage_limit_kv, case.rig.Ts)
    except ValueError as e:  # a stability condition checked at construction
        raise DeaError(f"{where}: {e}") from None
    if isinstance(ctl, SlidingModeController) and ctl.spring_at == "x_r":  # nothing cancels the spring: check
        c = control_section(case)
        radius = sampled_radius(case, axis, ctl)
        if not radius < 1.0:
            raise DeaError(
                f"{where}: the sampled loop linearized at rest has spectral radius {radius:.4g} with the "
                f"{c.velocity} velocity estimator (allowed: < 1; it would ring): lower K1, K2 / omega or lambda, "
                f"or tune them (--controller {name} --tune)"
            )
    return ctl


def sampled_radius(case: CaseConfig, axis: int, ctl: SlidingModeController) -> float:
    """The sampled-loop check of one axis's sliding-mode controller (EERL law) on this case's loop: its velocity
    estimator and the simulated rig's sensor lag (:func:`~dea_cli.control.stability.sampled_loop_radius`)."""
    c = control_section(case)
    velocity = make_velocity(c.velocity, case.rig.Ts, c.velocity_bandwidth_hz)
    return ctl.sampled_loop_radius(velocity, case.effects(case.axes[axis]).sensor_lag_s)


def make_controllers(case: CaseConfig, name: str = "eerlsmc") -> list[Controller]:
    """Controller ``name`` for every axis of ``case`` (the EERLSMC with the selected gains by default).

    Parameters
    ----------
    case : CaseConfig
        The case: each axis's model, voltage limit and the gains under ``control``.
    name : str
        A registered controller (:func:`controller_choices`), e.g. ``eerlsmc``, ``eerlsmc:retuned``, ``pid``.

    Returns
    -------
    list of Controller
        One per axis, in the case's axis order, each built on its axis's model with the config's gains.
    """
    return [make_controller(case, i, name) for i in range(len(case.axes))]


def gain_warnings(case: CaseConfig) -> list[str]:
    """The discrete-time checks of every axis's EERLSMC: g Ts of the boundary layer (and an omega that fixes it),
    and the sampled loop with the rig's sensor lag (:func:`sampled_radius`), which rings from a radius of 1."""
    out = []
    for i, a in enumerate(case.axes):
        ctl = make_controller(case, i, "eerlsmc")
        assert isinstance(ctl, SlidingModeController)
        radius, lag = sampled_radius(case, i, ctl), case.effects(a).sensor_lag_s
        if not radius < 1.0:
            out.append(
                f"axis {a.name}: the EERLSMC's sampled loop with a {1e3 * lag:.3g} ms sensor lag has spectral radius "
                f"{radius:.4g} (at least 1: it rings; {case.effects_field(i)}.sensor_lag_s); a shorter lag, or gains "
                "tuned for it (--tune), settle it"
            )
        gts = ctl.discrete_gain()
        if gts > DISCRETE_GAIN_LIMIT:
            e = control_section(case).gain_set(a.name)
            scale = case.rig.Ts * (e.xi / a.model.m if e.form == "printed" else 1.0)
            target = 1.0
            omega = e.K2 / (target / scale - e.K1) if target / scale > e.K1 else float("inf")
            out.append(
                f"axis {a.name}: EERLSMC ({e.form} form) has a boundary-layer gain g Ts = {gts:.3g} on a "
                f"{case.rig.Ts * 1e3:g} ms loop (> {DISCRETE_GAIN_LIMIT}: it will ring or saturate); "
                + (
                    f"omega = {omega:.3g} would give g Ts = {target}"
                    if math.isfinite(omega)
                    else "K1 alone is too large for this loop"
                )
            )
    return out


def analyze(case: CaseConfig) -> list[dict[str, Any]]:
    """Per axis: the Section III-B conditions, g Ts of both forms, and the reaching-time bound T_R of eq. (27)
    for delta_0 = lambda times the 0.1 Hz reference span."""
    rows = []
    for i, a in enumerate(case.axes):
        e = control_section(case).gain_set(a.name)
        C1, _, _ = reference_amplitude(case, i, 0.1)
        delta0 = e.lam * 2 * C1
        g = e.K1 + e.K2 / e.omega
        rows.append(
            {
                "axis": a.name,
                "form": e.form,
                "conditions": "xi, lambda, alpha, beta, gamma, omega > 0; gamma < 1; K1, K2 > 0: hold",
                "gTs_printed": discrete_gain(g, e.xi, a.model.m, "printed", case.rig.Ts),
                "gTs_delta_rate": discrete_gain(g, e.xi, a.model.m, "delta_rate", case.rig.Ts),
                "delta0": delta0,
                "T_R_s": reaching_time_bound(delta0, e.K2, e.alpha, e.beta, e.gamma),
            }
        )
    return rows


def make_observers(case: CaseConfig) -> list[RheologicalObserver]:
    """One rheological observer (Proposition 3) per axis, on the config's models and velocity estimator.

    Parameters
    ----------
    case : CaseConfig
        The case: each axis's model and ``control.velocity`` (backward or alpha_beta, its bandwidth in Hz).

    Returns
    -------
    list of RheologicalObserver
        One per axis, in the case's axis order.
    """
    c, Ts = control_section(case), case.rig.Ts
    return [
        RheologicalObserver(a.model.parameters(), Ts, make_velocity(c.velocity, Ts, c.velocity_bandwidth_hz))
        for a in case.axes
    ]
