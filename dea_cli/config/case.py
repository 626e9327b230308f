"""Case configuration: one YAML file per DEA, validated with pydantic (unknown keys rejected).

Units are SI with voltages in kV: x in m, force in N, m in kg, time in s, frequency in Hz.
A bad file raises ``ConfigError`` naming the file, the field path and what is allowed.
"""

from __future__ import annotations

import json
import typing
from collections.abc import Sequence
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np
import yaml
from pydantic import BaseModel, Field, ValidationError, model_validator

from ..control.controllers import CONTROLLERS
from ..errors import ConfigError, did_you_mean
from ..limits import HYSTERESIS_MAX_SPEED, MAX_RECORD_SAMPLES, MAX_SUBSTEPS
from ..names import CASES, LAB_SUFFIXES
from ..validated import FieldProblem, Strict
from .control import ControlSection
from .identify import IdentifySection
from .sections import Axis, ExperimentsSection, PlantSection, RigSection, Unmodeled
from .yamlfile import load_yaml, read_text

__all__ = ["CASES", "CaseConfig", "apply_overrides", "case_schema", "format_errors", "load_case", "packaged_case_path"]


class CaseConfig(Strict):
    """One DEA case: the rig, its axes with their models, experiment defaults and the simulated plant.

    Units are SI with voltages in kV (x in m, force in N, m in kg, t in s, f in Hz); every field, its unit and
    what is allowed are in the JSON Schema (`dea schema`). Load one with ``load_case``.
    """

    name: str = Field(pattern=r"^[A-Za-z0-9_\-]+$")
    description: str = ""
    rig: RigSection = RigSection()
    axes: list[Axis] = Field(min_length=1, max_length=8)
    experiments: ExperimentsSection
    plant: PlantSection = PlantSection()
    identify: IdentifySection | None = None
    control: ControlSection | None = None

    @model_validator(mode="after")
    def _consistent(self) -> CaseConfig:
        """The rules across sections: axes, limits, Nyquist, excitation peaks, coupling, named axes, units."""
        names = [a.name for a in self.axes]
        nyq = 0.5 / self.rig.Ts
        self._check_axes(names)
        self._check_simulable()
        self._check_experiments(nyq)
        self._check_plant(names)
        if self.control is not None:
            for section in {spec.gains_section for spec in CONTROLLERS}:
                for name in self.control.section_gains(section):
                    if name not in names:
                        raise FieldProblem(f"control.{section}.{name}", f"names no axis; the axes are {names}")
            for f in self.control.frequencies_hz:
                if f >= nyq:
                    raise FieldProblem("control.frequencies_hz", f"{f:g} Hz must be below Nyquist {nyq:g} Hz")
        if self.identify is not None:
            self._check_identify(nyq)
        self._check_lengths()
        return self

    def _check_lengths(self) -> None:
        """Every record a command would play, refused before anything runs when longer than the limit."""
        Ts, si = self.rig.Ts, self.experiments.sinusoid

        def check(field: str, what: str, seconds: float) -> None:
            samples = seconds / Ts
            if not samples <= MAX_RECORD_SAMPLES:
                raise FieldProblem(
                    field,
                    f"{what} -> a record of {seconds:.3g} s ({samples:.3g} samples at Ts = {Ts * 1e3:g} ms); a record "
                    f"may have at most {MAX_RECORD_SAMPLES:.3g} samples ({MAX_RECORD_SAMPLES * Ts / 3600:.3g} h)",
                )

        check("experiments.sweep.T", f"T = {self.experiments.sweep.T:g} s", self.experiments.sweep.T)
        freqs = [("experiments.sinusoid.frequencies_hz", si.frequencies_hz)]
        if self.identify is not None:
            freqs += [("identify.frequencies_hz", self.identify.frequencies_hz)]
            freqs += [("identify.validation.frequencies_hz", self.identify.validation.frequencies_hz)]
        for where, fs in freqs:
            for j, f in enumerate(fs):
                check(f"{where}.{j}", f"{f:g} Hz with {si.cycles:g} cycles", si.duration(f))
        if self.control is not None:
            c = self.control
            for j, f in enumerate(c.frequencies_hz):
                check(f"control.frequencies_hz.{j}", f"{f:g} Hz", max(c.cycles / f, c.min_duration_s, 2.0 / f))
            check("control.cycles", f"{c.cycles:g} cycles at 0.1 Hz", max(c.cycles / 0.1, c.min_duration_s))
            check("control.track_period_s", f"{c.track_period_s:g} s (two periods)", 2 * c.track_period_s + 2.0)

    def _check_simulable(self) -> None:
        """Each model's fastest mode, slow enough for the simulated plant's RK4 (and seen at all at Ts)."""
        Ts = self.rig.Ts
        top = MAX_SUBSTEPS * 1.5 / Ts  # the plant takes Ts |lambda|max / 1.5 sub-steps per sample
        modes = []
        for i, a in enumerate(self.axes):
            rate, (name, other) = a.model.parameters().fastest_mode()
            modes.append((rate, f"axes.{i}.model.{name}", f"with {other}"))
            e, where = self.effects(a), self.effects_field(i)
            for j, u in enumerate(e.extra_units):
                modes.append((u.k / u.eta, f"{where}.extra_units.{j}.eta", "with k"))
            if e.power_law:
                modes.append((1 / e.power_law.tau_min_s, f"{where}.power_law.tau_min_s", "as a rate"))
            if e.second_mode:
                s = e.second_mode
                w = 2 * np.pi * s.frequency_hz * np.sqrt(1 + s.mass_ratio)
                modes.append((w * (1 + 2 * s.damping_ratio), f"{where}.second_mode.frequency_hz", "with mass_ratio"))
            if e.hysteresis:
                modes.append((HYSTERESIS_MAX_SPEED / e.hysteresis.yield_m, f"{where}.hysteresis.yield_m", "at 0.3 m/s"))
            if e.drift:
                modes.append((1 / e.drift.time_constant_s, f"{where}.drift.time_constant_s", "as a rate"))
            if e.electrode_rc_s > 0:
                modes.append((1 / e.electrode_rc_s, f"{where}.electrode_rc_s", "as a rate"))
        for rate, field, other in modes:
            if not np.isfinite(rate):
                raise FieldProblem(field, f"{other}, makes eq. (4) overflow; check the value")
            if rate > top:
                raise FieldProblem(
                    field,
                    f"{other}, gives a mode of time constant {1 / rate:.3g} s; at Ts = {Ts:g} s the simulated "
                    f"plant would take {Ts * rate / 1.5:.3g} RK4 sub-steps per sample (at most {MAX_SUBSTEPS}: "
                    f"time constants down to {1 / top:.2g} s); check the value",
                )

    def _check_axes(self, names: list[str]) -> None:
        for i, name in enumerate(names):
            if name in names[:i]:
                raise FieldProblem(f"axes.{i}.name", f"axis name {name!r} is used twice; names must be unique")
        amp = self.rig.amplifier
        dac_max = max(abs(v) for v in self.rig.dac.range_v) * amp.gain / 1000.0
        reach = min(amp.output_limit_kv, dac_max)
        for i, a in enumerate(self.axes):
            if a.voltage_limit_kv > reach:
                raise FieldProblem(
                    f"axes.{i}.voltage_limit_kv",
                    f"{a.voltage_limit_kv} kV is above what the amplifier can output; allowed: <= {reach:g} kV",
                )

    def _check_experiments(self, nyq: float) -> None:
        sw, si = self.experiments.sweep, self.experiments.sinusoid
        if sw.f2 - sw.f1 / 2 >= nyq:
            raise FieldProblem(
                "experiments.sweep.f2", f"f2 - f1/2 = {sw.f2 - sw.f1 / 2:g} Hz must be below Nyquist {nyq:g} Hz"
            )
        for j, f in enumerate(si.frequencies_hz):
            if f >= nyq:
                raise FieldProblem(
                    f"experiments.sinusoid.frequencies_hz.{j}", f"{f:g} Hz must be below Nyquist {nyq:g} Hz"
                )
        vmin = min(a.voltage_limit_kv for a in self.axes)
        for where, what, peak in (
            ("experiments.sweep", "A1 + A2", sw.A1 + sw.A2),
            ("experiments.sinusoid", "B1 + B2", si.B1 + si.B2),
        ):
            if peak > vmin + 1e-12:
                raise FieldProblem(where, f"{what} = {peak:g} kV exceeds the voltage limit; allowed: <= {vmin:g} kV")

    def _check_plant(self, names: list[str]) -> None:
        n = len(self.axes)
        if self.plant.coupling is not None:
            c = self.plant.coupling
            if len(c) != n or any(len(r) != n for r in c):
                raise FieldProblem("plant.coupling", f"must be a {n}x{n} matrix (one row per axis)")
            if any(c[i][i] != 0 for i in range(n)):
                raise FieldProblem(
                    "plant.coupling", "must have zeros on its diagonal (an axis does not couple to itself)"
                )
        for i, a in enumerate(self.axes):
            for other in a.coupling or {}:
                if other not in names or other == a.name:
                    allowed = [m for m in names if m != a.name]
                    raise FieldProblem(
                        f"axes.{i}.coupling.{other}",
                        f"names {'the axis itself' if other == a.name else 'no axis'}; a coupling comes from another "
                        f"axis: {allowed}",
                    )
        for profile in ("lab", "paper"):
            for name in getattr(self.plant, profile):
                if name not in names:
                    raise FieldProblem(f"plant.{profile}.{name}", f"names no axis; the axes are {names}")

    def _check_identify(self, nyq: float) -> None:
        assert self.identify is not None
        n_fix = {f for f in self.identify.fixed if f[0] in "kt" and f[1:].isdigit()}
        n_id = len(self.identify.bounds.k)
        for a in self.axes:
            if n_fix and len(a.model.k) != n_id:
                raise FieldProblem(
                    "identify.fixed",
                    f"fixes a unit of a {n_id}-unit model, but axis {a.name}'s model has {len(a.model.k)} units",
                )
        for f in self.identify.frequencies_hz + self.identify.validation.frequencies_hz:
            if f >= nyq:
                raise FieldProblem("identify", f"frequency {f:g} Hz must be below Nyquist {nyq:g} Hz")

    def model_coupling(self) -> np.ndarray:
        """The model's cross-coupling (axes, axes, 2): ``[i, j] = (fraction, stiffness)`` of axis j onto axis i
        (``axes[i].coupling``; zeros where none is given)."""
        names = [a.name for a in self.axes]
        out = np.zeros((len(names), len(names), 2))
        for i, a in enumerate(self.axes):
            for other, c in (a.coupling or {}).items():
                out[i, names.index(other)] = (c.fraction, c.stiffness)
        return out

    def effects(self, axis: Axis) -> Unmodeled:
        """What the simulated plant adds to ``axis``'s eq. (4) model: the profile's effects (``lab``, ``paper``),
        or under ``twin`` the axis's own terms beyond eq. (4) (``axes[].beyond_eq4``: the model exactly)."""
        if self.plant.profile != "twin":
            return self.plant.effects(axis.name)
        extra = axis.beyond_eq4
        return Unmodeled(**dict(extra)) if extra else Unmodeled()  # its fields are a subset of Unmodeled's

    def effects_field(self, i: int) -> str:
        """Where axis ``i``'s ``effects`` are configured (for messages)."""
        prof = self.plant.profile
        return f"axes.{i}.beyond_eq4" if prof == "twin" else f"plant.{prof}.{self.axes[i].name}"

    def axis_key(self, axis: Axis) -> str:
        """The paper's column name for an axis: the case name, or case_axis for several axes."""
        return self.name if len(self.axes) == 1 else f"{self.name}_{axis.name}"

    def to_yaml(self) -> str:
        """The config as YAML (an axis without terms beyond eq. (4) written without its empty ``beyond_eq4``)."""
        data = self.model_dump(mode="json")
        for a in data["axes"]:
            if a.get("beyond_eq4") is None:
                a.pop("beyond_eq4", None)
        return yaml.safe_dump(data, sort_keys=False)

    @classmethod
    def from_yaml(cls, text: str, source: str) -> CaseConfig:
        """Validate a config given as YAML text (e.g. the ``config_yaml`` recorded in a run file)."""
        data = load_yaml(text, source)
        try:
            return cls.model_validate(data)
        except ValidationError as e:
            raise ConfigError(format_errors(source, e)) from None


def case_schema() -> str:
    """JSON Schema of a case config, for editors."""
    return json.dumps(CaseConfig.model_json_schema(), indent=2)


def _set_path(data: Any, path: list[str], value: Any, full: str) -> None:
    node = data
    for i, key in enumerate(path):
        last = i == len(path) - 1
        if isinstance(node, list):
            if not (key.isascii() and key.isdigit()) or int(key) >= len(node):
                raise ConfigError(f"--set {full}: '{key}' is not an index of a list of {len(node)}")
            if last:
                node[int(key)] = value
            else:
                node = node[int(key)]
        elif isinstance(node, dict):
            if last:
                node[key] = value
            else:
                node = node.setdefault(key, {})
        else:
            raise ConfigError(f"--set {full}: '{'.'.join(path[:i])}' is a value, not a section")


def apply_overrides(data: dict[str, Any], overrides: Sequence[str]) -> dict[str, Any]:
    """Apply ``key.sub.0.leaf=value`` overrides (values parsed as YAML) to raw config data."""
    for item in overrides:
        key, sep, raw = item.partition("=")
        if not sep or not key.strip():
            raise ConfigError(f"--set {item!r}: expected KEY=VALUE, e.g. plant.sensor.noise_std=0")
        try:
            value = load_yaml(raw, "value") if raw.strip() else None
        except ConfigError as e:
            why = str(e).partition("not valid YAML: ")[2] or str(e)
            raise ConfigError(f"--set {item!r}: value is not valid YAML ({why})") from None
        _set_path(data, key.strip().split("."), value, key.strip())
    return data


def _fields_at(loc: Sequence[int | str]) -> list[str]:
    """The field names of the config section at ``loc`` (list indexes and mapping keys stepped through)."""
    node: Any = CaseConfig
    for part in loc:
        if (
            isinstance(node, type)
            and issubclass(node, BaseModel)
            and isinstance(part, str)
            and part in node.model_fields
        ):
            node = node.model_fields[part].annotation
        else:
            return []
        while not (isinstance(node, type) and issubclass(node, BaseModel)):  # Optional, list[...], dict[str, ...]
            args = [a for a in typing.get_args(node) if a is not type(None)]
            if not args:
                return []
            node = args[-1]
    return list(node.model_fields) if isinstance(node, type) and issubclass(node, BaseModel) else []


def format_errors(source: str, err: ValidationError) -> str:
    """One message for a validation error: the source, then each field path with what is wrong."""
    lines = []
    for e in err.errors():
        loc = ".".join(str(p) for p in e["loc"])
        problem = e.get("ctx", {}).get("error")
        if isinstance(problem, FieldProblem):
            loc = f"{loc}.{problem.field}" if loc else problem.field
        loc = loc or "(top level)"
        msg = e["msg"].removeprefix("Value error, ")
        if e["type"] == "extra_forbidden":
            hint = did_you_mean(str(e["loc"][-1]), _fields_at(e["loc"][:-1]))
            msg = f"unknown field{hint} (not allowed; `dea schema` lists the fields)"
        elif e["type"] != "value_error" and "input" in e and not isinstance(e["input"], dict | list):
            msg += f" (got {e['input']!r})"
        lines.append(f"  {loc}: {msg}")
    return f"{source}: invalid config\n" + "\n".join(lines)


def packaged_case_path(name: str) -> Path:
    """The file of a packaged case."""
    if name not in CASES:
        raise ConfigError(f"--case {name!r}: unknown case{did_you_mean(name, CASES)}, choose one of {', '.join(CASES)}")
    return Path(str(resources.files("dea_cli") / "configs" / f"{name}.yaml"))


def _refuse_other_kinds(path: Path, source: str) -> None:
    """A run file or a CSV of records given where a case config belongs: say what the file is and where it goes."""
    try:
        with open(path, "rb") as fh:
            head = fh.read(8)
    except OSError:
        return  # read_text says what is wrong with it
    if head == b"\x89HDF\r\n\x1a\n" or path.suffix.lower() in (".h5", ".hdf5"):  # HDF5's signature, or its name
        raise ConfigError(
            f"{source}: a run file (HDF5), not a case config; to fit its records give it to `dea identify --data`, "
            "to build the controllers on the model it identified give it with --model (`dea show` lists what it "
            "holds); the config is a YAML file such as configs/conical.yaml, or use --case NAME"
        )
    if path.suffix.lower() in LAB_SUFFIXES:
        raise ConfigError(
            f"{source}: a file of records, not a case config; give it to `dea identify --data` beside a config "
            "(configs/conical.yaml) or --case NAME for the actuator it was recorded on"
        )


def _refuse_model_file(data: dict[str, Any], source: str) -> None:
    """A ``.model.yaml`` (what `dea identify` writes: only the axes' models) given where a config belongs."""
    axes = data.get("axes")
    if (
        set(data) == {"axes"}
        and isinstance(axes, list)
        and all(isinstance(a, dict) and "voltage_limit_kv" not in a for a in axes)
    ):
        raise ConfigError(
            f"{source}: an identified model (only `axes` with their models, as `dea identify` writes it), not a "
            "case config; give it with --model beside a config or --case NAME"
        )


def load_case(path: str | Path | None = None, *, case: str | None = None, overrides: Sequence[str] = ()) -> CaseConfig:
    """Load and validate a case from a YAML file or a packaged case name, with overrides applied.

    Parameters
    ----------
    path : str or Path, optional
        A case config YAML file (SI units, voltages in kV; `dea schema` prints its JSON Schema).
    case : str, optional
        A packaged case instead: one of ``CASES`` (planar, conical, mes, 2dof).
    overrides : sequence of str
        ``KEY.PATH=VALUE`` overrides (values parsed as YAML; list items by index, e.g. ``axes.0.model.m=0.02``).

    Returns
    -------
    CaseConfig
        The validated case (frozen). A bad file raises ``ConfigError`` naming the
        file, the field and what is allowed.

    Examples
    --------
    >>> import dea_cli as dea
    >>> case = dea.load_case(case="conical")
    >>> case.name, [a.name for a in case.axes], case.rig.Ts
    ('conical', ['x'], 0.001)
    >>> dea.load_case(case="conical", overrides=["identify.trials=64"]).identify.trials
    64

    See Also
    --------
    [`CaseConfig`][dea_cli.CaseConfig]: what a case holds; the [config reference](../reference/config.md): every field.
    """
    if (path is None) == (case is None):
        raise ConfigError("give either a config file or --case NAME (" + ", ".join(CASES) + ")")
    p = packaged_case_path(case) if case is not None else Path(path)  # type: ignore[arg-type]
    source = str(path) if path is not None else f"--case {case}"
    _refuse_other_kinds(p, source)
    data = load_yaml(read_text(p, source), source)
    if not isinstance(data, dict):
        raise ConfigError(f"{source}: a config must be a YAML mapping with the sections of `dea schema`")
    _refuse_model_file(data, source)
    data = apply_overrides(data, overrides)
    try:
        return CaseConfig.model_validate(data)
    except ValidationError as e:
        msg = format_errors(source, e)
        if overrides:
            msg += "\n  (with overrides: " + ", ".join(overrides) + ")"
        raise ConfigError(msg) from None
