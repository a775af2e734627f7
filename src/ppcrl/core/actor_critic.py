"""Simplified actor–critic learning laws (21), (23) and adaptive law (28).

  critic  χ̂̇_c = −k_c φφᵀ χ̂_c                         (21)
  actor   χ̂̇_a = −φφᵀ (k_a (χ̂_a − χ̂_c) + k_c χ̂_c)       (23)
  robust  Ψ̂̇  = −b Ψ̂ + eᵀe ‖φ‖² / (2a²)                 (28, with 2a² for the printed 2a)

Weights are (L, m): one column per controlled error component. Over one control step the
basis φ is held (the command is held too), and for fixed φ these linear laws have the exact
solution used here (notes §2.13): along u = φ/‖φ‖, with s = ‖φ‖², C = uᵀχ̂_c, A = uᵀχ̂_a,
  C(t) = C e^(−k_c s t),   A(t) = (A − C) e^(−k_a s t) + C e^(−k_c s t),
and components orthogonal to φ do not move. Stepping with this zero-order-hold solution is
exact for the held φ, unconditionally stable, and matches the closed form in the tests.
"""

import math

import numpy as np

from ppcrl.core.jit import jit, jit_inline, jit_internal
from ppcrl.core.libm import exp


@jit
def learn_step(
    phi: np.ndarray, s: float, ca: np.ndarray, cc: np.ndarray, k_a: float, k_c: float, dt: float
) -> None:
    """Advance actor ca and critic cc (both (L, m), updated in place) by dt for held φ (L,).

    The engine's step does the same for m = 3 on its record (`ppcrl.core.step.learn`).
    """
    if s <= 0.0:
        return
    ea, ec, inv = learn_factors(s, k_a, k_c, dt)
    for k in range(ca.shape[1]):
        a_comp = 0.0
        c_comp = 0.0
        for j in range(phi.shape[0]):
            a_comp += phi[j] * ca[j, k]
            c_comp += phi[j] * cc[j, k]
        da, dc = _learn_delta(a_comp, c_comp, inv, ea, ec)
        for j in range(phi.shape[0]):
            ca[j, k] += phi[j] * da
            cc[j, k] += phi[j] * dc


@jit_internal
def learn_factors(s, k_a, k_c, dt):
    """(e^(−k_a s dt), e^(−k_c s dt), 1/‖φ‖) of the exact step for s = ‖φ‖² > 0."""
    return exp(-k_a * s * dt), exp(-k_c * s * dt), 1.0 / math.sqrt(s)


@jit_internal
def _learn_delta(a_comp, c_comp, inv, ea, ec):
    """Weight increments along φ for one column: components A, C along u = φ/‖φ‖ move to
    A' = (A − C) e^(−k_a s dt) + C', C' = C e^(−k_c s dt); returns (A' − A, C' − C)/‖φ‖."""
    a_comp *= inv
    c_comp *= inv
    c_new = c_comp * ec
    a_new = (a_comp - c_comp) * ea + c_new
    return (a_new - a_comp) * inv, (c_new - c_comp) * inv


@jit_inline
def adaptive_step(psi_hat: float, drive: float, b: float, dt: float, decay: float) -> float:
    """Ψ̂ after one step dt of Ψ̂̇ = −bΨ̂ + drive with drive held; decay = e^(−b dt)."""
    if b > 0.0:
        return psi_hat * decay + drive * (1.0 - decay) / b
    return psi_hat + drive * dt


@jit
def actor_output(phi: np.ndarray, ca: np.ndarray, out: np.ndarray) -> None:
    """out[k] = (χ̂_aᵀ φ)_k for weights (L, m)."""
    for k in range(ca.shape[1]):
        acc = 0.0
        for j in range(phi.shape[0]):
            acc += ca[j, k] * phi[j]
        out[k] = acc


def closed_form(
    phi: np.ndarray, ca0: np.ndarray, cc0: np.ndarray, k_a: float, k_c: float, t: float
) -> tuple[np.ndarray, np.ndarray]:
    """Exact (χ̂_a(t), χ̂_c(t)) for a fixed φ: the test oracle of notes §2.13 (NumPy)."""
    s = float(phi @ phi)
    u = phi / math.sqrt(s)
    c0 = u @ cc0
    a0 = u @ ca0
    c_t = c0 * math.exp(-k_c * s * t)
    a_t = (a0 - c0) * math.exp(-k_a * s * t) + c_t
    return ca0 + np.outer(u, a_t - a0), cc0 + np.outer(u, c_t - c0)
