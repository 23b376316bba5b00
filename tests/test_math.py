"""The kernel's elementary functions (anticipate.sim._math) against numpy, in both precisions,
and the rule that a float32 computation stays float32 (no silent widening to float64)."""

from __future__ import annotations

import numba as nb
import numpy as np
import pytest

from anticipate.sim import _math, sensing, world
from anticipate.sim.sensors import CURVE_PARAMS, ir_curve


@nb.njit(cache=True)
def _many(kind, xs):
    out = np.empty_like(xs)
    for k in range(xs.size):
        x = xs[k]
        if kind == 0:
            out[k] = _math.exp(x)
        elif kind == 1:
            out[k] = _math.sigmoid(x)
        elif kind == 2:
            out[k] = _math.exp_bounded(x)
        elif kind == 3:
            out[k] = _math.sin_small(x)
        elif kind == 4:
            out[k] = _math.cos_small(x)
        else:
            out[k] = _math.sinc_small(x)
    return out


def _ref(kind, x, clamp):
    x = x.astype(np.float64)
    if kind == 0:
        return np.exp(np.clip(x, -clamp, clamp))
    if kind == 1:
        return 1.0 / (1.0 + np.exp(-np.clip(x, -clamp, clamp)))
    if kind == 2:
        return np.exp(x)
    if kind == 3:
        return np.sin(x)
    if kind == 4:
        return np.cos(x)
    return np.where(x == 0, 1.0, np.sin(x) / np.where(x == 0, 1.0, x))


# (kind, range in float64, in float32, relative?, float64 bound, float32 bound): the table
# of the _math docstring
CASES = [
    (0, 60.0, 30.0, True, 1e-12, 3e-5),
    (1, 60.0, 60.0, False, 1e-13, 2e-6),
    (2, 8.0, 8.0, True, 1e-8, 5e-6),
    (3, 0.4, 0.4, False, 1e-16, 1e-7),
    (4, 0.4, 0.4, False, 2e-16, 1e-7),
    (5, 0.4, 0.4, False, 2e-16, 1e-7),
]


@pytest.mark.parametrize("dtype", [np.float64, np.float32])
@pytest.mark.parametrize("kind, span64, span32, relative, bound64, bound32", CASES)
def test_accuracy_against_numpy(dtype, kind, span64, span32, relative, bound64, bound32):
    single = dtype is np.float32
    bound, span = (bound32, span32) if single else (bound64, span64)
    xs = np.linspace(-span, span, 200_001).astype(dtype)
    got = _many(kind, xs)
    assert got.dtype == dtype
    clamp = _math.EXP_CLAMP if dtype is np.float64 else _math.EXP_CLAMP_SINGLE
    ref = _ref(kind, xs, clamp)
    err = np.abs(got.astype(np.float64) - ref)
    if relative:
        err = err / ref
    assert err.max() < bound, (kind, dtype, err.max())


def test_float32_sigmoid_saturates_so_learning_stops():
    """float32: sigmoid(30) rounds to 1 and sigmoid(-30) ~ 9.4e-14, so a saturated unit's
    derivative y (1 - y) is 0 or ~1e-13 (tests/test_numerics.py relies on this)."""
    y = _many(1, np.array([-np.inf, -1e30, -30.0, 30.0, 1e30, np.inf], np.float32))
    assert y[3] == y[4] == y[5] == 1.0
    assert np.all(y[:3] == y[0]) and 0.0 < y[0] < 1e-13


@pytest.mark.parametrize("dtype", [np.float32, np.float64])
def test_like_and_single_follow_the_argument(dtype):
    @nb.njit
    def f(x):
        return _math.like(x, 0.1), _math.single(x)

    c, flag = f(dtype(1.0))
    assert c == float(dtype(0.1)) and flag == (dtype is np.float32)


def test_float32_physics_stays_float32():
    """Every kernel function called with float32 arguments returns float32: no constant of
    the code widens the arithmetic to float64 (which would halve the SIMD width)."""
    f = np.float32
    p = tuple(f(v) for v in CURVE_PARAMS)

    @nb.njit
    def probe(x, y, c, s):
        out = world.move(x, y, f(0.1), c, s, f(0.03), f(0.05), f(0.1), f(0.053))
        w = world.wheel_speeds(f(0.2), f(0.9), f(0.08))
        r = sensing.curve_sensor(1, x, y, c, s, f(2.0), f(0.6), f(0.2), f(0.0275), p)
        n = sensing.add_noise(r, f(0.5), f(0.03))
        m = sensing.pair_means(r, r, r, r, r, r, r, r)
        v = ir_curve(f(0.01), c, s, p)
        return out, w, r, n, m, v

    probe(f(0.3), f(0.1), f(1.0), f(0.0))
    (sig,) = probe.signatures
    ret = probe.nopython_signatures[0].return_type
    flat = []

    def walk(t):
        if hasattr(t, "types"):
            for u in t.types:
                walk(u)
        else:
            flat.append(t)

    walk(ret)
    assert flat and all(t == nb.float32 for t in flat), ret


@nb.njit(cache=True)
def _fma(a, b, c):
    out = np.empty_like(a)
    for k in range(a.size):
        out[k] = _math.fma(a[k], b[k], c[k])
    return out


@pytest.mark.parametrize("dtype", [np.float32, np.float64])
def test_fma_rounds_once(dtype):
    """``_math.fma(a, b, c)`` is a * b + c with one rounding: exact in float64 arithmetic for
    float32 operands (the product of two float32 values fits a float64 exactly), and for
    float64 it keeps the low part of a product that a rounded multiply loses:
    (1 + 2^-30)(1 - 2^-30) - 1 = -2^-60, where the rounded product is exactly 1 (2^-13 and
    -2^-26 in float32)."""
    rng = np.random.default_rng(0)
    a, b, c = (rng.uniform(-2, 2, 1000).astype(dtype) for _ in range(3))
    got = _fma(a, b, c)
    assert got.dtype == dtype
    if dtype == np.float32:
        exact = (a.astype(np.float64) * b.astype(np.float64) + c.astype(np.float64))
        assert np.array_equal(got, exact.astype(np.float32))
        assert not np.array_equal(got, (a * b) + c)  # two roundings differ somewhere
    e = dtype(2.0 ** -30 if dtype == np.float64 else 2.0 ** -13)
    one = np.ones(1, dtype)
    assert dtype(one[0] + e) * dtype(one[0] - e) == one[0]  # the rounded product loses it
    assert _fma(one + e, one - e, -one)[0] == -e * e
