"""Reference frame and angle conventions.

Local inertial frame: x north, y east, z up (altitude), metres. Course ψ is measured
clockwise from north (so ẋ = v cosψ cosθ, ẏ = v sinψ cosθ), pitch θ positive nose up, radians.
Headings are kept unwrapped in the state; every difference of angles goes through `wrap`.
"""

import math

from ppcrl.core.jit import jit_inline

TWO_PI = 2.0 * math.pi


@jit_inline
def wrap(a: float) -> float:
    """Wrap an angle (rad) to [-π, π)."""
    return a - TWO_PI * math.floor((a + math.pi) / TWO_PI)
