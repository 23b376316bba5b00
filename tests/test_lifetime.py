"""The compiled lifetime kernel: outcomes, learning across epochs, traces, determinism."""

from __future__ import annotations

import math

import numpy as np
import pytest

from anticipate import controllers, kernel
from anticipate.kernel import CRASH, TARGET, TIMEOUT, KernelParams, run_lives
from anticipate.sim import traces, world
from anticipate.sim.codes import DARK, WHITE
from anticipate.sim.rng import life_keys

AAA = controllers.get("aaa")
REACTIVE = controllers.get("reactive")
AUTO = controllers.get("autoteaching")


def _lives(ctrl, n, seed=0, epochs=3, params=None, **kw):
    g = np.random.default_rng(seed).uniform(-3, 3, (n, ctrl.n_genes))
    colours = np.resize(np.array([DARK, WHITE], np.int8), epochs)
    p = params or KernelParams(learning_rate=0.1)
    return g, colours, run_lives(ctrl, g, colours, life_keys((seed, 1), n),
                                 life_keys((seed, 2), n), p, **kw)


def test_straight_runner_crashes_at_the_step_computed_by_hand():
    """A reactive genome whose motors saturate (bias +20, no other weight) drives straight at
    (2 sig(20) - 1) * 0.08 m/s from the drawn start; it crashes at the first step where the
    disc touches a wall, computed here from the straight-line formula."""
    g = np.zeros((1, REACTIVE.n_genes))
    g[0, 25 + 5] = g[0, 25 + 6 + 5] = 20.0  # motor biases
    p = KernelParams(noise_sigma=0.0)
    key = life_keys(7, 1)
    res = run_lives(REACTIVE, g, np.zeros((1, 1), np.int8), key, key, p)
    x0, y0, th, tx, ty = kernel.start_state(REACTIVE, p, int(key[0]), 0, DARK)
    v = (2 / (1 + math.exp(-20)) - 1) * 0.08 * 0.1
    t = 0
    while True:
        t += 1
        x, y = x0 + t * v * math.cos(th), y0 + t * v * math.sin(th)
        if world.touches_wall(x, y, 0.0275, 0.6, 0.2):
            expected = CRASH
            break
        if world.in_target(x, y, tx, ty, 0.02):
            expected = TARGET
            break
    assert (res.outcome[0, 0], res.step[0, 0]) == (expected, t)


def test_fitness_is_500_minus_the_step_on_target_else_zero():
    """Epoch fitness T - t on reaching the target (t 1-based), 0 on a crash or a timeout."""
    _, _, res = _lives(AAA, 300, seed=1, epochs=4)
    hit = res.outcome == TARGET
    assert hit.any() and (res.outcome == CRASH).any()
    assert np.array_equal(res.fitness[hit], 500 - res.step[hit])
    assert np.all(res.fitness[~hit] == 0)
    assert np.all(res.step[res.outcome == TIMEOUT] == 500)
    assert np.all((res.step >= 1) & (res.step <= 500))
    assert np.all(res.life_fitness <= 500 * 4)


def _head(lives, n):
    """The first n lives of a result."""
    return kernel.Lives(*(getattr(lives, f)[:n] for f in ("outcome", "step", "fitness", "error",
                                                            "weight_norm", "final_weights")),
                          lives.traces, lives.robot_steps)


def test_same_results_for_any_batch_size_chunking_and_threads():
    """A life's outcomes and final weights are bit-identical whether it runs alone, in a batch
    of 1000, with other chunkings, with 1 or 2 threads, in the all-lanes kernel (compile-time
    lane count) or the narrow one."""
    n = 1000
    g = np.random.default_rng(2).uniform(-3, 3, (n, AAA.n_genes))
    colours = np.array([DARK, WHITE, DARK], np.int8)
    sk, nk = life_keys(11, n), life_keys(12, n)
    p = KernelParams(learning_rate=0.1)
    big = run_lives(AAA, g, colours, sk, nk, p, threads=2)
    one_thread = run_lives(AAA, g, colours, sk, nk, p, threads=1, unit=97)
    lanes = run_lives(AAA, g[:200], colours, sk[:200], nk[:200], p, unit=23, full=False)
    assert lanes.outcome.shape == (200, 3)
    for a, b in ((big, one_thread), (lanes, big)):
        b = b if a is not lanes else _head(b, 200)
        assert np.array_equal(a.outcome, b.outcome) and np.array_equal(a.step, b.step)
        assert np.array_equal(a.final_weights, b.final_weights)
        assert np.array_equal(a.error, b.error) and np.array_equal(a.weight_norm, b.weight_norm)
    for i in (0, 517, 999):
        alone = run_lives(AAA, g[i:i + 1], colours, sk[i:i + 1], nk[i:i + 1], p)
        assert np.array_equal(alone.outcome[0], big.outcome[i])
        assert np.array_equal(alone.step[0], big.step[i])
        assert np.array_equal(alone.final_weights[0], big.final_weights[i])


def test_an_all_lanes_units_last_lives_move_to_the_narrow_lanes_unchanged():
    """Once at most NARROW lives are in flight, the all-lanes kernel moves them into its first
    NARROW lanes and steps only those.  30 straight runners end their 3 epochs within a few
    hundred steps; 10 robots that spin in place (lanes 30-39) live on, and move mid-epoch.
    Each keeps the bits and the trace it has alone in the narrow kernel."""
    n = 40
    g = np.zeros((n, AAA.n_genes))
    g[:, 30] = g[:, 36] = 20.0  # motor biases: both wheels at full speed, straight on
    g[30:, 36] = -20.0          # lives 30-39: the wheels opposed, a spin on the spot
    colours = np.array([DARK, WHITE, DARK], np.int8)
    sk, nk = life_keys(5, n), life_keys(6, n)
    p = KernelParams(learning_rate=0.1)
    trace = [(39, 0), (35, 2)]  # the first moves between its epoch's steps
    res = run_lives(AAA, g, colours, sk, nk, p, trace=trace, threads=1, full=True)
    assert res.step[:30].sum(axis=1).max() < 500 and (res.outcome[30:] == TIMEOUT).all()
    for b, (i, e) in enumerate(trace):
        alone = run_lives(AAA, g[i:i + 1], colours, sk[i:i + 1], nk[i:i + 1], p,
                          trace=[(0, e)], full=False)
        assert np.array_equal(alone.traces[0], res.traces[b], equal_nan=True)
        for f in ("outcome", "step", "error", "weight_norm", "final_weights"):
            assert np.array_equal(getattr(alone, f)[0], getattr(res, f)[i]), f


def test_learning_carries_over_epochs_and_stops_when_off():
    """With learning off the weights stay the genome's; with it on they move, and the weight
    norm at the end of the last epoch is the norm of the final weights."""
    g, colours, on = _lives(AAA, 20, seed=3, epochs=5)
    assert not np.array_equal(on.final_weights, g)
    assert on.weight_norm[:, -1] == pytest.approx(np.linalg.norm(on.final_weights, axis=1),
                                                  rel=1e-12)
    _, _, off = _lives(AAA, 20, seed=3, epochs=5, params=KernelParams(learning_rate=0.0))
    # the genome as the float32 kernel holds it
    assert np.array_equal(off.final_weights, g.astype(np.float32))
    assert off.weight_norm == pytest.approx(np.repeat(np.linalg.norm(g, axis=1)[:, None], 5,
                                                      axis=1))


def test_wall_colour_changes_what_the_robot_does():
    """The same lives in white and in dark walls do not behave identically."""
    g = np.random.default_rng(4).uniform(-3, 3, (200, REACTIVE.n_genes))
    keys = life_keys(5, 200)
    p = KernelParams()
    dark = run_lives(REACTIVE, g, np.array([DARK], np.int8), keys, keys, p)
    white = run_lives(REACTIVE, g, np.array([WHITE], np.int8), keys, keys, p)
    assert not np.array_equal(dark.step, white.step)


def test_traces_follow_the_outcome():
    """A traced epoch has one row per step up to its outcome, then NaN; its last event is the
    recorded outcome and its poses stay inside the arena until a crash."""
    g, colours, res = _lives(AUTO, 50, seed=6, epochs=2, trace=[(3, 0), (10, 1), (49, 1)])
    for b, (li, e) in enumerate([(3, 0), (10, 1), (49, 1)]):
        tr = res.traces[b]
        t = res.step[li, e]
        assert np.all(np.isfinite(tr[:t])) and np.all(np.isnan(tr[t:]))
        assert np.array_equal(tr[:t, 0], np.arange(1, t + 1))
        ev = tr[t - 1, kernel.TRACE_FIELDS.index("event")]
        assert {1: TARGET, 2: CRASH, 3: TIMEOUT}[int(ev)] == res.outcome[li, e]
        x, y = tr[: t - 1, 1], tr[: t - 1, 2]
        assert np.all((x > 0.0275) & (x < 0.6 - 0.0275) & (y > 0.0275) & (y < 0.2 - 0.0275))


def test_same_start_keys_give_the_same_starts():
    """Lives sharing a start key meet the same start poses and targets (common random starts)."""
    p = KernelParams()
    a = kernel.start_state(AAA, p, 123, 4, DARK)
    b = kernel.start_state(AAA, p, 123, 4, DARK)
    c = kernel.start_state(AAA, p, 124, 4, DARK)
    assert a == b and a != c
    x, y, th, tx, ty = a
    assert 0.0285 <= x <= 0.5715 and 0.0285 <= y <= 0.1715 and -math.pi <= th < math.pi
    assert 0.02 <= tx <= 0.58 and 0.02 <= ty <= 0.18
    assert math.hypot(x - tx, y - ty) >= 0.02


def test_bad_inputs_are_refused():
    """Genomes of the wrong width and traces outside the batch are errors that say so."""
    with pytest.raises(ValueError, match=r"aaa needs genomes of shape \(n, 101\)"):
        run_lives(AAA, np.zeros((2, 37)), np.zeros(1, np.int8), life_keys(1, 2),
                  life_keys(1, 2), KernelParams())
    with pytest.raises(ValueError, match="trace"):
        run_lives(REACTIVE, np.zeros((2, 37)), np.zeros(1, np.int8), life_keys(1, 2),
                  life_keys(1, 2), KernelParams(), trace=[(5, 0)])


def test_a_life_run_in_segments_equals_the_life_run_at_once():
    """Running epochs 0-3 and then 4-9 from the final weights (epoch0 = 4) gives exactly the
    outcomes and weights of one 10-epoch life: learning state carries only in the weights."""
    n = 12
    g = np.random.default_rng(8).uniform(-3, 3, (n, AAA.n_genes))
    colours = np.resize(np.array([DARK, WHITE], np.int8), 10)
    sk, nk = life_keys(21, n), life_keys(22, n)
    p = KernelParams(learning_rate=0.1)
    whole = run_lives(AAA, g, colours, sk, nk, p)
    a = run_lives(AAA, g, colours[:4], sk, nk, p)
    b = run_lives(AAA, a.final_weights, colours[4:], sk, nk, p, epoch0=4)
    assert np.array_equal(np.hstack([a.outcome, b.outcome]), whole.outcome)
    assert np.array_equal(np.hstack([a.step, b.step]), whole.step)
    assert np.array_equal(b.final_weights, whole.final_weights)


def test_float64_precision_follows_the_float32_kernel():
    """``run.precision = "float64"``: the same lives computed in float64 start from the same
    poses and stay within rounding of the float32 ones over their first steps (the same
    physics and controller, only the floating-point type differs)."""
    n = 8
    g = np.random.default_rng(4).uniform(-3, 3, (n, REACTIVE.n_genes))
    sk = life_keys(5, n)
    trace = [(i, 0) for i in range(n)]
    single = run_lives(REACTIVE, g, np.array([WHITE], np.int8), sk, sk,
                       KernelParams(noise_sigma=0.0), trace=trace)
    double = run_lives(REACTIVE, g, np.array([WHITE], np.int8), sk, sk,
                       KernelParams(noise_sigma=0.0, precision="float64"), trace=trace)
    xy = slice(traces.TR_X, traces.TR_X + 2)
    steps = 20
    a, b = single.traces[:, :steps, xy], double.traces[:, :steps, xy]
    ok = np.isfinite(a) & np.isfinite(b)
    assert ok.sum() > n * 4 and not np.array_equal(a[ok], b[ok])
    assert np.max(np.abs(a[ok] - b[ok])) < 1e-4  # m, over 20 steps
    with pytest.raises(ValueError, match="precision 'float16'"):
        KernelParams(precision="float16").scalars()
