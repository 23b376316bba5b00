"""Tests of anticipate.evolution: operators' statistics, selection, ask/tell, determinism."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from anticipate.config import preset
from anticipate.evolution import (
    ESState,
    EvolutionStrategy,
    Optimizer,
    clip_to_bounds,
    gaussian_mutation,
    init_population,
    make_offspring,
    select,
    uniform_crossover,
    uniform_mutation,
)

PAPER = preset("paper").evolution


def sphere3(X: np.ndarray) -> np.ndarray:
    """Fitness to maximise: -||x - 3||^2 (optimum 0 at x = 3)."""
    return -np.sum((X - 3.0) ** 2, axis=1)


def rng(seed: int = 0) -> np.random.Generator:
    return np.random.default_rng(seed)


# --- operators -------------------------------------------------------------------------------


def test_init_population_range_and_dtype():
    """Initial genomes are float64, (n, G), uniform in [-init_range, init_range]."""
    P = init_population(rng(), 2000, 50, 1.5)
    assert P.shape == (2000, 50) and P.dtype == np.float64
    assert P.min() >= -1.5 and P.max() <= 1.5
    assert abs(P.mean()) < 0.02 and abs(P.var() - 1.5**2 / 3) < 0.02


def test_gaussian_mutation_rate_and_sigma():
    """Each gene mutates with probability `rate` (within 4 standard errors) and the change
    is N(0, sigma^2): mean ~ 0 and std within 3 % of sigma."""
    n, rate, sigma = 200_000, 0.1, 0.5
    x = rng(1).uniform(-1, 1, n)
    y = gaussian_mutation(rng(2), x, rate, sigma)
    assert y.dtype == np.float64 and y.shape == x.shape
    changed = y != x
    se = np.sqrt(rate * (1 - rate) / n)
    assert abs(changed.mean() - rate) < 4 * se
    delta = (y - x)[changed]
    assert abs(delta.mean()) < 4 * sigma / np.sqrt(changed.sum())
    assert abs(delta.std() / sigma - 1) < 0.03
    assert np.all(y[~changed] == x[~changed])
    assert np.all(x == rng(1).uniform(-1, 1, n))  # input untouched


def test_uniform_mutation_rate_and_amplitude():
    """Each gene mutates with probability `rate`; the change is U(-a, a): inside [-a, a],
    reaching close to both ends, with variance a^2/3 within 3 %."""
    n, rate, a = 200_000, 0.1, 1.0
    x = np.zeros(n)
    y = uniform_mutation(rng(3), x, rate, a)
    changed = y != x
    assert abs(changed.mean() - rate) < 4 * np.sqrt(rate * (1 - rate) / n)
    delta = y[changed]
    assert delta.min() >= -a and delta.max() <= a
    assert delta.min() < -0.99 * a and delta.max() > 0.99 * a
    assert abs(delta.var() / (a**2 / 3) - 1) < 0.03


def test_uniform_crossover_takes_each_gene_from_a_parent():
    """A crossover child's every gene comes from one of the two parents, about half from each."""
    a = rng(4).normal(size=10_000)
    b = rng(5).normal(size=10_000)
    c = uniform_crossover(rng(6), a, b)
    from_a, from_b = c == a, c == b
    assert np.all(from_a | from_b)
    assert abs(from_a.mean() - 0.5) < 4 * np.sqrt(0.25 / a.size)


def test_offspring_crossover_uses_two_different_parents():
    """With crossover_rate = 1 and no mutation, every offspring is a gene-wise mix of two
    *different* parents (never a copy of one parent, nor a mix of a parent with itself)."""
    cfg = dataclasses.replace(PAPER, mu=5, crossover_rate=1.0, mutation_rate=0.0)
    parents = rng(7).normal(size=(5, 60))
    kids = make_offspring(rng(8), parents, 500, cfg, bound=10.0)
    for kid in kids:
        match = kid[None, :] == parents  # (mu, G): which parent has this gene
        sources = np.flatnonzero(match.any(axis=1))
        assert np.all(match.any(axis=0))  # every gene from some parent
        assert len(sources) == 2  # exactly two different parents
        i, j = sources
        assert np.all(match[i] | match[j])


def test_offspring_without_crossover_copies_one_parent():
    """crossover_rate = 0 (or mu = 1) and no mutation: each offspring is a parent's copy,
    and the first parent is drawn uniformly."""
    parents = rng(9).normal(size=(4, 8))
    cfg = dataclasses.replace(PAPER, mu=4, crossover_rate=0.0, mutation_rate=0.0)
    kids = make_offspring(rng(10), parents, 4000, cfg, bound=10.0)
    which = np.array([np.flatnonzero((k == parents).all(axis=1))[0] for k in kids])
    counts = np.bincount(which, minlength=4)
    assert np.all(np.abs(counts - 1000) < 4 * np.sqrt(4000 * 0.25 * 0.75))
    single = np.ones((1, 8))
    cfg1 = dataclasses.replace(PAPER, mu=1, crossover_rate=1.0, mutation_rate=0.0)
    assert np.all(make_offspring(rng(11), single, 10, cfg1, bound=10.0) == 1.0)


def test_bounds_hold_after_mutation():
    """After make_offspring every gene lies in [-bound, bound], even with large mutations;
    clip_to_bounds is exact at the bound."""
    cfg = dataclasses.replace(PAPER, mu=3, mutation_rate=1.0, mutation_sigma=50.0)
    parents = np.array([[9.9] * 20, [-9.9] * 20, [0.0] * 20])
    kids = make_offspring(rng(12), parents, 1000, cfg, bound=10.0)
    assert kids.min() >= -10.0 and kids.max() <= 10.0
    assert np.any(kids == 10.0) and np.any(kids == -10.0)
    ucfg = dataclasses.replace(cfg, mutation="uniform", mutation_amplitude=50.0)
    kids = make_offspring(rng(13), parents, 1000, ucfg, bound=10.0)
    assert kids.min() >= -10.0 and kids.max() <= 10.0
    assert np.array_equal(clip_to_bounds(np.array([-11.0, 3.0, 12.0]), 10.0), [-10.0, 3.0, 10.0])


def test_select_best_stable_with_ties():
    """select returns the mu highest-fitness rows, best first; ties keep the earlier row."""
    f = np.array([1.0, 3.0, 2.0, 3.0, -np.inf, 2.0])
    G = np.zeros((6, 2))
    assert list(select(G, f, 4)) == [1, 3, 2, 5]
    assert list(select(G, f, 4)) == list(select(G, f.copy(), 4))
    with pytest.raises(ValueError, match="NaN"):
        select(G, np.array([1.0, np.nan, 0, 0, 0, 0]), 2)


# --- ask / tell ------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "selection, reevaluate, sizes",
    [("plus", True, [30, 30, 30]), ("plus", False, [30, 20, 20]), ("comma", True, [20, 20, 20])],
)
def test_ask_sizes(selection, reevaluate, sizes):
    """ask returns mu + lam (plus, re-evaluated; or generation 0) else lam genomes,
    and tell reports that many evaluations."""
    cfg = dataclasses.replace(PAPER, mu=10, lam=20, selection=selection,
                              reevaluate_parents=reevaluate)
    es = EvolutionStrategy(cfg, 5, 10.0, 1.0, seed=3)
    for n in sizes:
        X = es.ask()
        assert X.shape == (n, 5) and X.dtype == np.float64
        m = es.tell(X, sphere3(X))
        assert m["evaluations"] == n
        assert set(m) >= {"best", "mean", "median", "std", "evaluations", "generation"}


def test_plus_ask_lists_parents_first_and_generation0_is_random_init():
    """With plus selection the first mu rows of ask() are the current parents; generation 0's
    parents lie in [-init_range, init_range]."""
    cfg = dataclasses.replace(PAPER, mu=6, lam=12)
    es = EvolutionStrategy(cfg, 4, 10.0, 0.5, seed=0)
    assert np.isnan(es.state.parent_fitness).all() and es.state.generation == 0
    X = es.ask()
    assert np.array_equal(X[:6], es.state.parents)
    assert np.abs(es.state.parents).max() <= 0.5
    assert np.array_equal(es.ask(), X)  # idempotent until tell
    es.tell(X, sphere3(X))
    assert np.array_equal(es.ask()[:6], es.state.parents)


def test_tell_metrics_values():
    """tell's metrics summarise the fitness values it was told."""
    cfg = dataclasses.replace(PAPER, mu=2, lam=4)
    es = EvolutionStrategy(cfg, 3, 10.0, 1.0, seed=0)
    X = es.ask()
    f = np.array([1.0, 2.0, 3.0, 4.0, 5.0, 6.0])
    m = es.tell(X, f)
    assert m["best"] == 6.0 and m["mean"] == 3.5 and m["median"] == 3.5
    assert m["std"] == pytest.approx(np.std(f)) and m["generation"] == 0
    genome, fitness = es.best()
    assert fitness == 6.0 and np.array_equal(genome, X[5])
    with pytest.raises(ValueError):
        es.tell(es.ask(), np.zeros(3))
    with pytest.raises(ValueError, match="NaN"):
        es.tell(es.ask(), np.full(6, np.nan))


def test_plus_keeps_best_initial_individual_comma_may_lose_it():
    """On a fixed fitness whose optimum is the best initial parent, plus selection keeps that
    parent for ever (elitism); comma selection with strong mutation loses it."""
    cfg = dataclasses.replace(PAPER, mu=5, lam=20, mutation_rate=1.0, crossover_rate=0.0)
    probe = EvolutionStrategy(cfg, 6, 10.0, 1.0, seed=4)
    x0 = probe.state.parents[2].copy()

    def fitness(X):
        return -np.sum((X - x0) ** 2, axis=1)

    for selection, kept in (("plus", True), ("comma", False)):
        es = EvolutionStrategy(dataclasses.replace(cfg, selection=selection), 6, 10.0, 1.0, 4)
        assert np.array_equal(es.state.parents[2], x0)
        best = []
        for _ in range(10):
            X = es.ask()
            es.tell(X, fitness(X))
            best.append(es.best()[1])
        has_x0 = bool((es.state.parents == x0).all(axis=1).any())
        assert has_x0 is kept
        if kept:
            assert best == [0.0] * 10
        else:
            assert max(best) < 0.0


def test_plus_best_fitness_never_decreases_on_fixed_function():
    """With plus selection and a deterministic fitness, the parents' best never decreases."""
    es = EvolutionStrategy(dataclasses.replace(PAPER, mu=5, lam=15), 8, 10.0, 1.0, seed=5)
    prev = -np.inf
    for _ in range(20):
        X = es.ask()
        m = es.tell(X, sphere3(X))
        assert m["parent_best"] >= prev
        prev = m["parent_best"]


def test_reevaluated_parents_carry_no_stale_fitness():
    """With reevaluate_parents, a parent whose fitness was lucky once gets its new fitness
    on the next tell: no stored fitness outlives its evaluation. Without re-evaluation the
    lucky value would survive (the DEAP pitfall), which is what the switch is for."""
    base = dataclasses.replace(PAPER, mu=4, lam=8)
    for reevaluate in (True, False):
        es = EvolutionStrategy(dataclasses.replace(base, reevaluate_parents=reevaluate),
                               3, 10.0, 1.0, seed=6)
        X = es.ask()
        f = sphere3(X)
        lucky = int(np.argmin(f))
        f[lucky] = 1e6  # a lucky evaluation of the worst genome
        es.tell(X, f)
        assert es.best()[1] == 1e6
        lucky_genome = X[lucky]
        X = es.ask()
        f = sphere3(X)  # true, unlucky fitness again
        es.tell(X, f)
        if reevaluate:
            assert (X[:4] == lucky_genome).all(axis=1).any()  # the lucky parent was re-asked
            assert 1e6 not in es.state.parent_fitness
            assert es.best()[1] == f.max()
            # the formerly lucky parent was told its true fitness
            row = int(np.flatnonzero((X[:4] == lucky_genome).all(axis=1))[0])
            assert f[row] == sphere3(lucky_genome[None])[0]
        else:
            assert es.best()[1] == 1e6  # stale fitness survives


def test_same_seed_same_populations():
    """Two strategies with the same seed and fitness give bit-identical populations over
    several generations; another seed differs."""
    def run(seed):
        es = EvolutionStrategy(PAPER, 12, 10.0, 1.0, seed)
        out = []
        for _ in range(5):
            X = es.ask()
            es.tell(X, sphere3(X))
            out.append(X)
        return np.stack(out), es.state

    a, sa = run(7)
    b, sb = run(7)
    c, _ = run(8)
    assert np.array_equal(a, b) and sa == sb
    assert not np.array_equal(a, c)


@pytest.mark.parametrize("name", ["paper", "nolfi1997"])
def test_resume_from_saved_state_is_bit_identical(tmp_path, name):
    """Saving the state with np.savez, loading it and resuming gives the same next
    generations, bit for bit, as an uninterrupted run."""
    cfg = dataclasses.replace(preset(name).evolution, mu=6, lam=18)

    def steps(es, n):
        out = []
        for _ in range(n):
            X = es.ask()
            es.tell(X, sphere3(X))
            out.append(X)
        return out

    straight = EvolutionStrategy(cfg, 9, 10.0, 1.0, seed=11)
    first = steps(straight, 3)
    rest = steps(straight, 3)

    es = EvolutionStrategy(cfg, 9, 10.0, 1.0, seed=11)
    assert all(np.array_equal(x, y) for x, y in zip(steps(es, 3), first, strict=True))
    np.savez(tmp_path / "checkpoint.npz", **es.state.as_arrays())
    with np.load(tmp_path / "checkpoint.npz", allow_pickle=False) as data:
        state = ESState.from_arrays(data)
    assert state == es.state and state.generation == 3
    resumed = EvolutionStrategy.from_state(cfg, state, 10.0)
    again = steps(resumed, 3)
    assert all(np.array_equal(x, y) for x, y in zip(again, rest, strict=True))
    assert resumed.state == straight.state


def test_state_is_read_only_plain_data():
    """The state's arrays cannot be modified in place; ask() returns a fresh copy."""
    es = EvolutionStrategy(PAPER, 4, 10.0, 1.0, seed=0)
    with pytest.raises(ValueError):
        es.state.parents[0, 0] = 1.0
    X = es.ask()
    X[:] = 0.0
    assert not np.array_equal(es.ask(), X)


def test_strategy_satisfies_optimizer_protocol():
    """EvolutionStrategy implements the Optimizer ask/tell seam."""
    assert isinstance(EvolutionStrategy(PAPER, 3, 10.0, 1.0, seed=0), Optimizer)


def test_from_config():
    """from_config takes bound, init range and seed from a whole Config."""
    cfg = preset("quick")
    es = EvolutionStrategy.from_config(cfg, 20)
    ref = EvolutionStrategy(cfg.evolution, 20, 10.0, 1.0, cfg.run.seed)
    assert es.state == ref.state and es.ask().shape == (16, 20)


@pytest.mark.parametrize("name", ["paper", "nolfi1997"])
def test_evolution_works_on_sphere(name):
    """Maximising -||x - 3||^2 in 10 dimensions improves a lot in 50 generations: from about
    -90 at initialisation (x in [-1, 1]) to better than -1."""
    es = EvolutionStrategy(preset(name).evolution, 10, 10.0, 1.0, seed=1)
    X = es.ask()
    first = es.tell(X, sphere3(X))
    for _ in range(49):
        X = es.ask()
        es.tell(X, sphere3(X))
    assert first["best"] < -40.0
    assert es.best()[1] > -1.0
    assert np.abs(es.best()[0] - 3.0).max() < 0.6
