"""Compiled variants of the tile driver (`ppcrl.core.tile`) and how they are built.

A variant fixes the RBF node count, the lanes per tile and the two switches (fault
pre-step, literal law) as compile-time constants: each is a copy of the tile module's
functions with those globals, under its own names (Numba's on-disk cache is keyed by the
Python function, not by its globals). The lane loops are compiled on their own and called
by address (`ppcrl.core.address`), so their code is not linked into, re-optimized and
re-generated inside the kernel; on a cold cache a helper process (`ppcrl.core.precompile`)
works through them (`ORDER`, largest first) while this process compiles the kernel and
then takes the list from the other end, loading from the cache what the helper finished.
"""

import gc
import os
import subprocess
import sys
import threading
import time
import types
from typing import Any

import numpy as np
from numba import njit, typeof
from numba.core import types as nbt

from ppcrl.core import layout as L
from ppcrl.core import step, sweep, tile
from ppcrl.core.address import address_of, by_address
from ppcrl.core.arrays import Acc, Params, State
from ppcrl.core.jit import LeanCompiler, NoRefcountCompiler, compiled
from ppcrl.core.record import rows

#: the lane loops and copies: compiled apart, allocate nothing, no reference counting, no
#: Python wrapper (only the kernel calls them)
_lanes = compiled(
    cache=True,
    nogil=True,
    error_model="numpy",
    _nrt=False,
    no_cpython_wrapper=True,
    no_cfunc_wrapper=True,
    pipeline_class=NoRefcountCompiler,
)
#: the kernel and its scalar parts: allocate nothing either (the work arrays come from
#: `scratch`), so no reference counting (less code to compile)
_kernel = compiled(
    cache=True, nogil=True, error_model="numpy", _nrt=False, pipeline_class=NoRefcountCompiler
)

#: the loops over all agents of a Python-level driver (`ppcrl.core.sweep`): called from Python
_sweep = compiled(cache=True, nogil=True, error_model="numpy", pipeline_class=LeanCompiler)
#: the step's phases (`ppcrl.core.step`): inlined into their lane loop by Numba
_step = compiled(cache=True, nogil=True, error_model="numpy", inline="always")

_A = nbt.Array(nbt.float64, 1, "C")
_IA = nbt.Array(nbt.int64, 1, "C")
_I, _F, _B, _N = nbt.int64, nbt.float64, nbt.boolean, nbt.none
# the batch arrays are never contiguous (`ppcrl.engine.padding`): layout "A"
_P2, _I2, _P3 = (
    nbt.Array(nbt.float64, 2, "A"),
    nbt.Array(nbt.int64, 2, "A"),
    nbt.Array(nbt.float64, 3, "A"),
)
_C2 = nbt.Array(nbt.float64, 2, "C")
#: the near-pair lists of `tile._near_min2` (`scratch`)
_NEAR = nbt.Tuple((_IA, _A, _IA, _A, _IA, _IA, nbt.Array(nbt.boolean, 1, "C")))
#: the lane loops the kernel calls by address
_LANE_LOOPS = (
    ("_control", (_A, _I, _F, _I, _B, _B, _F), _N),
    ("_integrate", (_A, _I, _F), _N),
    ("_measure", (_A, _I, _I, _IA, _I, _I, _F, _F, _P2, _I2, _P2, _P2, _P3, _P3, _P2), _N),
    ("_packet_velocity", (_A, _I), _N),
    ("_draws", (_A, _I, _I, _B, _B), _N),
    ("_pad", (_A, _I, _I), _N),
    ("_leader_velocity", (_A, _I), _N),
    ("_leader_step", (_A, _I, _F), _N),
    ("_separation", (_A, _I, _IA, _A, _I, _I), _N),
    ("_finite", (_A, _I), _B),
    (
        "_gather",
        (_A, _I, _IA, _I, _P2, _I2, _P2, _P2, _P3, _P3, _A, _P2, _P2, _P2, _C2, _A, _F),
        _N,
    ),
    ("_scatter", (_A, _I, _IA, _I, _P2, _P3, _P3, _A, _P2, _P2), _N),
    ("_log", (_A, _I, _I, _P3, _I, _IA, _I), _N),
    ("_near_min2", (_A, _IA, _I, _I, _A, _I, _NEAR, _I), nbt.float64),
)
#: the batch, logs, work arrays and run settings as the kernel passes them to `_segment`
_BA = nbt.Array(nbt.boolean, 1, "C")
_PARAMS = nbt.NamedTuple((_P2, _I2, _P2, _I2, _P3, _C2, _A, _P2, _I2), Params)
_STATE = nbt.NamedTuple(
    (_P2, _P3, _P3, _A, _P2, _P2, _P2, _A, _P3, _P2, _P2, _P3, _P2, _P2, _P3), State
)
_ACC = nbt.NamedUniTuple(_P2, 2, Acc)
_SCRATCH = nbt.Tuple((_A, _A, _IA, _IA, _BA, _A, _IA, _IA, _IA, _IA, _BA, _NEAR, _IA))
_CFG = nbt.Tuple((_I, _F, _I, _I, _I))
_ADDRESSES = nbt.UniTuple(_I, len(_LANE_LOOPS) + 1)
#: what the kernel calls by address, with the argument and return types it calls them
#: with: the lane loops and the per-segment loop `_segment` (compiled apart, so that the
#: helper process can take it, and not optimized again inside the kernel)
BY_ADDRESS = (
    *_LANE_LOOPS,
    (
        "_segment",
        (
            _I,
            _I,
            _CFG,
            _PARAMS,
            _STATE,
            _ACC,
            nbt.UniTuple(_P3, 2),
            _I,
            _I,
            _I,
            _SCRATCH,
            _ADDRESSES,
        ),
        _I,
    ),
)
TYPES = {name: (argtypes, restype) for name, argtypes, restype in BY_ADDRESS}
#: the intrinsics the kernel calls them with: name_at(F, *args), F the addresses
CALLS = {
    f"{name}_at": by_address(name, index, argtypes, restype)
    for index, (name, argtypes, restype) in enumerate(BY_ADDRESS)
}
#: the scalar parts compiled into the kernel
_PARTS = ("_wind", "_turbulence", "_neighbours", "_velocity", "_barriers")

#: seconds to wait for a lane loop the helper is compiling (one takes ≈ 0.1–2 s) before
#: compiling it here instead: a helper that hangs must not hang this process
HELPER_PATIENCE = 120.0
#: the lane loops in the order a helper process compiles them on a cold cache (largest
#: first) while this process compiles the kernel and then works through the same list
#: from the other end; each side loads from the cache what the other has finished
ORDER = (
    "_segment",
    "_control",
    "_integrate",
    "_near_min2",
    "_gather",
    "_measure",
    "_leader_step",
    "_scatter",
    "_log",
    "_leader_velocity",
    "_separation",
    "_packet_velocity",
    "_draws",
    "_pad",
    "_finite",
)
_VARIANTS: dict = {}
_BUILD_LOCK = threading.Lock()


def tiles_for(
    nodes: int,
    lanes: int = tile.T,
    faults: bool = False,
    literal: bool = False,
    safety: bool = False,
    external: bool = False,
) -> "Variant":
    """The tile kernel for an RBF of `nodes` nodes, tiles of `lanes` lanes (T, or SMALL_T
    for small batches), with or without the fault pre-step and the literal law:
    `advance(*args, groups)` (the arguments of `advance_tiles` without F and scratch).
    Compiled on first use, cached. `external`: the law of the kinds whose command a
    controller written in Python computes (only the Python-level driver's sweeps use it).
    """
    key = (int(nodes), int(lanes), bool(faults), bool(literal), bool(safety), bool(external))
    with _BUILD_LOCK:  # the driver's threads may ask for a new variant at the same time
        if key not in _VARIANTS:
            _VARIANTS[key] = Variant(*key)
    return _VARIANTS[key]


def compile_lanes(key: tuple[int, int, bool, bool, bool, bool], names: tuple[str, ...]) -> None:
    """Compile (into the on-disk cache) the named lane loops of the variant `key`."""
    v = Variant(*key)
    for name in names:
        address_of(v.lanes[name], *TYPES[name])


class Variant:
    """Compile-on-first-call copies of the tile functions with NN = nodes, T = lanes,
    FAULTS = faults, LITERAL = literal, and the separation filter's position law."""

    def __init__(
        self,
        nodes: int,
        lanes: int,
        faults: bool,
        literal: bool,
        safety: bool = False,
        external: bool = False,
    ) -> None:
        if lanes not in (tile.T, tile.SMALL_T):
            raise ValueError(f"lanes: must be {tile.T} or {tile.SMALL_T}, not {lanes}")
        glb = dict(vars(tile))
        glb.update(T=lanes, NN=nodes, FAULTS=faults, LITERAL=literal, **CALLS)
        choices = step.configure(nodes, faults, literal, safety, external)
        sglb = dict(vars(step))
        sglb.update(NN=nodes, MEASURED=choices["MEASURED"])
        suffix = f"_n{nodes}_t{lanes}" + ("_f" if faults else "") + ("_l" if literal else "")
        suffix += ("_s" if safety else "") + ("_x" if external else "")

        def copy(
            name: str, module: types.ModuleType = tile, into: dict | None = None
        ) -> types.FunctionType:
            src = vars(module)[name]
            fn = types.FunctionType(src.__code__, glb if into is None else into, f"{name}{suffix}")
            fn.__qualname__ = f"{name}{suffix}"
            fn.__doc__ = src.__doc__
            return fn

        # the step, with this variant's constants, inlined into the lane loops at Numba's
        # IR level: LLVM then optimizes each lane loop with the step's loops over nodes
        # in it, unrolls them and vectorizes the loop over lanes (inlined only by LLVM,
        # a callee's node loops are optimized, and left rolled, on their own first)
        for name in step.FUNCTIONS:
            sglb[name] = _step(copy(name, step, sglb))
            glb[name] = sglb[name]
        sglb["LAW"] = sglb[choices["LAW"]]
        sglb["TRUE_ERROR"] = sglb[choices["TRUE_ERROR"]]
        sglb["VELOCITY"] = sglb[choices["VELOCITY"]]
        # the loops of a Python-level driver (`ppcrl.core.sweep`), compiled on first use
        wglb = dict(vars(sweep))
        wglb.update({name: sglb[name] for name in step.FUNCTIONS})
        self.sweeps = types.SimpleNamespace(
            **{name: _sweep(copy(name, sweep, wglb)) for name in sweep.FUNCTIONS}
        )

        glb["_lane"] = njit(cache=True, nogil=True, error_model="numpy", inline="always")(
            copy("_lane")
        )
        for name in _PARTS:
            glb[name] = _kernel(copy(name))
        #: the lane loops this variant calls (the fault pre-step only with faults)
        self.lanes = {
            name: _lanes(copy(name))
            for name, _, _ in BY_ADDRESS
            if faults or name not in ("_measure", "_packet_velocity", "_draws")
        }
        self.order = tuple(name for name in ORDER if name in self.lanes)
        self.key = (nodes, lanes, faults, literal, safety, external)
        self.kernel = _kernel(copy("advance_tiles"))
        self.addresses: tuple[int, ...] | None = None
        self._lock = threading.Lock()

    def __call__(self, *args: Any) -> None:
        work = scratch(self.key, args[7].RIP, args[-1])  # args[7]: the batch Params
        if self.addresses is None:
            with self._lock:
                if self.addresses is None:
                    self._prepare(args, work)
        self.kernel(*args, self.addresses, work)

    def _prepare(self, args: tuple, work: tuple) -> None:
        """Compile (or load) the kernel and the lane loops; on a cold cache with two or
        more cores, with a helper process working through `ORDER` meanwhile."""
        helper = None
        first = ORDER[0]
        if available_cores() > 1 and not _cached(self.lanes[first], TYPES[first][0]):
            helper = _Helper.start(self.key, self.order)
        enabled = gc.isenabled()
        gc.disable()  # the compiler makes many short-lived objects: ≈ 6 % faster
        try:
            self.kernel.compile(
                (*(typeof(a) for a in args), nbt.UniTuple(_I, len(BY_ADDRESS)), typeof(work))
            )
            addresses = dict.fromkeys(TYPES, 0)  # 0: a loop this variant never calls
            for name in reversed(self.order):  # compiled here, or loaded if the helper was first
                if helper is not None:
                    helper.wait_for(name)
                addresses[name] = address_of(self.lanes[name], *TYPES[name])
        finally:
            if enabled:
                gc.enable()
            if helper is not None:  # what it is still compiling, this process has done
                helper.stop()
        self.addresses = tuple(addresses[name] for name, _, _ in BY_ADDRESS)


def scratch(key: tuple[int, ...], RIP: np.ndarray, groups: np.ndarray) -> tuple:
    """The kernel's work arrays for these groups (see `tile.advance_tiles`)."""
    nodes, lanes = key[0], key[1]
    first = RIP[L.R_FIRST]
    ends = first[groups[1:] - 1] + RIP[L.R_COUNT][groups[1:] - 1]
    most = int((ends - first[groups[:-1]]).max(initial=0))
    runs = int(np.diff(groups).max(initial=0))
    tiles = -(-most // lanes)
    return (
        np.zeros(tiles * rows(nodes) * lanes),
        np.empty(-(-runs // lanes) * tile.NRR * lanes),
        np.empty(most, dtype=np.int64),
        np.empty(tiles * lanes, dtype=np.int64),
        np.empty(runs, dtype=np.bool_),
        np.empty(tiles * lanes),
        np.empty(runs, dtype=np.int64),
        np.empty(most, dtype=np.int64),
        np.empty(runs, dtype=np.int64),
        np.empty(runs, dtype=np.int64),
        np.empty(runs, dtype=np.bool_),
        (  # the near-pair lists of `tile._near_min2`
            np.empty(most, dtype=np.int64),
            np.empty(3 * most),
            np.empty(2 * tile.NEAR_PAIRS * most, dtype=np.int64),
            np.empty(runs),
            np.empty(runs, dtype=np.int64),
            np.empty(runs, dtype=np.int64),
            np.zeros(runs, dtype=np.bool_),
        ),
        np.empty(tiles, dtype=np.int64),  # per tile: which draws its agents need
    )


def available_cores() -> int:
    """CPUs this process may run on."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not Linux
        return os.cpu_count() or 1


def _cached(dispatcher: Any, argtypes: tuple) -> bool:
    """Whether Numba's on-disk cache holds `dispatcher` for `argtypes` (private API; if
    it is not there, say yes: no helper process)."""
    try:
        return dispatcher._cache.load_overload(argtypes, dispatcher.targetctx) is not None
    except AttributeError:  # pragma: no cover - another Numba layout
        return True


class _Helper:
    """The compile helper process (`ppcrl.core.precompile`) and what it has reported."""

    def __init__(self, process: subprocess.Popen) -> None:
        self.process = process
        self.state: dict[str, str] = {}  # lane loop → "start" or "done"
        self.closed = False
        self.changed = threading.Condition()
        threading.Thread(target=self._read, daemon=True).start()

    @classmethod
    def start(
        cls, key: tuple[int, int, bool, bool, bool, bool], order: tuple[str, ...]
    ) -> "_Helper | None":
        """Start it on `order` for the variant `key`; None if it cannot start."""
        try:
            process = subprocess.Popen(
                [
                    sys.executable,
                    "-m",
                    "ppcrl.core.precompile",
                    *(str(int(v)) for v in key),
                    *order,
                ],
                stdin=subprocess.DEVNULL,
                stdout=subprocess.PIPE,
                stderr=subprocess.DEVNULL,
                text=True,
            )
        except OSError:  # pragma: no cover - then this process compiles them itself
            return None
        return cls(process)

    def _read(self) -> None:
        try:
            for line in self.process.stdout or ():
                word, _, name = line.strip().partition(" ")
                with self.changed:
                    self.state[name] = word
                    self.changed.notify_all()
        except (ValueError, OSError):  # stopped: its stdout closed under this reader
            pass
        finally:
            with self.changed:
                self.closed = True
                self.changed.notify_all()

    def wait_for(self, name: str, timeout: float = HELPER_PATIENCE) -> None:
        """If the helper is compiling `name`, wait until it is done, has stopped, or
        `timeout` seconds have passed (then this process compiles it itself)."""
        deadline = time.monotonic() + timeout
        with self.changed:
            while self.state.get(name) == "start" and not self.closed:
                left = deadline - time.monotonic()
                if left <= 0.0:
                    return
                self.changed.wait(left)

    def stop(self) -> None:
        self.process.terminate()
        self.process.wait()
        if self.process.stdout is not None:
            self.process.stdout.close()
