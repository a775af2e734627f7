"""Gaussian radial basis (Appendix A): φ_j(e) = exp(−‖e − c_j‖² / (2 b_j²)).

Evaluated as exp(‖e − c_j‖² · g_j) with the node gain g_j = −1/(2 b_j²) (`node_gain`), which
takes the division out of the per-step work; every path uses these functions.
"""

import numpy as np

from ppcrl.core.jit import jit, jit_internal
from ppcrl.core.libm import exp


@jit
def basis(e: np.ndarray, centres: np.ndarray, widths: np.ndarray, out: np.ndarray) -> float:
    """Fill out[j] = φ_j(e) for centres (L, d), widths (L,), e (d,); return s = ‖φ‖²."""
    s = 0.0
    for j in range(centres.shape[0]):
        d2 = 0.0
        for k in range(e.shape[0]):
            dk = e[k] - centres[j, k]
            d2 += dk * dk
        p = exp(d2 * node_gain(widths[j]))
        out[j] = p
        s += p * p
    return s


@jit_internal
def node_gain(width: float) -> float:
    """g_j = −1/(2 b_j²) for a node of width b_j."""
    return -1.0 / (2.0 * width * width)


@jit_internal
def node3(e0: float, e1: float, e2: float, c0: float, c1: float, c2: float, gain: float) -> float:
    """φ_j for d = 3: one node with centre (c0, c1, c2) and gain g_j = `node_gain(b_j)`."""
    d2 = 0.0
    dk = e0 - c0
    d2 += dk * dk
    dk = e1 - c1
    d2 += dk * dk
    dk = e2 - c2
    d2 += dk * dk
    return exp(d2 * gain)


def diagonal_centres(nodes: int, spacing: float, dim: int = 3) -> np.ndarray:
    """Centres c_j = (j − (L+1)/2)·spacing·[1, …, 1], j = 1..L (L = 7 gives (j − 4)·1)."""
    offs = (np.arange(1, nodes + 1) - (nodes + 1) / 2.0) * spacing
    return np.repeat(offs[:, None], dim, axis=1).astype(np.float64)
