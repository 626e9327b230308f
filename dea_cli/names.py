"""The names a user picks from (packaged cases, plant profiles, figure formats, interval methods, exportable
controllers), importable with the standard library alone: the command line's help reads them before it parses,
and the configs validate against them."""

from __future__ import annotations

from importlib import resources

__all__ = [
    "CASES",
    "DEFAULT_CASE",
    "EXPORTABLE",
    "FORMATS",
    "INTERVAL_METHODS",
    "LAB_SUFFIXES",
    "PROFILES",
    "SAMPLER_NAMES",
    "STRUCTURES",
    "TEXT_SUFFIXES",
    "VELOCITY_ESTIMATORS",
]


def _packaged_cases() -> tuple[str, ...]:
    """The cases shipped in the package: one YAML file each in ``dea_cli/configs`` (a new case is a new file)."""
    root = resources.files("dea_cli") / "configs"
    return tuple(sorted(p.name.removesuffix(".yaml") for p in root.iterdir() if p.name.endswith(".yaml")))


CASES = _packaged_cases()
"""The packaged cases, by name (``--case NAME``)."""

DEFAULT_CASE = "conical"
"""The case an experiment command runs when given neither a config nor ``--case`` (it says so)."""

PROFILES = ("twin", "lab", "paper")
"""Profiles of the simulated plant (`--profile`)."""

FORMATS = ("png", "svg", "pdf")
"""Figure file formats (``--format``)."""

INTERVAL_METHODS = ("linearized", "bootstrap")
"""How `dea identify` gives its 95% intervals (`identify.intervals`, `--intervals`)."""

STRUCTURES = ("fixed", "auto")
"""How `dea identify` chooses the model's structure (`identify.structure`, `--structure`)."""

EXPORTABLE = (
    *("eerlsmc", "eerlsmc_xr", "eerlsmc_dob", "eerlsmc_dob_i", "eerlsmc_adaptive", "eerlsmc_hyst", "eerlsmc_coupl"),
)
"""Controllers with a C twin (the EERLSMC's gain sets too: ``eerlsmc:table_iii``, ``eerlsmc:retuned``)."""

TEXT_SUFFIXES = (".csv", ".tsv", ".txt")
"""Suffixes of a lab's data files read as delimited text (``,`` ``;`` or tab, sniffed)."""

LAB_SUFFIXES = (*TEXT_SUFFIXES, ".mat", ".tdms")
"""Suffixes of a lab's data files (``dea_cli.io.labfiles.open_lab_file``; a config refuses them by name)."""

SAMPLER_NAMES = ("tpe", "gp", "cmaes")
"""Optuna samplers of identification (`identify.sampler`, `--sampler`; ``dea_cli.identify.study.samplers.SAMPLERS``)."""

VELOCITY_ESTIMATORS = ("backward", "alpha_beta")
"""The observer's velocity estimators by name (`control.velocity`; ``dea_cli.control.observer.make_velocity``)."""
