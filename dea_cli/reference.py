"""The paper's published values (Tables I-V), for comparison only: they are never used as results."""

from __future__ import annotations

from functools import cache
from importlib import resources
from typing import Any

import yaml

__all__ = ["paper_table_ii", "paper_values"]


@cache
def paper_values() -> dict[str, Any]:
    """Tables I-V as printed in the paper (``dea_cli/paper_values.yaml``)."""
    return yaml.safe_load((resources.files("dea_cli") / "paper_values.yaml").read_text())


def paper_table_ii(axis_key: str) -> dict[float, tuple[float, float]]:
    """Table II (model prediction errors): frequency (Hz) -> (e_m, e_rms) in %, for an axis key such as
    ``conical`` or ``2dof_x``; empty when the paper has no such column."""
    t = paper_values()["table_II_prediction_errors"]
    if axis_key not in t:
        return {}
    col = t[axis_key]
    return {float(f): (float(m), float(r)) for f, m, r in zip(t["frequencies_hz"], col["e_m"], col["e_rms"])}
