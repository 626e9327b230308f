"""Parameter identification of eq. (4) (Section IV-B ii): the parameter space, the loss of eq. (33), the
Bayesian search (optuna), the least-squares refinement, the linearized uncertainty and the parametric bootstrap
(``with_bootstrap``). No config needed."""

from __future__ import annotations

from typing import TYPE_CHECKING

from ..lazy import lazy_exports

if TYPE_CHECKING:
    from .arrays import identify_model
    from .bootstrap import with_bootstrap
    from .fitting import DEFAULT_BOUNDS, Fit, ParameterSpace, Record, loss, refine, search_space
    from .intervals import Combination, Uncertainty, uncertainty
    from .search import Identification, SearchOptions, identify_records
    from .study.samplers import SAMPLER_NAMES, SAMPLERS, make_sampler

_EXPORTS = {
    "identify_model": "arrays",
    "with_bootstrap": "bootstrap",
    "DEFAULT_BOUNDS": "fitting",
    "Fit": "fitting",
    "ParameterSpace": "fitting",
    "Record": "fitting",
    "loss": "fitting",
    "refine": "fitting",
    "search_space": "fitting",
    "Combination": "intervals",
    "Uncertainty": "intervals",
    "uncertainty": "intervals",
    "SAMPLER_NAMES": "study.samplers",
    "SAMPLERS": "study.samplers",
    "make_sampler": "study.samplers",
    "Identification": "search",
    "SearchOptions": "search",
    "identify_records": "search",
}
"""Each public name, and the submodule it comes from (imported when the name is first read)."""
__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS, globals())

__all__ = [
    "DEFAULT_BOUNDS",
    "SAMPLERS",
    "SAMPLER_NAMES",
    "Combination",
    "Fit",
    "Identification",
    "ParameterSpace",
    "Record",
    "SearchOptions",
    "Uncertainty",
    "identify_model",
    "identify_records",
    "loss",
    "make_sampler",
    "refine",
    "search_space",
    "uncertainty",
    "with_bootstrap",
]
