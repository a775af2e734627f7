"""Batch arrays in padded buffers: one agent's quantities never share an L1 cache set.

The batch arrays are (quantity, agent): one agent's quantities lie one row stride apart.
With a power-of-two agent count that stride is a multiple of 4 KiB, so all of them fall
into one L1 cache set and evict each other; an odd number of 64-byte lines per row
spreads them over every set. The arrays are views of shape (…, n) into buffers whose last
axis is longer: never contiguous, so the kernels always get the same array types (one
compiled variant).
"""

import numpy as np


def padded_empty(shape: tuple[int, ...], dtype: type = float) -> np.ndarray:
    """An uninitialized array of `shape` in a padded buffer (see module)."""
    n = shape[-1]
    npad = -(-(n + 1) // 8) * 8
    if (npad // 8) % 2 == 0:
        npad += 8
    return np.empty((*shape[:-1], npad), dtype=dtype)[..., :n]


def padded_full(shape: tuple[int, ...], value: float, dtype: type = float) -> np.ndarray:
    """`padded_empty` filled with `value`."""
    a = padded_empty(shape, dtype)
    a[...] = value
    return a


def padded(a: np.ndarray) -> np.ndarray:
    """`a` copied into a padded buffer (a view of the same shape)."""
    view = padded_empty(a.shape, a.dtype.type)
    view[...] = a
    return view


def is_padded(a: np.ndarray) -> bool:
    """Whether `a` is a view into a padded buffer (as `padded_empty` makes)."""
    return a.base is not None and not a.flags.c_contiguous
