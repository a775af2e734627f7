"""How the core is compiled (ppcrl.core.jit): the lean pipeline, and that it is in use."""

from numba import njit

from ppcrl.core import kernel, libm, tile
from ppcrl.core.funnel import funnel
from ppcrl.core.jit import _UNUSED_PASSES, LeanCompiler


def test_the_lean_pipeline_runs_without_the_unused_passes() -> None:
    @njit(cache=False, pipeline_class=LeanCompiler)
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


def test_the_engine_uses_it() -> None:
    for dispatcher in (funnel, libm.exp, tile.tiles_for(3).kernel,
                       tile.tiles_for(3).lanes["_control"], kernel.kernel_for(False, False)):
        assert dispatcher._compiler.pipeline_class is LeanCompiler
