"""Reference frame and angle conventions.

Local inertial frame: x north, y east, z up (altitude), metres. Course ψ is measured
clockwise from north (so ẋ = v cosψ cosθ, ẏ = v sinψ cosθ), pitch θ positive nose up, radians.
Headings are kept unwrapped in the state; every difference of angles goes through `wrap`.
"""

import math

from ppcrl.core.jit import jit_inline

TWO_PI = 2.0 * math.pi
#: 1/(2π): `wrap` multiplies by it (a division would cost ≈ 16 cycles per vector in the
#: tile kernel's lane loops; the result differs only where a + π is within rounding of a
#: multiple of 2π)
INV_TWO_PI = 1.0 / TWO_PI


@jit_inline
def wrap(a: float) -> float:
    """Wrap an angle (rad) to [-π, π)."""
    return a - TWO_PI * math.floor((a + math.pi) * INV_TWO_PI)
