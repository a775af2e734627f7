"""How the core is compiled (ppcrl.core.jit): the lean pipelines, and that they are in use."""

import numpy as np
import pytest
from numba import njit
from numba.core import typed_passes
from numba.core.runtime import _nrt_python, rtsys

from ppcrl.core import libm, rbf, variants
from ppcrl.core.funnel import funnel
from ppcrl.core.jit import _UNUSED_PASSES, LeanCompiler, NoRefcountCompiler


@pytest.mark.parametrize("compiler", [LeanCompiler, NoRefcountCompiler])
def test_the_lean_pipelines_run_without_the_unused_passes(compiler: type) -> None:
    @njit(cache=False, pipeline_class=compiler, _nrt=compiler is LeanCompiler)
    def f(x):  # type: ignore[no-untyped-def]
        s = 0.0
        for i in range(3):
            s += x * i if i > 0 else x
        return min(max(s, -1.0), 10.0)

    assert f(2.0) == 8.0
    (cres,) = f.overloads.values()
    times = cres.metadata["pipeline_times"]
    assert list(times) == ["lean nopython"]
    ran = " ".join(times["lean nopython"])
    assert "nopython_type_inference" in ran and "native_lowering" in ran
    for unused in _UNUSED_PASSES:
        assert f"_{unused._name}" not in ran, unused._name
    legalization = f"_{typed_passes.IRLegalization._name}"
    assert (legalization in ran) == (compiler is LeanCompiler)


def test_functions_with_reference_counting_free_what_they_allocate() -> None:
    @njit(cache=False, pipeline_class=LeanCompiler)
    def f(n):  # type: ignore[no-untyped-def]
        a = np.zeros(n)
        b = a + 1.0
        return b.sum()

    assert f(10) == 10.0
    enabled = _nrt_python.memsys_stats_enabled()
    _nrt_python.memsys_enable_stats()
    try:
        before = rtsys.get_allocation_stats()
        for _ in range(100):
            f(10)
        after = rtsys.get_allocation_stats()
    finally:
        if not enabled:
            _nrt_python.memsys_disable_stats()
    assert after.alloc - before.alloc >= 200
    assert after.free - before.free == after.alloc - before.alloc


def test_the_engine_uses_them() -> None:
    for dispatcher in (
        funnel,
        libm.exp,
        variants.tiles_for(3).kernel,
        variants.tiles_for(3).lanes["_control"],
    ):
        assert dispatcher._compiler.pipeline_class is NoRefcountCompiler
    for dispatcher in (rbf.basis,):
        assert dispatcher._compiler.pipeline_class is LeanCompiler
