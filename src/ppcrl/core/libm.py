"""The elementary functions of the closed loop: exp, log, sin/cos, atan2, asin.

Every transcendental function the core evaluates comes from here, on every path (the
vectorized tile kernel, the general kernel, the interpreted baselines in exact mode), so
that one source of truth gives one set of bits whatever path a run takes.

Branch-free and written in plain IEEE arithmetic (+, −, ×, ÷, sqrt, fused multiply-add,
comparisons, integer bit manipulation), so that (a) LLVM vectorizes a loop that calls
them — glibc's scalar calls cannot be vectorized without SVML, which this llvmlite lacks —
(b) the interpreted versions give the same bits as the compiled ones (`fma` is the
hardware instruction compiled and exact rational arithmetic interpreted), and (c) results do
not depend on the machine's libm version. Algorithms: Cody–Waite argument reduction and
fdlibm, Taylor or minimax polynomials. Accuracy (tests/test_libm.py): ≤ 2 ulp against glibc; exp
covers all finite inputs (underflow to 0, overflow to inf), log all positive normal
inputs, sin/cos |x| < 1e5 rad (reduction by π/2 in three parts), asin |x| ≤ 1.
"""

import math
import struct
from fractions import Fraction
from typing import Any

from numba import types as nbt
from numba.extending import intrinsic, overload

from ppcrl.core.jit import NoRefcountCompiler, compiled

#: scalar, inlined into every caller (LLVM alwaysinline), no reference counting, no
#: Python wrapper (compiled code calls these; from Python, call `.py_func`)
#: Numba's decorators untyped: their stubs take neither `jit_options` nor the call that an
#: intrinsic's typing signature implies
_overload: Any = overload
_intrinsic: Any = intrinsic

_fjit = compiled(
    cache=True,
    nogil=True,
    error_model="numpy",
    forceinline=True,
    _nrt=False,
    no_cpython_wrapper=True,
    no_cfunc_wrapper=True,
    pipeline_class=NoRefcountCompiler,
)


def f64_from_bits(i: int) -> float:
    """The float64 whose IEEE bits are the int64 i."""
    return float(struct.unpack("<d", struct.pack("<q", int(i)))[0])


def f64_to_bits(x: float) -> int:
    """The IEEE bits of the float64 x as an int64."""
    return int(struct.unpack("<q", struct.pack("<d", float(x)))[0])


@_intrinsic
def _i2f(typingctx, i):
    from llvmlite import ir

    def codegen(context, builder, sig, args):
        return builder.bitcast(args[0], ir.DoubleType())

    return nbt.float64(nbt.int64), codegen


@_intrinsic
def _f2i(typingctx, x):
    from llvmlite import ir

    def codegen(context, builder, sig, args):
        return builder.bitcast(args[0], ir.IntType(64))

    return nbt.int64(nbt.float64), codegen


@_overload(f64_from_bits, jit_options={"cache": True})
def _ol_from_bits(i):
    return lambda i: _i2f(i)


@_overload(f64_to_bits, jit_options={"cache": True})
def _ol_to_bits(x):
    return lambda x: _f2i(x)


def fma(x: float, y: float, z: float) -> float:
    """x·y + z rounded once (IEEE 754 fusedMultiplyAdd): in compiled code the hardware
    instruction (llvm.fma), interpreted the exact rational value, rounded."""
    x, y, z = float(x), float(y), float(z)
    if not (math.isfinite(x) and math.isfinite(y) and math.isfinite(z)):
        return x * y + z
    exact = Fraction(x) * Fraction(y) + Fraction(z)
    if exact == 0:
        return x * y + z  # the sign of an exact zero, as IEEE 754 gives it
    try:
        return float(exact)
    except OverflowError:
        return math.copysign(math.inf, exact)


@_intrinsic
def _fma(typingctx, x, y, z):
    def codegen(context, builder, sig, args):
        return builder.fma(*args)

    return nbt.float64(nbt.float64, nbt.float64, nbt.float64), codegen


@_overload(fma, jit_options={"cache": True})
def _ol_fma(x, y, z):
    return lambda x, y, z: _fma(x, y, z)


_SHIFT = 6755399441055744.0  # 1.5·2^52: (x + _SHIFT) − _SHIFT rounds x to an integer
_LOG2E = 1.4426950408889634
_LN2_HI = 6.93147180369123816490e-01  # 32 significant bits: k·_LN2_HI is exact
_LN2_LO = 1.90821492927058770002e-10
_SQRT2 = 1.4142135623730951
_NAN = float("nan")
_NINF = float("-inf")
_MANT = 0x000FFFFFFFFFFFFF
#: e^r ≈ 1 + r + r²(E2 + E3 r + … + E11 r⁹) on |r| ≤ ln2/2 (× 1.0005): minimax for the
#: relative error (Remez exchange in 60-digit arithmetic, mpmath; max 3.6e-18 before the
#: coefficients are rounded), two terms fewer than the Taylor polynomial of the same accuracy
_E2 = 0.5000000000000011
_E3 = 0.16666666666666413
_E4 = 0.041666666666529996
_E5 = 0.008333333333494656
_E6 = 0.0013888888943678758
_E7 = 0.0001984126950627716
_E8 = 2.4801493042973214e-05
_E9 = 2.7557586534982085e-06
_E10 = 2.763027006918931e-07
_E11 = 2.5000045573220683e-08
_ONE = 0x3FF0000000000000


@_fjit
def exp(x):
    """e^x."""
    x = -1400.0 if x < -1400.0 else x  # NaN passes both clamps
    x = 1400.0 if x > 1400.0 else x
    kf = fma(x, _LOG2E, _SHIFT) - _SHIFT
    r = fma(-kf, _LN2_LO, fma(-kf, _LN2_HI, x))  # the first product is exact
    p = _E11
    p = fma(p, r, _E10)
    p = fma(p, r, _E9)
    p = fma(p, r, _E8)
    p = fma(p, r, _E7)
    p = fma(p, r, _E6)
    p = fma(p, r, _E5)
    p = fma(p, r, _E4)
    p = fma(p, r, _E3)
    p = fma(p, r, _E2)
    p = fma(p, r, 1.0)
    p = fma(p, r, 1.0)
    k = int(kf) if kf == kf else 0
    k1 = k >> 1
    k2 = k - k1
    return p * f64_from_bits((k1 + 1023) << 52) * f64_from_bits((k2 + 1023) << 52)


@_fjit
def log(x):
    """Natural logarithm (positive normal x; 0 → −inf, x < 0 or NaN → NaN)."""
    bits = f64_to_bits(x)
    e = (bits >> 52) - 1023
    m = f64_from_bits((bits & _MANT) | _ONE)
    big = m > _SQRT2
    m = 0.5 * m if big else m
    ef = float(e + 1) if big else float(e)
    f = (m - 1.0) / (m + 1.0)
    s = f * f
    p = 1.0 / 21.0
    p = fma(p, s, 1.0 / 19.0)
    p = fma(p, s, 1.0 / 17.0)
    p = fma(p, s, 1.0 / 15.0)
    p = fma(p, s, 1.0 / 13.0)
    p = fma(p, s, 1.0 / 11.0)
    p = fma(p, s, 1.0 / 9.0)
    p = fma(p, s, 1.0 / 7.0)
    p = fma(p, s, 1.0 / 5.0)
    p = fma(p, s, 1.0 / 3.0)
    f2 = 2.0 * f
    res = ef * _LN2_HI + (f2 + (f2 * s * p + ef * _LN2_LO))
    res = res + (x - x)  # NaN and inf in → NaN out
    res = _NINF if x == 0.0 else res
    return res if x >= 0.0 else _NAN


_TWO_OVER_PI = 6.36619772367581382433e-01
_PIO2_1 = 1.57079632673412561417e00  # first 33 bits of π/2
_PIO2_2 = 6.07710050630396597660e-11  # next 33 bits
_PIO2_3 = 2.02226624871116645580e-21  # next 33 bits
_S1 = -1.66666666666666324348e-01
_S2 = 8.33333333332248946124e-03
_S3 = -1.98412698298579493134e-04
_S4 = 2.75573137070700676789e-06
_S5 = -2.50507602534068634195e-08
_S6 = 1.58969099521155010221e-10
_C1 = 4.16666666666666019037e-02
_C2 = -1.38888888888741095749e-03
_C3 = 2.48015872894767294178e-05
_C4 = -2.75573143513906633035e-07
_C5 = 2.08757232129817482790e-09
_C6 = -1.13596475577881948265e-11


@_fjit
def sincos(x):
    """(sin x, cos x) for |x| < 1e5."""
    nf = (x * _TWO_OVER_PI + _SHIFT) - _SHIFT
    r = ((x - nf * _PIO2_1) - nf * _PIO2_2) - nf * _PIO2_3
    z = r * r
    # fdlibm __kernel_sin / __kernel_cos with no tail
    v = z * r
    ps = fma(z, fma(z, fma(z, fma(z, _S6, _S5), _S4), _S3), _S2)
    sr = fma(v, fma(z, ps, _S1), r)
    pc = z * fma(z, fma(z, fma(z, fma(z, fma(z, _C6, _C5), _C4), _C3), _C2), _C1)
    hz = 0.5 * z
    w = 1.0 - hz
    cr = w + fma(z, pc, (1.0 - w) - hz)
    q = int(nf) if nf == nf else 0
    odd = (q & 1) != 0
    s = cr if odd else sr
    c = sr if odd else cr
    s = -s if (q & 2) != 0 else s
    c = -c if ((q + 1) & 2) != 0 else c
    return s, c


@_fjit
def sin(x):
    """sin x for |x| < 1e5."""
    s, _ = sincos(x)
    return s


@_fjit
def cos(x):
    """cos x for |x| < 1e5."""
    _, c = sincos(x)
    return c


_AT0 = 3.33333333333329318027e-01
_AT1 = -1.99999999998764832476e-01
_AT2 = 1.42857142725034663711e-01
_AT3 = -1.11111104054623557880e-01
_AT4 = 9.09088713343650656196e-02
_AT5 = -7.69187620504482999495e-02
_AT6 = 6.66107313738753120669e-02
_AT7 = -5.83357013379057348645e-02
_AT8 = 4.97687799461593236017e-02
_AT9 = -3.65315727442169155270e-02
_AT10 = 1.62858201153657823623e-02
_TAN_PI_8 = 0.41421356237309503
_PIO4_HI = 7.85398163397448278999e-01
_PIO4_LO = 3.06161699786838301793e-17
_PIO2_HI = 1.57079632679489655800e00
_PIO2_LO = 6.12323399573676603587e-17
_PI_HI = 3.14159265358979311600e00
_PI_LO = 1.22464679914735317720e-16


@_fjit
def atan2(y, x):
    """atan2(y, x) in (−π, π] (no special handling of signed zeros or infinities)."""
    ax = abs(x)
    ay = abs(y)
    swap = ay > ax
    num = ax if swap else ay
    den = ay if swap else ax
    # t = a = num/den, or (a − 1)/(a + 1) = (num − den)/(num + den) above tan(π/8):
    # one division either way
    big = num > _TAN_PI_8 * den
    t = (num - den if big else num) / (num + den if big else den)
    t = t if den > 0.0 else num * 0.0
    z = t * t
    w = z * z
    s1 = z * fma(w, fma(w, fma(w, fma(w, fma(w, _AT10, _AT8), _AT6), _AT4), _AT2), _AT0)
    s2 = w * fma(w, fma(w, fma(w, fma(w, _AT9, _AT7), _AT5), _AT3), _AT1)
    res = _PIO4_HI - ((t * (s1 + s2) - _PIO4_LO) - t) if big else t - t * (s1 + s2)
    res = (_PIO2_HI - res) + _PIO2_LO if swap else res
    res = (_PI_HI - res) + _PI_LO if x < 0.0 else res
    return -res if y < 0.0 else res


@_fjit
def asin(x):
    """arcsin x for |x| ≤ 1."""
    return atan2(x, math.sqrt((1.0 - x) * (1.0 + x)))
