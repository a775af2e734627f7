"""The one place that decides how core functions are compiled."""

from numba import njit

#: Decorator for scalar core functions: compiled, cached across processes, inlinable.
jit = njit(cache=True, fastmath=False, nogil=True)
