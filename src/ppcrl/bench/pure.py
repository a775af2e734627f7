"""Plain-Python versions of the compiled core functions, for the baselines.

`pure(f)` is `f.py_func` with every compiled function it calls replaced, recursively, by
its own plain-Python version: the same source lines, interpreted. The baselines therefore
run exactly the equations of `ppcrl.core`, never a re-typed copy.
"""

import types
from typing import Any

from numba.core.dispatcher import Dispatcher

_done: dict[int, types.FunctionType] = {}


def pure(fn: Any) -> Any:
    """The interpreted version of a compiled core function (itself if not compiled)."""
    py = getattr(fn, "py_func", fn)
    key = id(py)
    if key in _done:
        return _done[key]
    glb = dict(py.__globals__)
    out = types.FunctionType(py.__code__, glb, py.__name__, py.__defaults__, py.__closure__)
    _done[key] = out
    for name, val in list(glb.items()):
        if isinstance(val, Dispatcher):
            glb[name] = pure(val)
    return out
