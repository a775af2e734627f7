"""Plain-Python versions of the compiled core functions, for the baselines.

`pure(f)` is `f.py_func` with every compiled function it calls replaced, recursively, by
its own plain-Python version: the same source lines, interpreted. The baselines therefore
run exactly the equations of `ppcrl.core`, never a re-typed copy.

The elementary functions of `ppcrl.core.libm` are the one exception: by default they
become Python's `math` functions (what a hand-written port calls, and fast in the
interpreter; results then agree with the engine to rounding, ~1e-12 m), and with
`exact=True` their own interpreted source (the engine's bits, about 50× slower).
"""

import math
import types
from typing import Any

from numba.core.dispatcher import Dispatcher

from ppcrl.core import libm


def _sincos(x: float) -> tuple[float, float]:
    return math.sin(x), math.cos(x)


#: libm function → the `math` function a port would call
AS_MATH: dict[Any, Any] = {
    libm.exp: math.exp,
    libm.log: math.log,
    libm.sin: math.sin,
    libm.cos: math.cos,
    libm.sincos: _sincos,
    libm.atan2: math.atan2,
    libm.asin: math.asin,
}

_done: dict[tuple, types.FunctionType] = {}


def pure(fn: Any, exact: bool = False, constants: dict[str, Any] | None = None) -> Any:
    """The interpreted version of a compiled core function (itself if not compiled).

    constants: module constants to set in every function reached that has them (the
    compile-time constants of `ppcrl.core.step`, e.g. {"NN": 5}), as a compiled variant sets
    them."""
    if not exact and fn in AS_MATH:
        return AS_MATH[fn]
    py = getattr(fn, "py_func", fn)
    fixed = constants or {}
    key = (id(py), exact, tuple(sorted(fixed.items())))
    if key in _done:
        return _done[key]
    glb = dict(py.__globals__)
    glb.update({k: v for k, v in fixed.items() if k in glb})
    out = types.FunctionType(py.__code__, glb, py.__name__, py.__defaults__, py.__closure__)
    _done[key] = out
    for name, val in list(glb.items()):
        if isinstance(val, Dispatcher):
            glb[name] = pure(val, exact, constants)
    return out
