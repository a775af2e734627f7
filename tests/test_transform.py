"""Funnel and error transformation (eqs. 7-9) against closed forms and finite differences."""

import math

import numpy as np
import pytest

from ppcrl.core.funnel import Q_EDGE, funnel, gamma, transform


def test_funnel_values_and_rate() -> None:
    z, zd = funnel(0.0, 4.0, 0.2, 0.5)
    assert z == pytest.approx(4.0) and zd == pytest.approx(-0.5 * 3.8)
    z, _ = funnel(1e6, 4.0, 0.2, 0.5)
    assert z == pytest.approx(0.2)
    h = 1e-6
    num = (funnel(2.0 + h, 4.0, 0.2, 0.5)[0] - funnel(2.0 - h, 4.0, 0.2, 0.5)[0]) / (2 * h)
    assert funnel(2.0, 4.0, 0.2, 0.5)[1] == pytest.approx(num, rel=1e-7)


@pytest.mark.parametrize("omega", [-3.5, -1.0, 0.0, 0.3, 2.9])
def test_transform_is_two_artanh_and_nu_is_its_derivative(omega: float) -> None:
    zeta = 4.0
    e, nu, q = transform(omega, zeta)
    assert q == pytest.approx(omega / zeta)
    assert e == pytest.approx(math.log((zeta + omega) / (zeta - omega)))
    assert e == pytest.approx(2 * math.atanh(omega / zeta))
    h = 1e-6
    num = (transform(omega + h, zeta)[0] - transform(omega - h, zeta)[0]) / (2 * h)
    assert nu == pytest.approx(num, rel=1e-6)
    assert nu == pytest.approx(2 * zeta / (zeta**2 - omega**2))


def test_time_derivative_is_gamma_plus_nu_omega_dot() -> None:
    """ė = Γ + ν ω̇ along ω(t) = 1.5 sin t inside ζ(t) = 3.8 e^(−0.5t) + 0.2 (on [0, 1])."""

    def e_of(t: float) -> float:
        return transform(1.5 * math.sin(t), funnel(t, 4.0, 0.2, 0.5)[0])[0]

    for t in (0.1, 0.5, 0.9):
        z, zd = funnel(t, 4.0, 0.2, 0.5)
        w, wd = 1.5 * math.sin(t), 1.5 * math.cos(t)
        h = 1e-6
        num = (e_of(t + h) - e_of(t - h)) / (2 * h)
        _, nu, _ = transform(w, z)
        assert gamma(w, z, zd) + nu * wd == pytest.approx(num, rel=1e-6)


@pytest.mark.parametrize("omega", [4.0, -4.0, 4.0000001, 10.0, -1e300, 1e300])
def test_transform_is_finite_at_and_beyond_the_edge(omega: float) -> None:
    e, nu, q = transform(omega, 4.0)
    assert np.isfinite([e, nu]).all()
    assert abs(q) >= 1.0  # reported as a violation by the caller
    assert abs(e) == pytest.approx(math.log((2 - Q_EDGE) / Q_EDGE), rel=1e-6)
