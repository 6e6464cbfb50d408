"""Elementary functions written in plain floating-point arithmetic, so that LLVM can vectorise the loops
that call them (physics.md 11, speed hints; design.md 7).

``math.pow``, ``math.log`` and ``math.exp`` compile to calls into the C library, which no loop vectoriser
can widen without a vector math library.  A vector library (SVML) is not used on purpose: its vector and
scalar variants round differently, so a realization's bits would depend on which lane of which batch it
sat in.  The functions below are straight-line code (range reduction, a fixed polynomial, exponent
arithmetic on the IEEE bits) whose result is the same in every lane and in scalar code.

Accuracy (checked against ``math`` in tests/test_bench.py): ``exp`` and ``log`` within 1 ulp, ``pow_pos``
within a few ulp for |y ln x| < 10, ``cbrt`` within 1 ulp.  They are not correctly rounded: they differ
from the C library in the last bit or two, which is far below every tolerance of the verification suite.
"""
import math

from numba import njit, types
from numba.extending import intrinsic

from .flags import INLINE

# ln 2 split so that k * LN2_HI is exact for |k| < 2^20 (LN2_HI has 20 trailing zero bits)
LN2_HI = 6.93147180369123816490e-01
LN2_LO = 1.90821492927058770002e-10
LOG2E = 1.4426950408889634
SQRT_HALF_BITS = 0x3FE6A09E667F3BCD  # IEEE bits of sqrt(1/2): log reduces the mantissa to [sqrt(1/2), sqrt(2))
EXP_BIAS = 1023
MANTISSA_BITS = 52
DBL_MIN = 2.2250738585072014e-308  # smallest normal double
TWO54 = 18014398509481984.0  # 2^54, scales a subnormal argument of log into the normal range
THIRD = 1.0 / 3.0

# exp(r) = 1 + r + r^2 q(r), q(r) = sum_{k>=2} r^(k-2)/k!, truncated after r^13/13!: the first omitted term
# r^14/14! is < 5e-18 for |r| <= ln2/2
_E2 = 1.0 / 2.0
_E3 = 1.0 / 6.0
_E4 = 1.0 / 24.0
_E5 = 1.0 / 120.0
_E6 = 1.0 / 720.0
_E7 = 1.0 / 5040.0
_E8 = 1.0 / 40320.0
_E9 = 1.0 / 362880.0
_E10 = 1.0 / 3628800.0
_E11 = 1.0 / 39916800.0
_E12 = 1.0 / 479001600.0
_E13 = 1.0 / 6227020800.0

# log(1 + f) = 2 atanh(s), s = f/(2 + f), z = s^2: 2 atanh(s) = 2s + s R(z), R(z) = sum_{k>=1} 2 z^k/(2k+1),
# truncated after z^10: the first omitted term is < 2e-18 relative for |s| <= 3 - 2 sqrt(2)
_L1 = 2.0 / 3.0
_L2 = 2.0 / 5.0
_L3 = 2.0 / 7.0
_L4 = 2.0 / 9.0
_L5 = 2.0 / 11.0
_L6 = 2.0 / 13.0
_L7 = 2.0 / 15.0
_L8 = 2.0 / 17.0
_L9 = 2.0 / 19.0
_L10 = 2.0 / 21.0


@intrinsic
def _float_bits(typingctx, x):
    """The IEEE-754 bits of a float64 as an int64 (an LLVM bitcast, vectorisable)."""
    if x != types.float64:
        return None

    def codegen(context, builder, signature, args):
        return builder.bitcast(args[0], context.get_value_type(types.int64))

    return types.int64(types.float64), codegen


@intrinsic
def _bits_float(typingctx, i):
    """The float64 whose IEEE-754 bits are the int64 ``i`` (an LLVM bitcast, vectorisable)."""
    if i != types.int64:
        return None

    def codegen(context, builder, signature, args):
        return builder.bitcast(args[0], context.get_value_type(types.float64))

    return types.float64(types.int64), codegen


@intrinsic
def fma(typingctx, a, b, c):
    """a * b + c with a single rounding (llvm.fma: one vfmadd instruction, also in vector loops).

    The kernels are compiled without LLVM's 'contract' flag, because LLVM then fuses multiply-adds
    differently in vector code and in the scalar remainder of a loop, which would make a realization's bits
    depend on its lane; fused multiply-adds are written out explicitly where they pay.
    """
    if not (a == types.float64 and b == types.float64 and c == types.float64):
        return None

    def codegen(context, builder, signature, args):
        return builder.fma(*args)

    return types.float64(types.float64, types.float64, types.float64), codegen


@njit(**INLINE)
def pick(c, x, y):
    """``x if c else y`` as a bit blend of the two values, without a branch or a select of pointers.

    For a pair of loads that feed nothing but the choice, LLVM turns ``x if c else y`` into one load
    from a per-lane choice of two addresses, i.e. a gather instruction in a vector loop; the blend keeps
    two plain vector loads.  Exact: the result is x or y bit for bit.
    """
    m = -1 if c else 0
    return _bits_float((_float_bits(x) & m) | (_float_bits(y) & ~m))


@njit(**INLINE)
def exp(x):
    """e^x, branch-free: x = k ln2 + r with |r| <= ln2/2, Taylor polynomial of e^r, times 2^k.

    2^k is applied as two exact power-of-two factors so that results down to the subnormal range and up to
    overflow (inf) come out right; NaN propagates.
    """
    xc = x if x > -746.0 else -746.0  # below: e^x rounds to 0 (also maps NaN, restored at the end)
    xc = xc if xc < 710.0 else 710.0  # above: e^x overflows to inf
    k = math.floor(fma(xc, LOG2E, 0.5))
    kf = float(k)
    r = fma(-kf, LN2_LO, fma(-kf, LN2_HI, xc))
    # Estrin's scheme: the same polynomial as Horner's rule with a dependency chain of depth 5 instead of
    # 12, so that the exponential does not stall the pipelines of the lane loops (latency, not throughput,
    # limits them)
    r2 = r * r
    r4 = r2 * r2
    r8 = r4 * r4
    q01 = fma(_E3, r, _E2)
    q23 = fma(_E5, r, _E4)
    q45 = fma(_E7, r, _E6)
    q67 = fma(_E9, r, _E8)
    q89 = fma(_E11, r, _E10)
    q1011 = fma(_E13, r, _E12)
    q = fma(fma(q1011, r2, q89), r8, fma(fma(q67, r2, q45), r4, fma(q23, r2, q01)))
    y = 1.0 + fma(r2, q, r)
    k1 = k >> 1
    k2 = k - k1
    y = y * _bits_float((k1 + EXP_BIAS) << MANTISSA_BITS) * _bits_float((k2 + EXP_BIAS) << MANTISSA_BITS)
    return y if x == x else x


@njit(**INLINE)
def log(x):
    """Natural logarithm, branch-free: x = 2^k m with m in [sqrt(1/2), sqrt(2)), then
    log m = f - (f^2/2 - s (f^2/2 + R(s^2))), f = m - 1, s = f/(2 + f) (f is exact, so the leading term
    carries no rounding).  log(0) = -inf, log(x < 0) = NaN, log(inf) = inf.
    """
    sub = x < DBL_MIN
    xs = x * TWO54 if sub else x
    bits = _float_bits(xs)
    k = (bits - SQRT_HALF_BITS) >> MANTISSA_BITS
    m = _bits_float(bits - (k << MANTISSA_BITS))
    kf = float(k) - (54.0 if sub else 0.0)
    f = m - 1.0
    s = f / (2.0 + f)
    z = s * s
    # R(z) = z (L1 + L2 z + ... + L10 z^9) by Estrin's scheme (dependency depth 5 instead of 10)
    z2 = z * z
    z4 = z2 * z2
    z8 = z4 * z4
    R = fma(fma(_L10, z, _L9), z8, fma(fma(fma(_L8, z, _L7), z2, fma(_L6, z, _L5)), z4,
                                       fma(fma(_L4, z, _L3), z2, fma(_L2, z, _L1))))
    R = R * z
    hfsq = 0.5 * f * f
    y = fma(kf, LN2_HI, (f - (hfsq - s * (hfsq + R))) + kf * LN2_LO)
    y = y if x < math.inf else x  # inf and NaN
    y = y if x > 0.0 else (-math.inf if x == 0.0 else math.nan)
    return y


@njit(**INLINE)
def pow_pos(x, y):
    """x^y for x >= 0 as exp(y log x) (0^y = 0 for y > 0; NaN for x < 0).

    Used where y ln x is of order one (phase isentropes near rho*/rho = 1, configuration energy), where the
    rounding of log is not amplified by the exponential.
    """
    return exp(y * log(x))


@njit(**INLINE)
def cbrt(x):
    """x^(1/3) for x >= 0: exp(log(x)/3) (a few ulp) polished by one Newton step (about 1 ulp)."""
    y = exp(log(x) * THIRD)
    y = (y + y + x / (y * y)) * THIRD
    y = y if x < math.inf else x
    return y if x > 0.0 else (0.0 if x == 0.0 else math.nan)
