"""ppcrl.core.libm against glibc: accuracy in ulp over the ranges the core uses, special
values, and the interpreted source giving the compiled bits."""

import math

import numpy as np
import pytest
from numba import njit

from ppcrl.bench.pure import pure
from ppcrl.core import libm

RNG = np.random.default_rng(3)
N = 4000


def _compiled(fn, arity):  # type: ignore[no-untyped-def]
    if arity == 1:

        @njit
        def loop1(x, out):  # type: ignore[no-untyped-def]
            for i in range(x.shape[0]):
                out[i] = fn(x[i])

        return loop1

    @njit
    def loop2(y, x, out):  # type: ignore[no-untyped-def]
        for i in range(x.shape[0]):
            out[i] = fn(y[i], x[i])

    return loop2


def _scalar(fn, arity=1):  # type: ignore[no-untyped-def]
    """A Python-callable compiled wrapper (libm's functions have no Python wrapper)."""
    if arity == 1:
        return njit(lambda x: fn(x))
    return njit(lambda y, x: fn(y, x))


EXP, LOG, ASIN = _scalar(libm.exp), _scalar(libm.log), _scalar(libm.asin)
ATAN2, SINCOS = _scalar(libm.atan2, 2), _scalar(libm.sincos)
SIN, COS = _scalar(libm.sin), _scalar(libm.cos)


def _ulp(got: np.ndarray, want: np.ndarray) -> float:
    return float(np.max(np.abs(got - want) / np.spacing(np.maximum(np.abs(want), 1e-300))))


CASES = [
    ("exp", math.exp, RNG.uniform(-700, 700, N), 2),
    ("exp", math.exp, RNG.uniform(-1, 1, N), 2),
    ("log", math.log, np.exp(RNG.uniform(-700, 700, N)), 2),
    ("log", math.log, RNG.uniform(0.5, 2.0, N), 2),
    ("sin", math.sin, RNG.uniform(-1e4, 1e4, N), 2),
    ("cos", math.cos, RNG.uniform(-1e4, 1e4, N), 2),
    ("sin", math.sin, RNG.uniform(-4, 4, N), 2),
    ("cos", math.cos, RNG.uniform(-4, 4, N), 2),
    ("asin", math.asin, RNG.uniform(-1, 1, N), 2),
]


@pytest.mark.parametrize(("name", "ref", "x", "tol"), CASES)
def test_within_ulps_of_glibc(name, ref, x, tol) -> None:  # type: ignore[no-untyped-def]
    out = np.empty_like(x)
    _compiled(getattr(libm, name), 1)(x, out)
    want = np.array([ref(v) for v in x])
    assert _ulp(out, want) <= tol


def test_atan2_and_sincos() -> None:
    y, x = RNG.uniform(-30, 30, N), RNG.uniform(-30, 30, N)
    out = np.empty(N)
    _compiled(libm.atan2, 2)(y, x, out)
    assert _ulp(out, np.arctan2(y, x)) <= 2
    s, c = SINCOS(0.7)
    assert (s, c) == (SIN(0.7), COS(0.7))
    assert abs(s - math.sin(0.7)) <= 2 * math.ulp(s) and abs(c - math.cos(0.7)) <= 2 * math.ulp(c)


def test_special_values() -> None:
    assert EXP(0.0) == 1.0 and EXP(1e4) == math.inf and EXP(-1e4) == 0.0
    assert math.isnan(EXP(math.nan))
    assert LOG(1.0) == 0.0 and LOG(0.0) == -math.inf
    assert math.isnan(LOG(-1.0)) and math.isnan(LOG(math.nan))
    assert ASIN(1.0) == pytest.approx(math.pi / 2, abs=1e-16)
    assert ATAN2(0.0, 0.0) == 0.0 and ATAN2(0.0, -1.0) == pytest.approx(math.pi)


@pytest.mark.parametrize("name", ["exp", "log", "sin", "cos", "asin"])
def test_interpreted_source_gives_the_compiled_bits(name: str) -> None:
    x = RNG.uniform(0.01, 1.0, 200)
    fn = getattr(libm, name)
    py = pure(fn, exact=True)
    assert py is not fn and py is not getattr(math, name)
    compiled = _scalar(fn)
    assert [py(float(v)) for v in x] == [compiled(float(v)) for v in x]
    assert pure(fn) is getattr(math, name)  # the default baseline calls Python's math
