"""Learning rules against finite differences and plain-numpy references (paper §2.1, §3)."""

from __future__ import annotations

import numpy as np
import pytest

from anticipate import controllers
from anticipate.controllers import aaa, autoteaching, reactive
from anticipate.sim.lanes import LANES, R_FIRST, R_IN0, R_LR, R_LR2, R_OUT0, R_OUT1, W0, new_buffer


def _buffer(ctrl, genomes):
    return new_buffer(ctrl, np.asarray(genomes))


def _set_inputs(S, k, s):
    for i in range(4):
        S[(R_IN0 + i) * LANES + k] = s[i]


def _genes(ctrl, S, k):
    return S[(W0 + np.arange(ctrl.n_genes)) * LANES + k].copy()


def test_layouts_have_the_paper_sizes():
    """101 AAA weights (paper §4.1), 20 auto-teaching, 37 reactive; blocks tile the genome."""
    assert controllers.get("aaa").n_genes == 101
    assert controllers.get("autoteaching").n_genes == 20
    assert controllers.get("reactive").n_genes == 37
    for c in controllers.REGISTRY.values():
        stops = [b.start for b in c.blocks[1:]] + [c.n_genes]
        assert [b.stop for b in c.blocks] == stops
    with pytest.raises(ValueError, match="unknown architecture 'foo'; allowed: reactive"):
        controllers.get("foo")


def _aaa_loss(genome, x, s):
    _, p = aaa.predict_reference(genome, x)
    return 0.5 * float(np.sum((s - p) ** 2))


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_aaa_update_is_minus_lr_times_the_gradient(seed):
    """After acting on x, learning from the new inputs s moves every one of the 101 weights by
    -lr dE/dw, E = 1/2 ||s - s^(x)||^2 (central finite differences, float64, rel. error < 1e-4)."""
    rng = np.random.default_rng(seed)
    ctrl = controllers.get("aaa")
    genomes = rng.uniform(-3, 3, (3, ctrl.n_genes))
    xs, ss = rng.uniform(0, 1, (3, 4)), rng.uniform(0, 1, (3, 4))
    S = _buffer(ctrl, genomes)
    lr = 0.1
    for k in range(3):
        _set_inputs(S, k, xs[k])
        S[R_FIRST * LANES + k] = 1.0
        S[R_LR * LANES + k] = lr
        S[R_LR2 * LANES + k] = lr  # the model's rate: the same
    aaa.forward(S, LANES)  # act on x: the prediction of s is kept in the scratch rows
    for k in range(3):
        _set_inputs(S, k, ss[k])
        S[R_FIRST * LANES + k] = 0.0
    aaa.learn(S, LANES)
    h = 1e-6
    for k in range(3):
        moved = _genes(ctrl, S, k) - genomes[k]
        grad = np.empty(ctrl.n_genes)
        for g in range(ctrl.n_genes):
            up, down = genomes[k].copy(), genomes[k].copy()
            up[g] += h
            down[g] -= h
            grad[g] = (_aaa_loss(up, xs[k], ss[k]) - _aaa_loss(down, xs[k], ss[k])) / (2 * h)
        expected = -lr * grad
        scale = np.max(np.abs(expected))
        assert scale > 1e-8
        assert np.max(np.abs(moved - expected)) < 1e-4 * scale
        nonzero = np.abs(expected) > 1e-3 * scale
        assert np.all(np.abs(moved - expected)[nonzero] < 1e-4 * np.abs(expected)[nonzero])


def test_aaa_does_not_learn_on_an_epoch_first_step():
    """On an epoch's first step the stale prediction is ignored: no weight moves, error 0."""
    ctrl = controllers.get("aaa")
    g = np.random.default_rng(5).uniform(-2, 2, ctrl.n_genes)
    S = _buffer(ctrl, [g])
    _set_inputs(S, 0, [0.2, 0.9, 0.1, 0.4])
    S[R_FIRST * LANES] = 1.0
    S[R_LR * LANES] = 0.5
    aaa.step(S, LANES)
    assert np.array_equal(_genes(ctrl, S, 0), g)


def test_aaa_step_acts_with_the_updated_weights():
    """step = learn from the last prediction, then the forward pass with the new weights."""
    ctrl = controllers.get("aaa")
    g = np.random.default_rng(6).uniform(-2, 2, ctrl.n_genes)
    S = _buffer(ctrl, [g])
    _set_inputs(S, 0, [0.3, 0.1, 0.7, 0.0])
    S[R_FIRST * LANES] = 1.0
    S[R_LR * LANES] = 0.3
    aaa.step(S, LANES)
    _set_inputs(S, 0, [0.6, 0.2, 0.1, 0.5])
    S[R_FIRST * LANES] = 0.0
    aaa.step(S, LANES)
    a, _ = aaa.predict_reference(_genes(ctrl, S, 0), np.array([0.6, 0.2, 0.1, 0.5]))
    assert [S[R_OUT0 * LANES], S[R_OUT1 * LANES]] == pytest.approx(a, abs=1e-12)


@pytest.mark.parametrize("seed", [0, 1])
def test_autoteaching_update_is_the_delta_rule(seed):
    """The agent acts with o = sig(Wa x), then Wa += lr (t - o) o (1 - o) x^T, t = sig(Wt x);
    the teacher never changes."""
    rng = np.random.default_rng(seed)
    ctrl = controllers.get("autoteaching")
    g = rng.uniform(-3, 3, ctrl.n_genes)
    s = rng.uniform(0, 1, 4)
    S = _buffer(ctrl, [g])
    _set_inputs(S, 0, s)
    S[R_LR * LANES] = 0.2
    autoteaching.step(S, LANES)
    m = ctrl.matrices(g)
    o = 1 / (1 + np.exp(-(m["Wa"] @ np.append(s, 1.0))))
    assert [S[R_OUT0 * LANES], S[R_OUT1 * LANES]] == pytest.approx(o, abs=1e-12)
    expected = autoteaching.delta_rule_reference(g, s, 0.2)
    assert _genes(ctrl, S, 0) == pytest.approx(expected, abs=1e-12)
    assert np.array_equal(_genes(ctrl, S, 0)[10:], g[10:])


def test_autoteaching_delta_rule_descends_the_teacher_distance():
    """The delta rule is -lr times the gradient of 1/2 ||t - o||^2 with respect to Wa."""
    rng = np.random.default_rng(3)
    ctrl = controllers.get("autoteaching")
    g = rng.uniform(-2, 2, ctrl.n_genes)
    s = rng.uniform(0, 1, 4)

    def loss(genome):
        m = ctrl.matrices(genome)
        x = np.append(s, 1.0)
        o = 1 / (1 + np.exp(-(m["Wa"] @ x)))
        return 0.5 * np.sum((1 / (1 + np.exp(-(m["Wt"] @ x))) - o) ** 2)

    h, lr = 1e-6, 0.2
    grad = np.array([(loss(g + h * e) - loss(g - h * e)) / (2 * h) for e in np.eye(20)[:10]])
    # with t held fixed (the teacher is a target, not a path for the gradient)
    moved = autoteaching.delta_rule_reference(g, s, lr)[:10] - g[:10]
    assert moved == pytest.approx(-lr * grad, rel=1e-4, abs=1e-10)


def test_reactive_is_the_plain_forward_pass_and_never_learns():
    """The reactive control computes sig(W2 [sig(W1 [s, 1]), 1]) and keeps its weights."""
    rng = np.random.default_rng(4)
    ctrl = controllers.get("reactive")
    g = rng.uniform(-3, 3, ctrl.n_genes)
    s = rng.uniform(0, 1, 4)
    S = _buffer(ctrl, [g])
    _set_inputs(S, 0, s)
    S[R_LR * LANES] = 1.0
    reactive.step(S, LANES)
    expected = reactive.act_reference(g, s)
    assert [S[R_OUT0 * LANES], S[R_OUT1 * LANES]] == pytest.approx(expected, abs=1e-12)
    assert np.array_equal(_genes(ctrl, S, 0), g)


def test_layout_table_documents_every_gene():
    """The layout table names each block with its gene range."""
    text = controllers.get("aaa").layout_table()
    assert "genes  37- 76  W3  5x8" in text and "genes  77-100  W5  4x6" in text
