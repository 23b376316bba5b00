"""Elementary functions the compiled kernel can vectorise.

Numba cannot vectorise a loop that calls libm (``math.exp``, ``math.sin``): the call stays
scalar and the whole robot loop with it.  The functions here use only ``+ - * /``, ``sqrt``,
``min``/``max`` and selects, so a loop over robots that calls them compiles to SIMD code.
They are deterministic (no fast-math), so a lane of a SIMD loop and a scalar call give the same
bits, which is what makes results independent of batch size.

Accuracy (float64): ``exp`` relative error < 1e-12 on [-60, 60]; ``sin_small``/``cos_small``
absolute error < 1e-16 for |x| <= 0.4 (kinematics only ever rotates by small angles).
"""

from __future__ import annotations

import numba as nb
import numpy as np

#: Arguments of ``exp`` are clamped to this range; ``exp(60)`` ~ 1e26 is still finite and a
#: sigmoid is saturated to the last bit long before.
EXP_CLAMP = 60.0


@nb.njit(inline="always", cache=True)
def exp(x: float) -> float:
    """exp(x) by scaling and squaring: Taylor degree 12 on x/256, then 8 squarings."""
    x = min(max(x, -EXP_CLAMP), EXP_CLAMP)
    r = x * (1.0 / 256.0)
    # Horner form of sum_{n<=12} r^n / n!
    p = 1.0 / 479001600.0
    p = p * r + 1.0 / 39916800.0
    p = p * r + 1.0 / 3628800.0
    p = p * r + 1.0 / 362880.0
    p = p * r + 1.0 / 40320.0
    p = p * r + 1.0 / 5040.0
    p = p * r + 1.0 / 720.0
    p = p * r + 1.0 / 120.0
    p = p * r + 1.0 / 24.0
    p = p * r + 1.0 / 6.0
    p = p * r + 0.5
    p = p * r + 1.0
    p = p * r + 1.0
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
def exp_bounded(x: float) -> float:
    """exp(x) for |x| <= 8 (relative error < 1e-9): Taylor degree 9 on x/16, 4 squarings.

    About half the cost of :func:`exp`; for the IR curve, whose exponent is clamped to a
    bounded range before the call.
    """
    r = x * (1.0 / 16.0)
    p = 1.0 / 362880.0
    p = p * r + 1.0 / 40320.0
    p = p * r + 1.0 / 5040.0
    p = p * r + 1.0 / 720.0
    p = p * r + 1.0 / 120.0
    p = p * r + 1.0 / 24.0
    p = p * r + 1.0 / 6.0
    p = p * r + 0.5
    p = p * r + 1.0
    p = p * r + 1.0
    p = p * p
    p = p * p
    p = p * p
    p = p * p
    return p


@nb.njit(inline="always", cache=True)
def sigmoid(x: float) -> float:
    """Logistic function 1 / (1 + e^-x); finite and in [0, 1] for every finite or infinite x."""
    return 1.0 / (1.0 + exp(-x))


@nb.njit(inline="always", cache=True)
def sin_small(x: float) -> float:
    """sin(x) for |x| <= 0.4 (Taylor to x^15)."""
    x2 = x * x
    p = -1.0 / 1307674368000.0
    p = p * x2 + 1.0 / 6227020800.0
    p = p * x2 - 1.0 / 39916800.0
    p = p * x2 + 1.0 / 362880.0
    p = p * x2 - 1.0 / 5040.0
    p = p * x2 + 1.0 / 120.0
    p = p * x2 - 1.0 / 6.0
    return x + x * x2 * p


@nb.njit(inline="always", cache=True)
def cos_small(x: float) -> float:
    """cos(x) for |x| <= 0.4 (Taylor to x^16)."""
    x2 = x * x
    p = 1.0 / 20922789888000.0
    p = p * x2 - 1.0 / 87178291200.0
    p = p * x2 + 1.0 / 479001600.0
    p = p * x2 - 1.0 / 3628800.0
    p = p * x2 + 1.0 / 40320.0
    p = p * x2 - 1.0 / 720.0
    p = p * x2 + 1.0 / 24.0
    p = p * x2 - 0.5
    return 1.0 + x2 * p


@nb.njit(inline="always", cache=True)
def sinc_small(x: float) -> float:
    """sin(x)/x for |x| <= 0.4, exactly 1 at x = 0 (no division, so no 0/0)."""
    x2 = x * x
    p = -1.0 / 1307674368000.0
    p = p * x2 + 1.0 / 6227020800.0
    p = p * x2 - 1.0 / 39916800.0
    p = p * x2 + 1.0 / 362880.0
    p = p * x2 - 1.0 / 5040.0
    p = p * x2 + 1.0 / 120.0
    p = p * x2 - 1.0 / 6.0
    return 1.0 + x2 * p


def exp_reference(x: np.ndarray) -> np.ndarray:
    """numpy's exp with the same clamp, for tests."""
    return np.exp(np.clip(x, -EXP_CLAMP, EXP_CLAMP))


def sigmoid_reference(x: np.ndarray) -> np.ndarray:
    """numpy's logistic function with the kernel's clamp: for the plain-numpy references."""
    return 1.0 / (1.0 + exp_reference(-np.asarray(x, dtype=np.float64)))
