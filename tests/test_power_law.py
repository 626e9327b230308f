"""Power-law viscoelasticity as Maxwell units: the Prony series against the truncated spectrum's closed forms,
and a config's power law reaching the simulated plant."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import quad
from scipy.special import gammainc

from dea_cli.backends.sim import plant_arrays
from dea_cli.config import CaseConfig, load_case
from dea_cli.identify.compare import relaxation_modulus
from dea_cli.model import ModelParameters
from dea_cli.model.power_law import power_law_units

LO, HI = 2e-3, 300.0


def _exact_relaxation(k: float, alpha: float, t: np.ndarray) -> np.ndarray:
    """k t^-alpha [P(alpha, t / tau_min) - P(alpha, t / tau_max)]: the spectrum k tau^-alpha / Gamma(alpha) kept
    between tau_min and tau_max, integrated in closed form."""
    return k * t**-alpha * (gammainc(alpha, t / LO) - gammainc(alpha, t / HI))


def _exact_modulus(k: float, alpha: float, w: float) -> complex:
    """The same spectrum's complex modulus, integral of H(tau) i w tau / (1 + i w tau) over ln tau (quadrature)."""

    def part(f: object) -> float:
        return quad(f, math.log(LO), math.log(HI), limit=400)[0]  # type: ignore[arg-type]

    def h(lt: float) -> complex:
        tau = math.exp(lt)
        return k * tau**-alpha / math.gamma(alpha) * (1j * w * tau / (1 + 1j * w * tau))

    return complex(part(lambda lt: h(lt).real), part(lambda lt: h(lt).imag))


@pytest.mark.parametrize("alpha", [0.1, 0.4, 0.8])
def test_the_units_relax_as_the_truncated_power_law(alpha: float) -> None:
    units = power_law_units(7.0, alpha, LO, HI)
    k, eta = zip(*units)
    relaxing = ModelParameters(m=1.0, eta0=0.0, p=0.0, q=0.0, a=0.0, b=0.0, c=1.0, k=k, eta=eta)  # the units alone
    t = np.logspace(math.log10(LO), math.log10(HI), 80)
    ratio = relaxation_modulus(relaxing, t) / _exact_relaxation(7.0, alpha, t)
    assert np.all(np.abs(ratio - 1) < 0.07)  # the series' ripple, largest at the spectrum's ends
    inner = (t > 10 * LO) & (t < HI / 10)
    assert np.all(np.abs(ratio[inner] - 1) < 0.02)


@pytest.mark.parametrize("alpha", [0.1, 0.4, 0.8])
def test_the_units_complex_modulus_is_the_spectrums(alpha: float) -> None:
    units = power_law_units(7.0, alpha, LO, HI)
    for f in (0.1, 1.0, 10.0):
        w = 2 * math.pi * f
        series = sum(k * 1j * w * (e / k) / (1 + 1j * w * e / k) for k, e in units)
        exact = _exact_modulus(7.0, alpha, w)
        assert abs(series / exact - 1) < 0.01


def test_a_configs_power_law_reaches_the_simulated_plant() -> None:
    case = load_case(case="conical")
    data = case.model_dump(mode="json")
    data["plant"]["profile"] = "paper"
    before = plant_arrays(CaseConfig.model_validate(data))
    data["plant"]["paper"]["x"]["power_law"] = {"k": 20.0, "exponent": 0.3}
    after = plant_arrays(CaseConfig.model_validate(data))
    units = power_law_units(20.0, 0.3, 0.002, 300.0)
    n = before.n_units
    assert after.n_units == n + len(units)
    np.testing.assert_allclose(after.k[0, n:], [u[0] for u in units])
    np.testing.assert_allclose(after.eta[0, n:], [u[1] for u in units])
    np.testing.assert_array_equal(after.k[0, :n], before.k[0])


def test_bad_arguments_are_refused() -> None:
    with pytest.raises(ValueError, match="exponent"):
        power_law_units(1.0, 1.2, LO, HI)
    with pytest.raises(ValueError, match="tau_min_s < tau_max_s"):
        power_law_units(1.0, 0.5, HI, LO)
