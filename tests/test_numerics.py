"""Numerically safe learning (issue 5, part 3): with a learning rate of 1e6 and genomes at
the bounds, long lives keep every weight finite, motor outputs and sensor predictions in
[0, 1], and raise no floating-point warning.

The checks are :func:`check` of ``scripts/numerics_check.py``, here at a small size (the
script runs the full 10,000 epochs; docs/hardening.md has its output)."""

from __future__ import annotations

import importlib.util
import warnings
from pathlib import Path

import numpy as np
import pytest

from anticipate import controllers, kernel
from anticipate.config import ControllerConfig
from anticipate.sim import _math
from anticipate.sim.rng import life_keys

LEARNERS = [a for a, c in controllers.REGISTRY.items() if c.learns]

_spec = importlib.util.spec_from_file_location(
    "numerics_check", Path(__file__).resolve().parents[1] / "scripts" / "numerics_check.py")
numerics_check = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(numerics_check)


@pytest.mark.parametrize("arch", ["aaa", "autoteaching"])
@pytest.mark.parametrize("kind", ["bounds", "uniform"])
def test_huge_learning_rate_stays_finite_and_bounded(arch, kind):
    """1,000 epochs of 8 lives at learning rate 1e6 from genomes at +-10 (random signs) or
    uniform in [-10, 10]: finite weights, motor outputs and predictions in [0, 1], the numpy
    forward pass from the weights agrees with the kernel, no warning."""
    r = numerics_check.check(arch, kind, epochs=1000, lives=8, segment=250, lr=1e6, seed=1)
    assert r["failures"] == []
    assert np.isfinite(r["max_abs_weight"]) and r["max_abs_weight"] < 1e8
    assert 0.0 <= r["min_motor"] <= r["max_motor"] <= 1.0
    assert r["max_motor_mismatch"] < numerics_check.MOTOR_TOLERANCE["float32"]
    if arch == "aaa":
        assert 0.0 <= r["min_prediction"] <= r["max_prediction"] <= 1.0
        assert r["max_error"] <= 2.0  # 4 predictions, 1/2 (s - p)^2 each
    else:
        assert r["max_error"] <= 1.0  # 2 motors


def test_many_short_epochs_at_the_bounds():
    """5,000 epochs of 50 steps (a quarter of a million steps a life) at learning rate 1e6."""
    for arch in ("aaa", "autoteaching"):
        r = numerics_check.check(arch, "bounds", epochs=5000, lives=4, epoch_steps=50,
                                 segment=1000, lr=1e6, seed=2)
        assert r["failures"] == [], (arch, r["failures"])


def test_runaway_weights_stop_growing():
    """Huge steps drive every unit into saturation, where the clamped float32 sigmoid is
    exactly 1 or 1/(1 + e^30) ~ 9.4e-14 and its derivative y (1 - y) is 0 or ~9.4e-14: learning
    stalls, so the largest weight after 1,000 epochs is (nearly) that after 100."""
    early = numerics_check.check("aaa", "bounds", epochs=100, lives=4, segment=100, seed=3)
    late = numerics_check.check("aaa", "bounds", epochs=1000, lives=4, segment=100, seed=3)
    assert early["failures"] == late["failures"] == []
    assert late["max_abs_weight"] < 2.0 * early["max_abs_weight"]
    floor = 1.0 / (1.0 + np.exp(_math.EXP_CLAMP_SINGLE))
    assert late["min_motor"] >= floor * (1 - 1e-4)


def test_sigmoid_is_bounded_and_finite_for_every_input():
    """The kernel's sigmoid: in [0, 1], finite and monotone for any float, infinities too."""
    xs = np.concatenate([[-np.inf, -1e308, -710.0, -60.0, -37.0, 0.0, 37.0, 60.0, 710.0, 1e308,
                          np.inf],
                         np.linspace(-100, 100, 2001)])
    with np.errstate(all="raise"), warnings.catch_warnings():
        warnings.simplefilter("error")
        ys = np.array([_math.sigmoid(float(x)) for x in np.sort(xs)])
    assert np.all(np.isfinite(ys)) and np.all((ys >= 0.0) & (ys <= 1.0))
    assert np.all(np.diff(ys) >= 0.0)
    assert _math.sigmoid(60.0) == 1.0 and _math.sigmoid(np.inf) == 1.0
    assert 0.0 < _math.sigmoid(-np.inf) < 1e-26


@pytest.mark.parametrize("arch", LEARNERS)
def test_default_learning_rate_from_the_bounds_is_clean(arch):
    """Each learner's default rate (the paper's: AAA 0.1, auto-teaching 0.2) from the bounds:
    all finite, no warning."""
    lr = ControllerConfig(arch=arch).learning_rate
    ctrl = controllers.get(arch)
    g = 10.0 * np.random.default_rng(4).choice([-1.0, 1.0], (16, ctrl.n_genes))
    with np.errstate(all="raise"), warnings.catch_warnings():
        warnings.simplefilter("error")
        res = kernel.run_lives(ctrl, g, np.zeros((1, 200), np.int8), life_keys(5, 16),
                                 life_keys(6, 16), kernel.KernelParams(learning_rate=lr))
    assert np.all(np.isfinite(res.final_weights)) and np.all(np.isfinite(res.error))
    assert np.all(np.isfinite(res.weight_norm))
