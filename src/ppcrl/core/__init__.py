"""Numerical core: the paper's equations as scalar, compiled (Numba) functions.

Nothing in this sub-package knows about scenarios, files or the CLI. Every function is an
`@njit` function that can also be called as plain Python through its ``.py_func`` attribute,
so the compiled engine, the naive per-UAV loop and the SciPy reference share one source.
"""
