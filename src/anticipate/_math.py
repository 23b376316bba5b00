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

import numba as nb
import numpy as np
from numba import types
from numba.extending import overload
from numba.np.numpy_support import as_dtype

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


@overload(like, inline="always")
def _like(x, c):
    t = x.dtype if isinstance(x, types.Array) else x
    if isinstance(t, types.Float):
        to = as_dtype(t).type
        return lambda x, c: to(c)
    return None


def single(x) -> bool:
    """Whether ``x`` (a scalar or an array's dtype) is float32: a compile-time constant."""
    return np.asarray(x).dtype == np.float32


@overload(single, inline="always")
def _single(x):
    t = x.dtype if isinstance(x, types.Array) else x
    flag = isinstance(t, types.Float) and t.bitwidth == 32
    return lambda x: flag


@nb.njit(inline="always", cache=True)
def exp(x):
    """exp(x) by scaling and squaring.

    float64: clamp to +-60, Taylor degree 12 on x/256, 8 squarings.
    float32: clamp to +-30, Taylor degree 7 on x/64, 6 squarings."""
    if single(x):
        x = min(max(x, like(x, -EXP_CLAMP_SINGLE)), like(x, EXP_CLAMP_SINGLE))
        r = x * like(x, 1.0 / 64.0)
        p = like(x, 1.0 / 5040.0)
        p = p * r + like(x, 1.0 / 720.0)
        p = p * r + like(x, 1.0 / 120.0)
        p = p * r + like(x, 1.0 / 24.0)
        p = p * r + like(x, 1.0 / 6.0)
        p = p * r + like(x, 0.5)
        p = p * r + like(x, 1.0)
        p = p * r + like(x, 1.0)
        p = p * p
        p = p * p
        p = p * p
        p = p * p
        p = p * p
        p = p * p
        return p
    x = min(max(x, like(x, -EXP_CLAMP)), like(x, EXP_CLAMP))
    r = x * like(x, 1.0 / 256.0)
    # Horner form of sum_{n<=12} r^n / n!
    p = like(x, 1.0 / 479001600.0)
    p = p * r + like(x, 1.0 / 39916800.0)
    p = p * r + like(x, 1.0 / 3628800.0)
    p = p * r + like(x, 1.0 / 362880.0)
    p = p * r + like(x, 1.0 / 40320.0)
    p = p * r + like(x, 1.0 / 5040.0)
    p = p * r + like(x, 1.0 / 720.0)
    p = p * r + like(x, 1.0 / 120.0)
    p = p * r + like(x, 1.0 / 24.0)
    p = p * r + like(x, 1.0 / 6.0)
    p = p * r + like(x, 0.5)
    p = p * r + like(x, 1.0)
    p = p * r + like(x, 1.0)
    p = p * p
    p = p * p
    p = p * p
    p = p * p
    p = p * p
    p = p * p
    p = p * p
    p = p * p
    return p


@nb.njit(inline="always", cache=True)
def exp_bounded(x):
    """exp(x) for |x| <= 8: Taylor on x/16 (degree 9 in float64, 7 in float32), 4 squarings.

    About half the cost of :func:`exp`; for the IR curve, whose exponent is clamped to a
    bounded range before the call.
    """
    r = x * like(x, 1.0 / 16.0)
    if single(x):
        p = like(x, 1.0 / 5040.0)
    else:
        p = like(x, 1.0 / 362880.0)
        p = p * r + like(x, 1.0 / 40320.0)
        p = p * r + like(x, 1.0 / 5040.0)
    p = p * r + like(x, 1.0 / 720.0)
    p = p * r + like(x, 1.0 / 120.0)
    p = p * r + like(x, 1.0 / 24.0)
    p = p * r + like(x, 1.0 / 6.0)
    p = p * r + like(x, 0.5)
    p = p * r + like(x, 1.0)
    p = p * r + like(x, 1.0)
    p = p * p
    p = p * p
    p = p * p
    p = p * p
    return p


@nb.njit(inline="always", cache=True)
def sigmoid(x):
    """Logistic function 1 / (1 + e^-x); finite and in [0, 1] for every finite or infinite x."""
    one = like(x, 1.0)
    return one / (one + exp(-x))


@nb.njit(inline="always", cache=True)
def sin_small(x):
    """sin(x) for |x| <= 0.4 (Taylor to x^15 in float64, x^9 in float32)."""
    x2 = x * x
    if single(x):
        p = like(x, 1.0 / 362880.0)
    else:
        p = like(x, -1.0 / 1307674368000.0)
        p = p * x2 + like(x, 1.0 / 6227020800.0)
        p = p * x2 - like(x, 1.0 / 39916800.0)
        p = p * x2 + like(x, 1.0 / 362880.0)
    p = p * x2 - like(x, 1.0 / 5040.0)
    p = p * x2 + like(x, 1.0 / 120.0)
    p = p * x2 - like(x, 1.0 / 6.0)
    return x + x * x2 * p


@nb.njit(inline="always", cache=True)
def cos_small(x):
    """cos(x) for |x| <= 0.4 (Taylor to x^16 in float64, x^10 in float32)."""
    x2 = x * x
    if single(x):
        p = like(x, -1.0 / 3628800.0)
    else:
        p = like(x, 1.0 / 20922789888000.0)
        p = p * x2 - like(x, 1.0 / 87178291200.0)
        p = p * x2 + like(x, 1.0 / 479001600.0)
        p = p * x2 - like(x, 1.0 / 3628800.0)
    p = p * x2 + like(x, 1.0 / 40320.0)
    p = p * x2 - like(x, 1.0 / 720.0)
    p = p * x2 + like(x, 1.0 / 24.0)
    p = p * x2 - like(x, 0.5)
    return like(x, 1.0) + x2 * p


@nb.njit(inline="always", cache=True)
def sinc_small(x):
    """sin(x)/x for |x| <= 0.4, exactly 1 at x = 0 (no division, so no 0/0)."""
    x2 = x * x
    if single(x):
        p = like(x, 1.0 / 362880.0)
    else:
        p = like(x, -1.0 / 1307674368000.0)
        p = p * x2 + like(x, 1.0 / 6227020800.0)
        p = p * x2 - like(x, 1.0 / 39916800.0)
        p = p * x2 + like(x, 1.0 / 362880.0)
    p = p * x2 - like(x, 1.0 / 5040.0)
    p = p * x2 + like(x, 1.0 / 120.0)
    p = p * x2 - like(x, 1.0 / 6.0)
    return like(x, 1.0) + x2 * p


def exp_reference(x: np.ndarray) -> np.ndarray:
    """numpy's exp with the (float64) kernel's clamp, for tests."""
    return np.exp(np.clip(x, -EXP_CLAMP, EXP_CLAMP))


def sigmoid_reference(x: np.ndarray) -> np.ndarray:
    """numpy's logistic function with the float64 kernel's clamp: for the plain-numpy
    references."""
    return 1.0 / (1.0 + exp_reference(-np.asarray(x, dtype=np.float64)))
