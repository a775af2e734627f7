"""Counter-based random numbers: the same (key, counter) gives the same draw on any thread,
chunking or worker count, which keeps batched and distributed runs bit-for-bit repeatable."""

import math

import numpy as np

from ppcrl.core.jit import jit_inline
from ppcrl.core.libm import cos, log

_M1 = np.uint64(0xBF58476D1CE4E5B9)
_M2 = np.uint64(0x94D049BB133111EB)
_GOLDEN = np.uint64(0x9E3779B97F4A7C15)
_S30 = np.uint64(30)
_S27 = np.uint64(27)
_S31 = np.uint64(31)
_S11 = np.uint64(11)


@jit_inline
def _mix(z: np.uint64) -> np.uint64:
    z = (z ^ (z >> _S30)) * _M1
    z = (z ^ (z >> _S27)) * _M2
    return z ^ (z >> _S31)


@jit_inline
def uniform(key: int, counter: int, stream: int) -> float:
    """A uniform draw in (0, 1) determined by (key, counter, stream) alone."""
    z = _mix(np.uint64(key) * _GOLDEN + np.uint64(stream))
    z = _mix(z ^ (np.uint64(counter) * _GOLDEN))
    return ((z >> _S11).item() + 0.5) * (1.0 / 9007199254740992.0)


@jit_inline
def normal(key: int, counter: int, stream: int) -> float:
    """A standard normal draw (Box–Muller) determined by (key, counter, stream)."""
    u1 = uniform(key, counter, 2 * stream)
    u2 = uniform(key, counter, 2 * stream + 1)
    return math.sqrt(-2.0 * log(u1)) * cos(2.0 * math.pi * u2)
