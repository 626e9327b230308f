"""The backend contract (dea_cli.rig.contract) against every backend shipped: the simulated rig, paced and not,
and the example DAQ backend a lab copies; and a broken backend is told which clause it breaks."""

from __future__ import annotations

import importlib.util
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest

from dea_cli.backends.sim import SimRig
from dea_cli.config import load_case
from dea_cli.rig import Reading, Rig
from dea_cli.rig.contract import ContractViolation, check_backend
from dea_cli.rig.pacing import PacedRig, RealtimePolicy

ROOT = Path(__file__).resolve().parents[1]


def _example_daq() -> Callable:  # type: ignore[type-arg]
    spec = importlib.util.spec_from_file_location("dea_example_backend", ROOT / "examples" / "hardware_backend.py")
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod.open_daq_rig


@pytest.mark.parametrize(
    "backend", ["sim", pytest.param("sim paced", marks=[pytest.mark.slow, pytest.mark.realtime]), "example daq"]
)
@pytest.mark.parametrize("case_name", ["conical", "2dof"])
def test_shipped_backends_keep_the_contract(backend: str, case_name: str) -> None:
    case = load_case(case=case_name)
    factories = {
        "sim": lambda: SimRig(case),
        "sim paced": lambda: PacedRig(SimRig(case), RealtimePolicy(max_late_fraction=1.0)),  # paced, never stopped
        "example daq": lambda: _example_daq()(case),
    }
    check_backend(factories[backend], case)


@pytest.mark.slow
@pytest.mark.realtime
def test_the_udp_backend_keeps_the_contract() -> None:
    """Through `dea rig-serve` on the loopback (the reference real-time target)."""
    from udpserve import serving

    from dea_cli.backends.udp import UdpRig

    case = load_case(case="conical")
    with serving(seconds=60) as (port, _):
        check_backend(lambda: UdpRig(case, "127.0.0.1", port), case)


class _NonZeroAtRest(SimRig):
    def arm(self) -> Reading:
        r = super().arm()
        return Reading(r.x, np.full_like(r.u, 0.2), r.in_range, r.extras)


class _Pulls(SimRig):
    def make_step(self, u_kv: np.ndarray) -> Reading:
        r = super().make_step(u_kv)
        return Reading(-np.abs(r.x) - 1e-6, r.u, r.in_range, r.extras)


@pytest.mark.parametrize(("broken", "clause"), [(_NonZeroAtRest, "arm()"), (_Pulls, "response")])
def test_a_broken_backend_is_told_the_clause(broken: type[Rig], clause: str) -> None:
    case = load_case(case="conical")
    with pytest.raises(ContractViolation, match=clause.replace("(", r"\(").replace(")", r"\)")):
        check_backend(lambda: broken(case), case)  # type: ignore[call-arg]
