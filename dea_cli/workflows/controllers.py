"""The control numerics of a case: its controllers (from the registry and the config's gains), observers and
the discrete-time checks of the EERLSMC (Section III-B)."""

from __future__ import annotations

import math
from typing import Any

from ..config.case import CaseConfig
from ..config.control import GAIN_SETS, ControlSection
from ..control.controllers import CONTROLLERS, Controller, ControllerSpec, EerlsmcGains, SlidingModeController
from ..control.controllers.compensated import CompensatedGains, CompensatedSMC
from ..control.controllers.coupled import CouplingFeedforwardSMC
from ..control.controllers.sliding import discrete_gain, reaching_time_bound
from ..control.observer import RheologicalObserver, make_velocity
from ..control.stability import NotLinearizable, eso_bandwidth, lag_margin, sampled_loop_radius
from ..errors import DeaError
from ..model import ModelParameters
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
    "loop_checks",
    "make_controller",
    "make_controllers",
    "make_observers",
    "observer_bandwidth",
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
    for its variants (e.g. ``eerlsmc_dob``) where their own section gives none for the axis. An observer bandwidth
    the config leaves unset (``omega_o``) comes from the sampled-loop check (``observer_bandwidth``)."""
    gains = _configured_gains(case, axis, name)
    if isinstance(gains, CompensatedGains) and gains.omega_o is None:
        gains = gains.model_copy(update={"omega_o": observer_bandwidth(case, axis, name, gains)})
    return gains


def observer_bandwidth(case: CaseConfig, axis: int, name: str, gains: CompensatedGains) -> float:
    """The extended-state observer's bandwidth of controller ``name`` on one axis, rad/s: half the highest at
    which its sampled loop (``sampled_radius``'s: the identified plant, the case's observer, the rig's lag)
    settles (``eso_bandwidth``)."""
    a, spec, Ts = case.axes[axis], controller_spec(name), case.rig.Ts
    model = a.prediction_parameters() if spec.beyond_eq4 else a.model.parameters()

    def at(omega_o: float) -> Controller:
        return spec.build(model, gains.model_copy(update={"omega_o": omega_o}), a.voltage_limit_kv, Ts)

    plant, observer, lag = _loop_parts(case, axis)
    try:
        return eso_bandwidth(plant, at, observer, lag, Ts)
    except ValueError as e:
        raise DeaError(
            f"--controller {name}, axis {a.name}: no stable observer bandwidth: {e} "
            f"({case.effects_field(axis)}.sensor_lag_s); give control.{spec.gains_section}.{a.name}.omega_o or "
            "other gains"
        ) from None


def _configured_gains(case: CaseConfig, axis: int, name: str) -> Strict:
    """``controller_gains`` as the config gives them."""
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
    if isinstance(ctl, CouplingFeedforwardSMC):  # the model's coupling onto this axis, the axes' eq. (3) gains
        kappa = case.model_coupling()[axis]
        ctl.set_coupling(kappa[:, 0], kappa[:, 1], [(b.model.a, b.model.b, b.model.c) for b in case.axes])
    if isinstance(ctl, SlidingModeController) and ctl.spring_at == "x_r":  # nothing cancels the spring: check
        c = control_section(case)
        radius = sampled_radius(case, axis, ctl)
        if radius is not None and not radius < 1.0:
            raise DeaError(
                f"{where}: the sampled loop linearized at rest has spectral radius {radius:.4g} with the "
                f"{c.velocity} velocity estimator (allowed: < 1; it would ring): lower K1, K2 / omega or lambda, "
                f"or tune them (--controller {name} --tune)"
            )
    return ctl


def sampled_radius(case: CaseConfig, axis: int, ctl: Controller) -> float | None:
    """The sampled-loop check of one axis's controller on this case's loop
    (``sampled_loop_radius``): on the axis's model with what identification found
    beyond eq. (4) (``prediction_parameters``: a second mode, hysteresis), with the case's observer and velocity
    estimator and the simulated rig's sensor lag; None for a law with no linearization at rest."""
    try:
        plant, observer, lag = _loop_parts(case, axis)
        return sampled_loop_radius(plant, ctl, observer, lag)
    except NotLinearizable:
        return None


def _loop_parts(case: CaseConfig, axis: int) -> tuple[ModelParameters, RheologicalObserver, float]:
    """What the sampled-loop check of one axis runs on: the identified plant, the case's observer and the
    simulated rig's sensor lag."""
    a = case.axes[axis]
    return a.prediction_parameters(), make_observers(case)[axis], case.effects(a).sensor_lag_s


def make_controllers(case: CaseConfig, name: str = "eerlsmc") -> list[Controller]:
    """Controller ``name`` for every axis of ``case`` (the EERLSMC with the selected gains by default).

    Parameters
    ----------
    case : CaseConfig
        The case: each axis's model, voltage limit and the gains under ``control``.
    name : str
        A registered controller (``controller_choices``), e.g. ``eerlsmc``, ``eerlsmc:retuned``, ``pid``.

    Returns
    -------
    list of Controller
        One per axis, in the case's axis order, each built on its axis's model with the config's gains.
    """
    return [make_controller(case, i, name) for i in range(len(case.axes))]


def gain_warnings(case: CaseConfig, controllers: list[str] | None = None) -> list[str]:
    """The discrete-time checks before arming: for each controller asked for (``default_controllers`` when
    None) and axis, the sampled loop with the rig's sensor lag (``sampled_radius``; it rings from a radius of 1),
    naming the EERLSMC's gain sets that settle there or saying that none does; and g Ts of the selected EERLSMC's
    boundary layer (and an omega that fixes it)."""
    out = []
    for name in dict.fromkeys(controllers or default_controllers(case)):
        for i in range(len(case.axes)):
            out += _rings(case, i, name)
    for i, a in enumerate(case.axes):
        ctl = make_controller(case, i, "eerlsmc")
        assert isinstance(ctl, SlidingModeController)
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


def _rings(case: CaseConfig, axis: int, name: str) -> list[str]:
    """``gain_warnings``' loop check of one controller on one axis (empty when it settles)."""
    a = case.axes[axis]
    ctl = make_controller(case, axis, name)
    radius = sampled_radius(case, axis, ctl)
    if radius is None or radius < 1.0:
        return []
    plant, observer, lag = _loop_parts(case, axis)
    margin = lag_margin(plant, ctl, observer)
    family = name.partition(":")[0] == "eerlsmc"
    sets = [g for g in (f"eerlsmc:{g}" for g in GAIN_SETS) if family and g != name and _has_gains(case, axis, g)]
    settle = [g for g in sets if (r := sampled_radius(case, axis, make_controller(case, axis, g))) is None or r < 1]
    tail = (
        f"{' and '.join(settle)} settle{'s' if len(settle) == 1 else ''} there"
        if settle
        else f"no gain set of {'the EERLSMC' if family else name} settles there: gains tuned for this lag (--tune) "
        "or a shorter lag would"
    )
    if lag > 0:
        settles = f"it settles with a lag below {1e3 * margin:.3g} ms" if margin > 0 else "it rings with no lag too"
        how = f"with the rig's {1e3 * lag:.3g} ms sensor lag (spectral radius {radius:.4g}; {settles}; "
        how += f"{case.effects_field(axis)}.sensor_lag_s)"
    else:
        how = f"with no sensor lag (spectral radius {radius:.4g})"
    return [f"axis {a.name}: {name}'s sampled loop rings {how}: {tail}"]


def loop_checks(case: CaseConfig) -> list[dict[str, Any]]:
    """The sampled-loop check of every controller of the registry (and EERLSMC gain set) that the config gives
    gains for, per axis: ``radius`` and ``lag_margin_s`` (the sensor lag from which it rings), None with a
    ``note`` for a law with no linearization; ``omega_o`` where it has an observer bandwidth."""
    rows = []
    for name in controller_choices():
        for i, a in enumerate(case.axes):
            if not _has_gains(case, i, name):
                continue
            try:
                ctl = make_controller(case, i, name)
            except DeaError as e:
                rows.append({"controller": name, "axis": a.name, "radius": None, "note": str(e)})
                continue
            radius = sampled_radius(case, i, ctl)
            row: dict[str, Any] = {"controller": name, "axis": a.name, "radius": radius}
            if radius is None:
                row["note"] = "a discontinuous reaching law: it chatters by design, no linear check"
            else:
                plant, observer, _ = _loop_parts(case, i)
                row["lag_margin_s"] = lag_margin(plant, ctl, observer)
            if isinstance(ctl, CompensatedSMC):
                row["omega_o"] = ctl.eso.omega_o
            rows.append(row)
    return rows


def _has_gains(case: CaseConfig, axis: int, name: str) -> bool:
    try:
        _configured_gains(case, axis, name)
    except DeaError:
        return False
    return True


def analyze(case: CaseConfig) -> list[dict[str, Any]]:
    """Per axis: the Section III-B conditions, g Ts of both forms, and the reaching-time bound T_R of eq. (27)
    for delta_0 = lambda times the 0.1 Hz reference span."""
    rows = []
    for i, a in enumerate(case.axes):
        e = control_section(case).gain_set(a.name)
        C1, _, _ = reference_amplitude(case, i, 0.1)
        delta0 = e.lam * 2 * C1
        g = e.K1 + e.K2 / e.omega
        law = make_controller(case, i, "eerlsmc")
        rate = law.surface_rate_gain if isinstance(law, SlidingModeController) else 1.0  # eq. (27)'s K2 factor
        rows.append(
            {
                "axis": a.name,
                "form": e.form,
                "conditions": "xi, lambda, alpha, beta, gamma, omega > 0; gamma < 1; K1, K2 > 0: hold",
                "gTs_printed": discrete_gain(g, e.xi, a.model.m, "printed", case.rig.Ts),
                "gTs_delta_rate": discrete_gain(g, e.xi, a.model.m, "delta_rate", case.rig.Ts),
                "delta0": delta0,
                "T_R_s": reaching_time_bound(delta0, rate * e.K2, e.alpha, e.beta, e.gamma),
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
