"""Racing over seeds (:mod:`anticipate.calibration.racing`), on a toy objective with known
noise and no kernel: the schedule, the budget, the reuse of the runs below, and that the
top-rung choice finds the true best more often than a single-rung search at the same budget.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from anticipate.calibration.racing import Racing, Step, best_of, next_step, race


def toy(pool: int, sigma: float, seed: int):
    """A pool of ``pool`` candidate readings with true distances spread over [0, 1], and a
    trial's observed distance at ``n`` runs: the true one plus the mean of its first ``n``
    per-run errors (N(0, sigma) each, the same errors at every rung: a rung extends the
    seeds of the one below).  Trial k proposes candidate ``order[k]``."""
    rng = np.random.default_rng(seed)
    truth = rng.random(pool)
    order = rng.permutation(pool)
    errors = rng.normal(0.0, sigma, size=(pool, 1000))

    def observed(k: int, n: int) -> float:
        c = order[k]
        return float(truth[c] + errors[c, :n].mean())

    return truth, order, observed


def search(racing: Racing, observed) -> tuple[int, int]:
    """The trial a search picks and the runs it spent."""
    steps = list(race(racing, lambda s: observed(s.k, racing.rungs[s.rung])))
    distances = steps[-1][2]
    spent = sum(racing.cost(s.rung) for s, _, _ in steps)
    return best_of(racing, distances), spent


def test_the_schedule_promotes_the_best_third_and_keeps_to_the_budget():
    racing = Racing(rungs=(5, 15, 45), promote=3, budget=300, trials=30)
    _, _, observed = toy(30, 1.0, 0)
    steps = list(race(racing, lambda s: observed(s.k, racing.rungs[s.rung])))
    spent = sum(racing.cost(s.rung) for s, _, _ in steps)
    assert spent <= 300
    distances = steps[-1][2]
    # every promotion was of a trial in the best third of its rung when it happened
    seen: dict[int, list[float]] = {}
    for s, d, _ in steps:
        if s.rung:
            r = s.rung - 1
            ranked = sorted((k for k in seen if len(seen[k]) > r), key=lambda k: (seen[k][r], k))
            assert s.k in ranked[: len(ranked) // 3]
            seen[s.k].append(d)
        else:
            seen[s.k] = [d]
    assert seen == distances
    assert any(len(d) == 3 for d in distances.values()), "no trial reached the top rung"
    top = [k for k, d in distances.items() if len(d) == 3]
    assert best_of(racing, distances) == min(top, key=lambda k: (distances[k][2], k))


def test_a_rung_costs_only_the_runs_it_adds():
    racing = Racing(rungs=(5, 15, 45), archs=2)
    assert [racing.cost(r) for r in range(3)] == [10, 20, 60]
    assert [racing.spent(r) for r in range(3)] == [10, 30, 90]


def test_the_reference_goes_to_the_top_rung_first():
    racing = Racing(rungs=(2, 4, 8), promote=3, trials=10, reference=True)
    steps = [s for s, _, _ in race(racing, lambda s: 1.0 - 0.01 * s.k)]
    assert steps[:3] == [Step(0, 0), Step(0, 1), Step(0, 2)]
    # the reference is not favoured later: trial 9 has the least distance
    distances = {k: [1.0 - 0.01 * k] for k in range(10)}
    assert next_step(racing, {0: [1.0, 1.0, 1.0], **{k: v for k, v in distances.items() if k}},
                     100, 10) == Step(9, 1)


def test_a_single_rung_is_todays_search():
    racing = Racing(rungs=(5,), trials=4)
    steps = [s for s, _, _ in race(racing, lambda s: float(s.k))]
    assert steps == [Step(k, 0) for k in range(4)]


def test_an_infinite_distance_is_never_promoted():
    racing = Racing(rungs=(1, 2), promote=2, trials=4)
    steps = [s for s, _, _ in race(racing, lambda s: math.inf if s.k == 0 else float(s.k))]
    assert Step(0, 1) not in steps and Step(1, 1) in steps


def test_bad_rungs_are_refused():
    with pytest.raises(ValueError, match="increasing"):
        Racing(rungs=(5, 5))
    with pytest.raises(ValueError):
        Racing(rungs=(5, 15), promote=1)


REPLICATES = 400
POOL, BUDGET = 60, 300


def _rates(sigma: float) -> dict[str, tuple[float, float]]:
    """Per search, how often it picks the pool's true best and its mean regret (the chosen
    reading's true distance above the best's), over seeded replicates: a budget of 300 runs
    and a pool of 60 readings, more than the budget can judge at 10 runs each (a search's
    space is continuous).  Today's search (5 runs a trial, one rung), the same at 10 runs,
    and racing 5 -> 15 -> 45 with the best third promoted."""
    searches = {
        "single 5": Racing(rungs=(5,), trials=POOL, budget=BUDGET),
        "single 10": Racing(rungs=(10,), trials=POOL, budget=BUDGET),
        "racing 5-15-45": Racing(rungs=(5, 15, 45), promote=3, trials=POOL, budget=BUDGET),
    }
    hits = dict.fromkeys(searches, 0)
    regret = dict.fromkeys(searches, 0.0)
    for rep in range(REPLICATES):
        truth, order, observed = toy(POOL, sigma, rep)
        for name, racing in searches.items():
            k, spent = search(racing, observed)
            assert spent <= BUDGET
            hits[name] += int(order[k] == int(np.argmin(truth)))
            regret[name] += float(truth[order[k]] - truth.min())
    return {name: (hits[name] / REPLICATES, regret[name] / REPLICATES) for name in searches}


def test_the_top_rung_choice_finds_the_true_best_more_often():
    """The toy's per-run noise (sigma 0.5) makes a 5-run estimate's error (0.22) larger than
    the gaps between good readings (~0.017 in a pool of 60): the winner's curse of the
    single-rung search.  Racing picks the true best more often than either single-rung
    search, and its pick is truly better on average."""
    rates = _rates(0.5)
    hit = {name: h for name, (h, _) in rates.items()}
    regret = {name: r for name, (_, r) in rates.items()}
    assert hit["racing 5-15-45"] > hit["single 5"] + 0.04, rates
    assert hit["racing 5-15-45"] > hit["single 10"], rates
    assert regret["racing 5-15-45"] < 0.8 * min(regret["single 5"], regret["single 10"]), rates


if __name__ == "__main__":  # the rates quoted in the docs: python tests/test_racing.py
    for sigma in (0.25, 0.5, 1.0):
        print(f"sigma {sigma}:", {k: f"hit {h:.3f}, regret {r:.4f}"
                                  for k, (h, r) in _rates(sigma).items()})
