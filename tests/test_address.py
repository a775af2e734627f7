"""Calls by address (ppcrl.core.address) and the cold-cache helper (ppcrl.core.precompile)."""

import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from numba import njit
from numba.core import types as nbt
from numba.core.errors import TypingError

from ppcrl.core.address import address_of, by_address

_A = nbt.Array(nbt.float64, 1, "C")


@njit(cache=False, no_cpython_wrapper=True)
def _scale(a, k):  # type: ignore[no-untyped-def]
    s = 0.0
    for i in range(a.shape[0]):
        a[i] *= k
        s += a[i]
    return s


_scale_at = by_address("_scale", 1, (_A, nbt.float64), nbt.float64)


@njit(cache=False)
def _caller(F, a, k):  # type: ignore[no-untyped-def]
    return _scale_at(F, a, k) + 1.0


@njit(cache=False)
def _wrong(F, a):  # type: ignore[no-untyped-def]
    return _scale_at(F, a, 2)  # an int where the callee takes a float


def test_a_call_by_address_runs_the_callee_and_returns_its_value() -> None:
    F = (0, address_of(_scale, (_A, nbt.float64), nbt.float64))
    a = np.arange(4.0)
    assert _caller(F, a, 2.0) == 13.0  # (0 + 2 + 4 + 6) + 1
    assert np.array_equal(a, [0.0, 2.0, 4.0, 6.0])


def test_a_call_site_with_other_types_is_refused_when_typed() -> None:
    with pytest.raises(TypingError, match="called by address"):
        _wrong((0, 0), np.ones(2))


def test_address_of_checks_the_return_type() -> None:
    with pytest.raises(TypeError, match="returns float64"):
        address_of(_scale, (_A, nbt.float64), nbt.none)


def test_the_helper_process_fills_the_cache_for_the_kernel(tmp_path: Path) -> None:
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path))
    done = subprocess.run(
        [sys.executable, "-m", "ppcrl.core.precompile", "3", "64", "0", "0", "0", "0", "_finite"],
        env=env,
        check=True,
        timeout=300,
        capture_output=True,
        text=True,
    )
    written = sorted(p.name for p in tmp_path.rglob("*.nbi"))
    assert any(n.startswith("tile._finite_n3_t64-") for n in written)
    assert not any(n.startswith("tile._control_n3_t64-") for n in written)  # only what it was asked
    assert done.stdout.splitlines() == ["start _finite", "done _finite"]  # its progress


def test_the_kernel_waits_for_a_loop_the_helper_is_compiling() -> None:
    from ppcrl.core.variants import _Helper

    script = (
        "import time; print('start a', flush=True); time.sleep(1.0); print('done a', flush=True)"
    )
    process = subprocess.Popen([sys.executable, "-c", script], stdout=subprocess.PIPE, text=True)
    helper = _Helper(process)
    helper.wait_for("b")  # never started: no wait
    assert helper.state.get("b") is None
    deadline = time.monotonic() + 60
    while helper.state.get("a") is None and time.monotonic() < deadline:
        time.sleep(0.01)
    assert helper.state["a"] == "start"  # it is compiling "a" (for a second)
    helper.wait_for("a", timeout=0.05)  # a hung helper: give up, compile it here
    assert helper.state["a"] == "start"
    helper.wait_for("a")
    assert helper.state["a"] == "done"
    helper.stop()
