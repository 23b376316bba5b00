"""Racing over seeds: a trial starts at a few runs, and the promising ones get more.

A trial's statistics at 5 runs are coarse (a crash-free fraction moves in steps of 0.2), so
the best of many trials at one rung is mostly the luckiest: the winner's curse.  Racing
spends the runs where they tell: every trial is first judged at ``rungs[0]`` runs per
architecture, and a trial in the best ``1 / promote`` of the trials judged at rung ``r`` is
judged again at rung ``r + 1``, on the seeds of rung ``r`` extended (seeds ``1 ..
rungs[r + 1]``: the runs below are reused, not redrawn).  The best is chosen among the
trials that reached the top rung.

The schedule is successive halving made asynchronous (ASHA: Li et al., "A system for
massively parallel hyperparameter tuning", MLSys 2020) and sequential, so that it is a
function of the trials' distances alone: at each step the highest rung with a trial to
promote promotes it (the best first), and when none has, a new trial starts, while the
budget (in runs, all architectures) allows.  A search resumed after a SIGKILL replays the
same steps and finds their results on disk.

This module knows nothing of kernels or Optuna: :func:`race` takes the evaluation as a
function, which lets a toy objective with known noise test it (tests/test_racing.py).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterator
from dataclasses import dataclass

__all__ = ["Racing", "Step", "best_of", "next_step", "race"]


@dataclass(frozen=True)
class Racing:
    """The racing of a calibration file (``rungs``, ``promote``, ``budget``, ``trials``)."""

    rungs: tuple[int, ...]          # runs per architecture at each rung, increasing
    promote: int = 3                # the best 1 / promote of a rung's trials go on
    budget: int | None = None       # the most runs of all trials together (None: no limit)
    trials: int = 60                # the most trials started
    archs: int = 1                  # architectures per trial: a run of each per seed
    reference: bool = False         # trial 0 (the defaults) goes to the top rung, always

    def __post_init__(self) -> None:
        if not self.rungs or any(b <= a for a, b in zip(self.rungs, self.rungs[1:], strict=False)):
            raise ValueError(f"rungs must be increasing, got {self.rungs}")
        if self.rungs[0] < 1 or self.promote < 2 or self.trials < 1 or self.archs < 1:
            raise ValueError("rungs >= 1, promote >= 2, trials >= 1 and archs >= 1")

    @property
    def top(self) -> int:
        return len(self.rungs) - 1

    def cost(self, rung: int) -> int:
        """The runs a trial spends to reach ``rung`` from the rung below."""
        below = self.rungs[rung - 1] if rung else 0
        return (self.rungs[rung] - below) * self.archs

    def spent(self, rung: int) -> int:
        """The runs of a trial that reached ``rung``."""
        return self.rungs[rung] * self.archs


@dataclass(frozen=True)
class Step:
    """One unit of work: trial ``k`` judged at ``rung``."""

    k: int
    rung: int


def _fits(racing: Racing, spent: int, rung: int) -> bool:
    return racing.budget is None or spent + racing.cost(rung) <= racing.budget


def next_step(racing: Racing, distances: dict[int, list[float]], spent: int,
              started: int) -> Step | None:
    """The step after these: ``distances[k]`` are trial k's distances at the rungs it
    reached, ``spent`` the runs spent so far and ``started`` the trials started.  None when
    the search is over (nothing to promote, and no new trial fits the budget or ``trials``)."""
    if racing.reference and 0 in distances and len(distances[0]) <= racing.top:
        r = len(distances[0])
        if _fits(racing, spent, r):
            return Step(0, r)
    for r in reversed(range(racing.top)):
        judged = [k for k, d in distances.items() if len(d) > r and math.isfinite(d[r])]
        n_up = sum(1 for k, d in distances.items() if len(d) > r) // racing.promote
        for k in sorted(judged, key=lambda k: (distances[k][r], k))[:n_up]:
            if len(distances[k]) == r + 1 and _fits(racing, spent, r + 1):
                return Step(k, r + 1)
    if started < racing.trials and _fits(racing, spent, 0):
        return Step(started, 0)
    return None


def race(racing: Racing, evaluate: Callable[[Step], float],
         ) -> Iterator[tuple[Step, float, dict[int, list[float]]]]:
    """The steps of the search, in order: each step, its distance (``evaluate(step)``) and
    the distances so far (``{k: [distance at each rung reached]}``)."""
    distances: dict[int, list[float]] = {}
    spent = started = 0
    while (step := next_step(racing, distances, spent, started)) is not None:
        d = float(evaluate(step))
        if step.rung == 0:
            distances[step.k] = [d]
            started += 1
        else:
            distances[step.k].append(d)
        spent += racing.cost(step.rung)
        yield step, d, distances


def best_of(racing: Racing, distances: dict[int, list[float]]) -> int | None:
    """The best trial: the least distance among those at the highest rung reached with a
    finite distance (the top rung once a trial is there), the first of equals.  The
    reference is one of them: the defaults may be the best reading there is."""
    if not distances:
        return None
    for rung in reversed(range(max(len(d) for d in distances.values()))):
        at = {k: d[rung] for k, d in distances.items()
              if len(d) > rung and math.isfinite(d[rung])}
        if at:
            return min(at, key=lambda k: (at[k], k))
    return min(distances)
