"""Bounded additive disturbance l(t) of eq. (1), per follower and axis.

l_k(t) = C_k + Σ_{m<3} A_km sin(2π f_km t + φ_km)  (m/s). 'constant' uses C only,
'sinusoidal' one term per axis, 'random' three seeded terms of amplitude A/3 each, so
|l_k| ≤ A_k always. Parameters live in rows DIST.. of the per-agent array P.
"""

import math

from ppcrl.core import layout as L
from ppcrl.core.jit import jit_inline
from ppcrl.core.libm import sin


@jit_inline
def additive(p, i, t):
    """(l_x, l_y, l_z) at time t (s) for agent column i of P."""
    out0 = p[L.DIST_C, i]
    out1 = p[L.DIST_C + 1, i]
    out2 = p[L.DIST_C + 2, i]
    for m in range(3):
        j0 = 3 * 0 + m
        j1 = 3 * 1 + m
        j2 = 3 * 2 + m
        out0 += p[L.DIST_A + j0, i] * sin(
            2.0 * math.pi * p[L.DIST_F + j0, i] * t + p[L.DIST_PH + j0, i]
        )
        out1 += p[L.DIST_A + j1, i] * sin(
            2.0 * math.pi * p[L.DIST_F + j1, i] * t + p[L.DIST_PH + j1, i]
        )
        out2 += p[L.DIST_A + j2, i] * sin(
            2.0 * math.pi * p[L.DIST_F + j2, i] * t + p[L.DIST_PH + j2, i]
        )
    return out0, out1, out2
