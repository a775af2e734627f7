"""The one place that decides how core functions are compiled."""

import hashlib
from collections.abc import Iterable
from pathlib import Path
from typing import Any

from numba import njit
from numba.core import typed_passes, untyped_passes
from numba.core.compiler import CompilerBase, DefaultPassBuilder
from numba.core.compiler_machinery import PassManager

#: passes of Numba's nopython pipeline that the core's code has no use for: with-contexts,
#: closures and `make_function`, `literally`/`literal_unroll`, dynamic raises, the generic
#: and array-expression rewrites, the unsupported-feature check and the type annotations
#: made for reports. The core is scalar code with loops, plain tuples and array indexing;
#: a change that needs one of these fails to compile (the test suite compiles every
#: function) rather than miscompiling.
#: Dead-branch pruning stays: it drops the code of a switch a variant has off
#: (`ppcrl.core.variants`) before it is typed and compiled.
_UNUSED_PASSES = (
    untyped_passes.WithLifting,
    untyped_passes.InlineClosureLikes,
    untyped_passes.GenericRewrites,
    untyped_passes.RewriteDynamicRaises,
    untyped_passes.MakeFunctionToJitFunction,
    untyped_passes.FindLiterallyCalls,
    untyped_passes.LiteralUnroll,
    untyped_passes.LiteralPropagationSubPipelinePass,
    typed_passes.NopythonRewrites,
    typed_passes.NoPythonSupportedFeatureValidation,
    typed_passes.AnnotateTypes,
    typed_passes.DumpParforDiagnostics,
)


class LeanCompiler(CompilerBase):  # type: ignore[misc]  # Numba ships no types: a subclass of Any
    """Numba's nopython pipeline without `_UNUSED_PASSES`, for functions with reference
    counting: the same results bit for bit and practically the same machine code (the lane
    loops' instruction counts differ by ± 3), less to compile (docs/performance.md)."""

    unused: tuple = _UNUSED_PASSES

    def define_pipelines(self) -> list[PassManager]:
        default = DefaultPassBuilder.define_nopython_pipeline(self.state)
        pm = PassManager("lean nopython")
        for pass_class, description in default.passes:
            if pass_class not in self.unused:
                pm.add_pass(pass_class, description)
        pm.finalize()
        return [pm]


class NoRefcountCompiler(LeanCompiler):  # type: ignore[misc]  # (see LeanCompiler)
    """`LeanCompiler` for functions compiled without reference counting (`_nrt=False`,
    which cannot allocate): also without IR legalization, whose main work is placing the
    variable deletions that reference counting needs (with it, a function with reference
    counting would never free its arrays: tests/test_jit.py)."""

    unused: tuple = (*_UNUSED_PASSES, typed_passes.IRLegalization)


def compiled(**options: Any) -> Any:
    """`numba.njit` with these options. Numba's type stubs do not know its private options
    (`_nrt`, `forceinline`, `no_cpython_wrapper`, `pipeline_class`), hence the one ignore."""
    return njit(**options)  # type: ignore[call-overload]


#: Decorator for scalar core functions: compiled, cached across processes, inlinable.
#: error_model="numpy": a float division by zero gives inf/nan (caught by the kernel's
#: divergence check) instead of raising, which keeps branches out of the inner loop.
jit = compiled(
    cache=True, fastmath=False, nogil=True, error_model="numpy", pipeline_class=LeanCompiler
)

#: The same without reference counting (Numba's `_nrt=False`) and always inlined into the
#: caller (LLVM alwaysinline): for functions that allocate nothing and sit in a kernel's
#: inner loop. Inlined scalar callees are what lets LLVM vectorize the tile kernel's lane
#: loops; without reference counting, array arguments cost no atomic operations (on
#: counters shared by all threads). Callable from Python (the equations users call).
_INLINE = dict(
    cache=True,
    fastmath=False,
    nogil=True,
    error_model="numpy",
    _nrt=False,
    forceinline=True,
    pipeline_class=NoRefcountCompiler,
)
jit_inline = compiled(**_INLINE)

#: `jit_inline` for internal helpers that only compiled code calls: no CPython or C
#: wrapper is generated, which takes about a fifth off a cold compile (≈ 25 functions).
#: From Python, call their `.py_func`.
jit_internal = compiled(**_INLINE, no_cpython_wrapper=True, no_cfunc_wrapper=True)


def _install_core_cache_stamp() -> None:
    """Key every cached ppcrl function by the content of its sources, not by their path.

    Numba stamps a cache entry with its own source file's time and size and files it
    under a folder named after that file's absolute path. Two consequences, both mended
    here (private Numba API; without it caching works as Numba does):

    - a compiled caller embeds its callees: after editing, say, funnel.py, a cached kernel
      would silently keep the old funnel. So the stamp of a function defined in
      `ppcrl/core` is a hash of every module there, and that of one elsewhere in ppcrl
      (engine, plants: few, small) a hash of every module of the package; any edit
      recompiles what may depend on it.
    - a new clone, worktree or virtual environment compiled everything again (≈ 5 min of
      the test suite on a 2-vCPU VM). The folder is now named after the package folder
      (`ppcrl-core`, `ppcrl-engine`, …), so identical sources share their entries wherever
      they lie; entries of other sources are told apart by the stamp and replaced.
    """
    try:
        from numba.core import caching
    except ImportError:  # pragma: no cover
        return
    core = Path(__file__).resolve().parent
    package = core.parent
    stamps = {core: _tree_hash(core, core.glob("*.py"))}

    def stamp_of(folder: Path) -> str:
        key = core if folder == core else package
        if key not in stamps:  # the whole package, on the first function outside core
            stamps[key] = _tree_hash(package, package.rglob("*.py"))
        return stamps[key]

    class _ContentStamp:
        _py_file: str  # set by the locator this is mixed into

        def get_source_stamp(self) -> str:
            return stamp_of(Path(self._py_file).resolve().parent)

        @classmethod
        def get_suitable_cache_subpath(cls, py_file: str) -> str:
            rel = Path(py_file).resolve().parent.relative_to(package)
            return "-".join(("ppcrl", *rel.parts))

        @classmethod
        def from_function(cls, py_func, py_file):
            folder = Path(py_file).resolve().parent
            if folder != package and package not in folder.parents:
                return None  # not ppcrl's: Numba's own locators
            return super().from_function(py_func, py_file)  # type: ignore[misc]  # mixin: the locator is the next base

    try:
        bases = [caching.UserProvidedCacheLocator, caching.InTreeCacheLocator]
        classes = [type(f"Ppcrl{b.__name__}", (_ContentStamp, b), {}) for b in bases]
        locs = caching.CacheImpl._locator_classes
        if not any(getattr(c, "__name__", "").startswith("Ppcrl") for c in locs):
            locs[:0] = classes  # type: ignore[assignment]  # Numba's list of locator classes
    except AttributeError:  # pragma: no cover - another Numba layout
        return


def _tree_hash(root: Path, files: Iterable[Path]) -> str:
    """sha256 over the files' paths (relative to root) and bytes, in sorted order."""
    h = hashlib.sha256()
    for p in sorted(files):
        h.update(p.relative_to(root).as_posix().encode())
        h.update(p.read_bytes())
    return h.hexdigest()


_install_core_cache_stamp()
