"""Identified models as config sections, and back: an identification's models written as a config's `axes`
entries (`dea identify`'s ``.model.yaml``, ``--write-config``), and a case given the models of an identification
(``--model``: an identify run file, its ``.model.yaml`` or a config)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import yaml

from ..config.case import CaseConfig
from ..config.yamlfile import load_yaml
from ..errors import ConfigError, DataError
from ..identify.coupling import CouplingFit
from ..identify.search import Identification
from ..identify.structure import mode_summary
from ..model import SCALAR_NAMES, ModelParameters

__all__ = [
    "axis_entry",
    "beyond_section",
    "case_with_models",
    "coupling_sections",
    "identified_case",
    "identified_models",
    "model_section",
    "models_in",
]


def _rounded(v: float, digits: int) -> float:
    return float(f"{v:.{digits}g}")


def model_section(mp: ModelParameters, digits: int = 6) -> dict[str, Any]:
    """An identified model as a config `model` section (rounded to ``digits`` significant digits)."""

    def r(v: float) -> float:
        return _rounded(v, digits)

    d: dict[str, Any] = {s: r(getattr(mp, s)) for s in SCALAR_NAMES}
    d["k"] = [r(v) for v in mp.k]
    d["eta"] = [r(v) for v in mp.eta]
    return d


def beyond_section(mp: ModelParameters, digits: int = 6) -> dict[str, Any] | None:
    """An identified model's terms beyond eq. (4) as a config `beyond_eq4` section (None without any)."""
    if not (mp.cubic or mp.second_mode or mp.hysteresis):
        return None

    def r(v: float) -> float:
        return _rounded(v, digits)

    d: dict[str, Any] = {"cubic": r(mp.cubic)}
    if mp.second_mode:
        mode = mode_summary(mp)
        d["second_mode"] = {k: r(mode[k]) for k in ("frequency_hz", "damping_ratio", "mass_ratio")}
    if mp.hysteresis:
        d["hysteresis"] = {"stiffness": r(mp.hysteresis[0]), "yield_m": r(mp.hysteresis[1])}
    return d


def axis_entry(res: Identification) -> dict[str, Any]:
    """One identified axis as a config `axes` entry's model part: its `model` and, when found, `beyond_eq4`."""
    entry: dict[str, Any] = {"name": res.axis, "model": model_section(res.model)}
    extra = beyond_section(res.model)
    return entry | ({"beyond_eq4": extra} if extra else {})


def coupling_sections(
    fits: Sequence[CouplingFit], names: Sequence[str], source: str = "", digits: int = 6
) -> dict[str, dict[str, Any]]:
    """Identified couplings as config `axes[].coupling` sections, per axis name they act on: per other axis its
    fraction (with its 95 % interval) and, where identified, its stiffness."""

    def r(v: float) -> float:
        return _rounded(v, digits)

    out: dict[str, dict[str, Any]] = {}
    for f in fits:
        entry: dict[str, Any] = {"fraction": r(f.value("fraction"))}
        if "stiffness" in f.names:
            entry["stiffness"] = r(f.value("stiffness"))
        i = f.names.index("fraction")
        entry["ci95"] = [r(f.low95[i]), r(f.high95[i])]
        if source:
            entry["source"] = source
        out.setdefault(names[f.onto], {})[names[f.source]] = entry
    return out


def identified_case(
    case: CaseConfig, results: Sequence[Identification], couplings: Sequence[CouplingFit] = ()
) -> CaseConfig:
    """The config with each identified axis's model (and its terms beyond eq. (4), or none) replaced, and the
    couplings identified (``coupling_sections``) as its axes' ``coupling``."""
    data = case.model_dump(mode="json")
    by_axis = {r.axis: axis_entry(r) for r in results}
    coupled = coupling_sections(couplings, [a.name for a in case.axes], "dea identify")
    for a in data["axes"]:
        if a["name"] in by_axis:
            a["model"], a["beyond_eq4"] = by_axis[a["name"]]["model"], by_axis[a["name"]].get("beyond_eq4")
        if couplings:
            a["coupling"] = coupled.get(a["name"])
    return CaseConfig.model_validate(data)


AxisModels = dict[str, tuple[dict[str, Any], dict[str, Any] | None, dict[str, Any] | None]]
"""Per axis name, its ``(model, beyond_eq4, coupling)`` sections."""


def models_in(text: str, label: str) -> AxisModels:
    """The models of a YAML text with ``axes: [{name, model[, beyond_eq4, coupling]}, ...]`` (an identify run's
    ``identified_models_yaml``, a ``.model.yaml``, a config); ``label`` names it in errors."""
    expected = "an identify run (.h5), its .model.yaml, or a config: YAML with `axes: [{name, model}, ...]`"
    try:
        doc = load_yaml(text, label)
        return {a["name"]: (a["model"], a.get("beyond_eq4"), a.get("coupling")) for a in doc.get("axes", [])}
    except ConfigError as e:
        raise DataError(f"{e}; expected {expected}") from None
    except (AttributeError, TypeError, KeyError):
        raise DataError(f"{label}: not {expected}") from None


def identified_models(source: Path, option: str = "--model") -> AxisModels:
    """The models an identification gives (``models_in``): from an identify run file (.h5), its ``.model.yaml``, or
    a config (``option``: what errors name it by)."""
    from ..io.runfile import read_run

    if source.suffix == ".h5":
        run = read_run(source, with_data=False)
        text = run.attrs.get("identified_models_yaml")
        if not text:
            raise DataError(f"{option} {source}: not an identify run (no identified_models_yaml)")
    else:
        try:
            text = source.read_text()
        except OSError as e:
            raise DataError(f"{option} {source}: cannot read ({e})") from None
    return models_in(text, f"{option} {source}")


def case_with_models(case: CaseConfig, source: Path) -> CaseConfig:
    """``case`` with its axes' models (their terms beyond eq. (4), their coupling) taken from an identification: an
    identify run file (.h5), its ``.model.yaml``, or a config; every axis of ``case`` must be covered."""
    axes = identified_models(source)
    names = [a.name for a in case.axes]
    missing = [n for n in names if n not in axes]
    if missing:
        raise DataError(f"--model {source}: no model for axis {', '.join(missing)}")
    extra = [n for n in axes if n not in names]
    if extra:
        raise DataError(
            f"--model {source}: models axes {', '.join(axes)}, but case {case.name} has {', '.join(names)}; give a "
            "model of this case's axes"
        )
    data = case.model_dump(mode="json")
    for a in data["axes"]:
        a["model"], a["beyond_eq4"], a["coupling"] = axes[a["name"]]
    return CaseConfig.from_yaml(yaml.safe_dump(data), f"--model {source}")
