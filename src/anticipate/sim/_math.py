"""Elementary functions the compiled kernel can vectorise, in float32 or float64.

Numba cannot vectorise a loop that calls libm (``math.exp``, ``math.sin``): the call stays
scalar and the whole robot loop with it.  The functions here use only ``+ - * /``, ``sqrt``,
``min``/``max`` and selects, so a loop over robots that calls them compiles to SIMD code.
They are deterministic (no fast-math), so a lane of a SIMD loop and a scalar call give the same
bits, which is what makes results independent of batch size.

Precision follows the argument.  The kernel computes in float32 by default (``run.precision``:
twice the SIMD width of float64 and half the memory traffic; the lane buffer of 64 robots then
fits the L1 cache).  Every constant is written ``like(x, c)``: ``c`` in the floating-point type
of ``x``, folded at compile time, so a float32 expression never silently widens to float64
(numba types a bare ``0.5`` as float64).  ``single(x)`` is a compile-time flag that picks a
shorter polynomial for float32; the dead branch is removed by the compiler.

Accuracy (measured by tests/test_math.py):

==============  ===================================  ======================================
function        float64                              float32
==============  ===================================  ======================================
``exp``         rel. < 1e-12 on [-60, 60]            rel. < 3e-5 on [-30, 30]
``sigmoid``     abs. < 1e-13                         abs. < 2e-6 (clamped at +-30: 1 / 9e-14)
``exp_bounded`` rel. < 1e-8 on [-8, 8]               rel. < 5e-6 on [-8, 8]
``sin_small``   abs. < 1e-16 for abs(x) <= 0.4       abs. < 1e-7
==============  ===================================  ======================================
"""

from __future__ import annotations

import math

import numpy as np
from numba import types
from numba.extending import intrinsic, overload
from numba.np.numpy_support import as_dtype

from anticipate.sim._jit import OVERLOAD, helper

#: Arguments of ``exp`` are clamped to this range in float64; ``exp(60)`` ~ 1e26 is still
#: finite and a sigmoid is saturated to the last bit long before.
EXP_CLAMP = 60.0
#: The same in float32: ``sigmoid(30)`` rounds to 1 and ``sigmoid(-30)`` is 9.4e-14, so a
#: saturated unit still stops learning (its derivative y (1 - y) is 0 or ~1e-13).
EXP_CLAMP_SINGLE = 30.0

#: floating-point types the kernel can compute in (``run.precision``)
PRECISIONS = {"float32": np.float32, "float64": np.float64}


def like(x, c):
    """``c`` converted to the floating-point type of ``x`` (a scalar or an array's dtype).

    Only for compiled code; in Python use ``np.asarray(x).dtype.type(c)``."""
    return np.asarray(x).dtype.type(c)


@overload(like, jit_options=OVERLOAD)
def _like(x, c):
    t = x.dtype if isinstance(x, types.Array) else x
    if isinstance(t, types.Float):
        to = as_dtype(t).type
        return lambda x, c: to(c)
    return None


@intrinsic
def fma(typingctx, a, b, c):
    """``a * b + c`` rounded once (``llvm.fma``), for compiled code: where a sum of two
    products would otherwise leave the choice of which product to fuse to the compiler, which
    can choose differently in two kernel variants (a value stored by one loop and read by the
    next is an operand when loaded, a product when the compiler forwards it)."""
    if not (isinstance(a, types.Float) and a == b == c):
        return None

    def codegen(context, builder, signature, args):
        return builder.fma(*args)

    return a(a, b, c), codegen


def single(x) -> bool:
    """Whether ``x`` (a scalar or an array's dtype) is float32: a compile-time constant."""
    return np.asarray(x).dtype == np.float32


@overload(single, jit_options=OVERLOAD)
def _single(x):
    t = x.dtype if isinstance(x, types.Array) else x
    flag = isinstance(t, types.Float) and t.bitwidth == 32
    return lambda x: flag


def _taylor(degree: int, step: int = 1, first: int = 0, sign: bool = False) -> tuple[float, ...]:
    """Taylor coefficients ``1/n!`` for n = first, first+step, ... <= degree, highest degree
    first (Horner order); ``sign`` alternates them from - at ``first``."""
    ns = range(first, degree + 1, step)
    return tuple((-1.0 if sign and i % 2 == 0 else 1.0) / math.factorial(n)
                 for i, n in reversed(list(enumerate(ns))))


#: exp: sum_{n <= 12} r^n / n! (float64), n <= 7 (float32)
EXP_F64, EXP_F32 = _taylor(12), _taylor(7)
#: exp_bounded: n <= 9 (float64), n <= 7 (float32)
EXPB_F64, EXPB_F32 = _taylor(9), _taylor(7)
#: sin(x)/x - 1 = x^2 * P(x^2): P's coefficients -1/3!, 1/5!, ... up to 1/15! (float64), 1/9!
SIN_F64, SIN_F32 = _taylor(15, 2, 3, sign=True), _taylor(9, 2, 3, sign=True)
#: cos(x) - 1 = x^2 * P(x^2): -1/2!, 1/4!, ... up to 1/16! (float64), -1/10! (float32)
COS_F64, COS_F32 = _taylor(16, 2, 2, sign=True), _taylor(10, 2, 2, sign=True)


@helper
def horner(x, coeffs):
    """The polynomial with ``coeffs`` (highest degree first) at ``x``, in the type of ``x``:
    ``p = c0; p = p x + c_i``.  The loop has a compile-time trip count: LLVM unrolls it and
    folds each ``like`` to a constant, so a caller's lane loop stays SIMD."""
    p = like(x, coeffs[0])
    for i in range(1, len(coeffs)):
        p = p * x + like(x, coeffs[i])
    return p


@helper
def exp(x):
    """exp(x) by scaling and squaring.

    float64: clamp to +-60, Taylor degree 12 on x/256, 8 squarings.
    float32: clamp to +-30, Taylor degree 7 on x/64, 6 squarings."""
    if single(x):
        x = min(max(x, like(x, -EXP_CLAMP_SINGLE)), like(x, EXP_CLAMP_SINGLE))
        p = horner(x * like(x, 1.0 / 64.0), EXP_F32)
        for _ in range(6):
            p = p * p
        return p
    x = min(max(x, like(x, -EXP_CLAMP)), like(x, EXP_CLAMP))
    p = horner(x * like(x, 1.0 / 256.0), EXP_F64)
    for _ in range(8):
        p = p * p
    return p


@helper
def exp_bounded(x):
    """exp(x) for |x| <= 8: Taylor on x/16 (degree 9 in float64, 7 in float32), 4 squarings.

    About half the cost of :func:`exp`; for the IR curve, whose exponent is clamped to a
    bounded range before the call.
    """
    r = x * like(x, 1.0 / 16.0)
    p = horner(r, EXPB_F32) if single(x) else horner(r, EXPB_F64)
    for _ in range(4):
        p = p * p
    return p


@helper
def sigmoid(x):
    """Logistic function 1 / (1 + e^-x); finite and in [0, 1] for every finite or infinite x."""
    one = like(x, 1.0)
    return one / (one + exp(-x))


@helper
def sin_small(x):
    """sin(x) for |x| <= 0.4 (Taylor to x^15 in float64, x^9 in float32)."""
    x2 = x * x
    p = horner(x2, SIN_F32) if single(x) else horner(x2, SIN_F64)
    return x + x * x2 * p


@helper
def cos_small(x):
    """cos(x) for |x| <= 0.4 (Taylor to x^16 in float64, x^10 in float32)."""
    x2 = x * x
    p = horner(x2, COS_F32) if single(x) else horner(x2, COS_F64)
    return like(x, 1.0) + x2 * p


@helper
def sinc_small(x):
    """sin(x)/x for |x| <= 0.4, exactly 1 at x = 0 (no division, so no 0/0)."""
    x2 = x * x
    p = horner(x2, SIN_F32) if single(x) else horner(x2, SIN_F64)
    return like(x, 1.0) + x2 * p


def exp_reference(x: np.ndarray) -> np.ndarray:
    """numpy's exp with the (float64) kernel's clamp, for tests."""
    return np.exp(np.clip(x, -EXP_CLAMP, EXP_CLAMP))


def sigmoid_reference(x: np.ndarray) -> np.ndarray:
    """numpy's logistic function with the float64 kernel's clamp: for the plain-numpy
    references."""
    return 1.0 / (1.0 + exp_reference(-np.asarray(x, dtype=np.float64)))
