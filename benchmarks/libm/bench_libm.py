"""Speed and accuracy of ppcrl.core.libm against glibc (one run, one table).

    .venv/bin/python benchmarks/libm/bench_libm.py

Prints ns per element of a loop over 4,096 values (best of 7 × 200 calls), the largest
relative and ulp error against glibc, whether the interpreted version gives the same bits,
and whether the compiled loop contains packed-double (ymm/zmm) instructions.
"""

import math
import time

import numpy as np
from numba import njit

from ppcrl.bench.pure import pure
from ppcrl.core import libm as F

N = 4096


def _loop1(fn):  # type: ignore[no-untyped-def]
    @njit(cache=False, error_model="numpy")
    def k(x, out):  # type: ignore[no-untyped-def]
        for i in range(x.shape[0]):
            out[i] = fn(x[i])

    return k


def _loop2(fn):  # type: ignore[no-untyped-def]
    @njit(cache=False, error_model="numpy")
    def k(y, x, out):  # type: ignore[no-untyped-def]
        for i in range(x.shape[0]):
            out[i] = fn(y[i], x[i])

    return k


def _best_ns(k, *args) -> float:  # type: ignore[no-untyped-def]
    k(*args)
    best = math.inf
    for _ in range(7):
        t = time.perf_counter()
        for _ in range(200):
            k(*args)
        best = min(best, (time.perf_counter() - t) / 200 / N * 1e9)
    return best


def _vectorized(k) -> bool:  # type: ignore[no-untyped-def]
    asm = next(iter(k.inspect_asm().values()))
    return any(("zmm" in line or "ymm" in line) and "pd" in line for line in asm.splitlines())


def main() -> None:
    rng = np.random.default_rng(1)
    unary = {
        "exp": (F.exp, math.exp, rng.uniform(-50, 5, N)),
        "log": (F.log, math.log, np.exp(rng.uniform(-21, 21, N))),
        "sin": (F.sin, math.sin, rng.uniform(-100, 100, N)),
        "cos": (F.cos, math.cos, rng.uniform(-100, 100, N)),
        "asin": (F.asin, math.asin, rng.uniform(-1, 1, N)),
    }
    print(f"{'fn':6} {'custom ns':>10} {'libm ns':>8} {'max rel':>9} {'max ulp':>8} py==jit vec")
    for name, (custom, ref, x) in unary.items():
        kc, km = _loop1(custom), _loop1(njit(lambda v, f=ref: f(v)))
        out, out_ref = np.empty(N), np.empty(N)
        tc, tm = _best_ns(kc, x, out), _best_ns(km, x, out_ref)
        rel = np.max(np.abs(out - out_ref) / np.maximum(np.abs(out_ref), 1e-300))
        ulp = np.max(np.abs(out - out_ref) / np.spacing(np.abs(out_ref)))
        same = np.array_equal([pure(custom, exact=True)(float(v)) for v in x[:400]], out[:400])
        print(f"{name:6} {tc:10.2f} {tm:8.2f} {rel:9.2e} {ulp:8.1f} {same!s:7} {_vectorized(kc)}")
    y, x = rng.uniform(-30, 30, N), rng.uniform(-30, 30, N)
    kc, km = _loop2(F.atan2), _loop2(njit(lambda a, b: math.atan2(a, b)))
    out, out_ref = np.empty(N), np.empty(N)
    tc, tm = _best_ns(kc, y, x, out), _best_ns(km, y, x, out_ref)
    rel = np.max(np.abs(out - out_ref) / np.maximum(np.abs(out_ref), 1e-300))
    ulp = np.max(np.abs(out - out_ref) / np.spacing(np.abs(out_ref)))
    py_atan2 = pure(F.atan2, exact=True)
    pairs = zip(y[:400], x[:400], strict=True)
    same = np.array_equal([py_atan2(float(a), float(b)) for a, b in pairs], out[:400])
    print(f"{'atan2':6} {tc:10.2f} {tm:8.2f} {rel:9.2e} {ulp:8.1f} {same!s:7} {_vectorized(kc)}")


if __name__ == "__main__":
    main()
