"""How plausible a paper's own observations are under a reading, one number per reading.

A reading (the settings of a study cell) gives each statistic a distribution: our runs, and
the uncertainty of a finite number of them.  The paper observed one value of each, from its
own few runs: 8 of 11 AAA champions crash-free, 8 of 8 still crash-free at 50,000 epochs,
about 400 crashes as the mean of 11 auto-teaching champions, an on-line plateau of about
2500.  The plausibility of the reading is the probability of those observations under it
(their product: the observations come from different runs), and two readings compare by
the ratio of their plausibilities, a Bayes factor (the likelihood ratio of two fixed
readings; no prior over readings is assumed).

An observation is declared in a calibration file's ``[observed]`` table (and by the report),
``ARCH.QUANTITY`` with one of two forms::

    "aaa.crash_free" = {k = 8, n = 11}                     # k of n runs
    "autoteaching.crashes" = {mean_of = 11, low = 350, high = 450}  # a mean of n runs

For ``k of n`` the probability is the beta-binomial predictive of exactly ``k`` of ``n``
after our ``x`` of ``m`` (uniform prior: :func:`~anticipate.stats.beta_binomial_pmf`).  For
a mean, it is the probability that the mean of ``mean_of`` runs falls in ``[low, high]``
under our runs and their uncertainty (the Bayesian bootstrap:
:func:`~anticipate.stats.predictive_mean_in`); ``[low, high]`` is what a rounded number
means (the paper's "400" read as 350-450: written to its last non-zero digit).

The quantities (per run, from results.csv):

    crash_free            a crash-free champion (1000 epochs): k of n
    extended_crash_free   a crash-free champion still crash-free over its extended life,
                          among those that lived it: k of n
    crashes               crashes in the long life: a mean
    online_best           the on-line best fitness of the last generation: a mean
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from anticipate import stats
from anticipate.config import ConfigError
from anticipate.studies.tables import StudyTables, bootstrap_seed

__all__ = ["FRACTIONS", "MEANS", "Observed", "log10_plausibility", "parse_observed",
           "probability", "run_values"]

FRACTIONS = ("crash_free", "extended_crash_free")
MEANS = ("crashes", "online_best")
N_DRAWS = 20_000


@dataclass(frozen=True)
class Observed:
    """One observation of the paper: ``k`` of ``n``, or a mean of ``n`` in [low, high]."""

    arch: str
    quantity: str
    n: int
    k: int | None = None
    low: float | None = None
    high: float | None = None

    @property
    def name(self) -> str:
        return f"{self.arch}.{self.quantity}"

    def describe(self) -> str:
        if self.k is not None:
            return f"{self.k} of {self.n}"
        return f"a mean of {self.n} in [{self.low:g}, {self.high:g}]"


def _whole(v: Any) -> bool:
    return isinstance(v, int) and not isinstance(v, bool)


def parse_observed(table: Mapping[str, Any], archs: Sequence[str], where: str,
                   ) -> tuple[Observed, ...]:
    """The ``[observed]`` table of a file, checked; each mistake one ConfigError line."""
    out = []
    for name, spec in table.items():
        arch, _, quantity = name.partition(".")
        if arch not in archs or quantity not in FRACTIONS + MEANS:
            raise ConfigError(f"unknown observation {name!r}", "allowed: ARCH.QUANTITY with "
                              f"ARCH one of {', '.join(archs)} and QUANTITY one of "
                              f"{', '.join(FRACTIONS + MEANS)}", key=name, source=where)
        if not isinstance(spec, Mapping):
            raise ConfigError(f"invalid value for {name!r}: {spec!r}", "allowed: {k, n} or "
                              "{mean_of, low, high}", key=name, source=where)
        if quantity in FRACTIONS:
            k, n = spec.get("k"), spec.get("n")
            if set(spec) != {"k", "n"} or not (_whole(k) and _whole(n) and 0 <= k <= n
                                               and n >= 1):
                raise ConfigError(f"invalid value for {name!r}: {dict(spec)!r}",
                                  "allowed: {k = K, n = N} with 0 <= K <= N, N >= 1", key=name,
                                  source=where)
            out.append(Observed(arch, quantity, n, k=k))
        else:
            n, low, high = spec.get("mean_of"), spec.get("low"), spec.get("high")
            nums = all(isinstance(v, (int, float)) and not isinstance(v, bool)
                       and math.isfinite(v) for v in (low, high))
            if set(spec) != {"mean_of", "low", "high"} or not (_whole(n) and n >= 1 and nums
                                                               and low <= high):
                raise ConfigError(f"invalid value for {name!r}: {dict(spec)!r}",
                                  "allowed: {mean_of = N, low = L, high = H} with N >= 1, "
                                  "L <= H", key=name, source=where)
            out.append(Observed(arch, quantity, n, low=float(low), high=float(high)))
    return tuple(out)


def run_values(study: StudyTables, cell: str, arch: str, quantity: str) -> list[float]:
    """The per-run values of ``quantity`` in (cell, arch), in seed order (a fraction's as 0
    or 1; runs without a value left out)."""
    group = study.group(cell, arch)
    if quantity == "crash_free":
        return [float(j.crash_free) for j in group]
    if quantity == "extended_crash_free":
        return [float(j.extended_crashes == 0) for j in group
                if j.crash_free and j.extended_epochs and j.extended_crashes is not None]
    if quantity == "crashes":
        return [float(j.crashes) for j in group]
    if quantity == "online_best":
        return [float(j.online_best) for j in group if j.online_best is not None]
    raise ValueError(f"unknown quantity {quantity!r}")


def probability(obs: Observed, values: Sequence[float], seed: int = 0) -> float:
    """The probability of ``obs`` under the runs ``values``.  A fraction with no run to go
    on (no extended life: no crash-free champion) is the prior's predictive, 1 / (n + 1); a
    mean with none is NaN."""
    if obs.k is not None:
        x = int(round(sum(values)))
        return stats.beta_binomial_pmf(obs.k, obs.n, x, len(values))
    if not values:
        return math.nan
    return stats.predictive_mean_in(values, obs.n, obs.low, obs.high, N_DRAWS, seed)


def log10_plausibility(study: StudyTables, cell: str, observed: Sequence[Observed],
                       ) -> tuple[float, dict[str, float]]:
    """The log10 of the product of the observations' probabilities under (cell), and each
    probability by name; NaN when one of them has no run to go on."""
    each = {}
    for obs in observed:
        values = run_values(study, cell, obs.arch, obs.quantity)
        each[obs.name] = probability(obs, values, bootstrap_seed(cell, obs.name, "plausible"))
    total = sum(math.log10(p) if p > 0 else -math.inf for p in each.values())
    return (math.nan if any(math.isnan(p) for p in each.values()) else total), each
