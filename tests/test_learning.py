"""Learning laws (21), (23), (28) against their closed form for a fixed basis (notes §2.13)."""

import math

import numpy as np
import pytest

from ppcrl.core.actor_critic import actor_output, adaptive_step, closed_form, learn_step
from ppcrl.core.rbf import basis, diagonal_centres


def _phi() -> np.ndarray:
    centres = diagonal_centres(7, 1.0)
    phi = np.zeros(7)
    basis(np.array([0.3, -0.2, 0.5]), centres, np.full(7, 2.0), phi)
    return phi


def test_basis_matches_definition() -> None:
    centres = diagonal_centres(7, 1.0)
    assert np.allclose(centres[:, 0], np.arange(-3, 4))
    e = np.array([0.3, -0.2, 0.5])
    out = np.zeros(7)
    s = basis(e, centres, np.full(7, 2.0), out)
    ref = np.exp(-np.sum((e - centres) ** 2, axis=1) / 8.0)
    assert np.allclose(out, ref) and s == pytest.approx(ref @ ref)


@pytest.mark.parametrize(("k_a", "k_c"), [(1.0, 0.8), (1.2, 0.8), (1.0, 0.4)])
def test_stepping_matches_closed_form(k_a: float, k_c: float) -> None:
    rng = np.random.default_rng(3)
    phi = _phi()
    ca0, cc0 = rng.normal(size=(7, 3)), rng.normal(size=(7, 3))
    ca, cc = ca0.copy(), cc0.copy()
    dt, steps = 0.01, 500
    for _ in range(steps):
        learn_step(phi, float(phi @ phi), ca, cc, k_a, k_c, dt)
    ca_t, cc_t = closed_form(phi, ca0, cc0, k_a, k_c, dt * steps)
    assert np.allclose(ca, ca_t, atol=1e-12) and np.allclose(cc, cc_t, atol=1e-12)
    # the components orthogonal to φ do not move
    u = phi / np.linalg.norm(phi)
    proj = np.eye(7) - np.outer(u, u)
    assert np.allclose(proj @ ca, proj @ ca0) and np.allclose(proj @ cc, proj @ cc0)


def test_stepping_matches_euler_of_the_printed_laws_for_small_dt() -> None:
    """The exact step agrees with a fine explicit Euler integration of (21) and (23)."""
    phi = _phi()
    rng = np.random.default_rng(4)
    ca0, cc0 = rng.normal(size=(7, 3)), rng.normal(size=(7, 3))
    k_a, k_c = 1.0, 0.8
    ca, cc = ca0.copy(), cc0.copy()
    learn_step(phi, float(phi @ phi), ca, cc, k_a, k_c, 0.5)
    ea, ec = ca0.copy(), cc0.copy()
    pp = np.outer(phi, phi)
    h = 1e-5
    for _ in range(50_000):
        ea, ec = ea - h * pp @ (k_a * (ea - ec) + k_c * ec), ec - h * k_c * pp @ ec
    assert np.allclose(ca, ea, atol=1e-5) and np.allclose(cc, ec, atol=1e-5)


def test_adaptive_law_exact_for_held_drive() -> None:
    b, dt, drive = 0.5, 0.01, 0.3
    x = 0.0
    for _ in range(1000):
        x = adaptive_step(x, drive, b, dt, math.exp(-b * dt))
    assert x == pytest.approx(drive / b * (1 - math.exp(-b * 10.0)), rel=1e-12)
    assert adaptive_step(1.0, 2.0, 0.0, 0.1, 1.0) == pytest.approx(1.2)


def test_actor_output() -> None:
    phi = _phi()
    ca = np.arange(21.0).reshape(7, 3)
    out = np.zeros(3)
    actor_output(phi, ca, out)
    assert np.allclose(out, ca.T @ phi)
