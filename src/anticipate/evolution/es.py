"""Ask/tell evolution strategy with the operators of the paper, §2.1.

The paper (§2.1) evolves real-coded genomes limited to [-10, 10] with "an ES-like Evolutionary
Algorithm in which 20 parents generate 100 offspring", modified from Nolfi & Parisi (1997):
a (20+100)-ES instead of (20,100), Gaussian mutation of fixed standard deviation 0.5 instead of
uniform mutation of amplitude 1, mutation rate 10 % per gene, and uniform crossover at rate 40 %.
Both variants are :class:`~anticipate.config.EvolutionConfig` presets (``paper``,
``nolfi1997``). Fitness is higher-is-better.

One generation, as :class:`EvolutionStrategy` runs it::

    parents P (mu x G), fitness F_P         # generation 0: P uniform in [-init_range, init_range]
    rng    <- Generator(SeedSequence(seed, spawn_key=(ES_STREAM, VARIATION, generation)))
    O      <- make_offspring(rng, P, lam)   # lam x G:
              for each offspring: p1 ~ U(P); with prob. crossover_rate (mu >= 2):
                  p2 ~ U(P minus p1), child = uniform_crossover(p1, p2) else child = p1
              each gene with prob. mutation_rate: + N(0, sigma^2)  or  + U(-a, a)
              clip to [-bound, bound]
    ask()  -> X = [P; O]   plus, parents re-evaluated (or not yet evaluated: generation 0)
              X = O        plus without re-evaluation (F_P kept), or comma
    tell(X, F):
       plus : pool = [P; O], fitness [F_X[:mu]; F_X[mu:]] (or [F_P; F_X])
       comma: pool = O,      fitness F_X
       P, F_P <- the mu best of the pool (stable: ties keep pool order, parents first)
       generation += 1

Re-evaluating the parents every generation (``reevaluate_parents=True``, the default) means
a parent that scored a lucky fitness once under the noisy evaluation (random starts) must earn
it again: no stale fitness survives, the pitfall of DEAP's ``eaMuPlusLambda``.

Randomness: the strategy holds no RNG object. Each generation's variation draws come from a
fresh ``numpy.random.Generator`` derived from ``SeedSequence(seed, spawn_key=(ES_STREAM,
VARIATION, generation))`` and the initial population from ``spawn_key=(ES_STREAM, INIT)``.
The state is therefore plain data (parents, their fitness, generation, seed); resuming from a
stored :class:`ESState` gives bit-identical generations, ``ask()`` is idempotent until
``tell``, and the ES streams cannot collide with evaluation streams keyed by
(seed, generation, individual, ...) because of the ``ES_STREAM`` tag.

Three lines a user reads, as in pycma::

    >>> import numpy as np
    >>> from anticipate.config import EvolutionConfig
    >>> es = EvolutionStrategy(EvolutionConfig(mu=4, lam=12), n_genes=3, bound=10.0,
    ...                        init_range=1.0, seed=1)
    >>> for _ in range(30):
    ...     X = es.ask()
    ...     metrics = es.tell(X, -np.sum((X - 3.0) ** 2, axis=1))
    >>> genome, fitness = es.best()
    >>> bool(fitness > -0.5), es.state.generation
    (True, 30)
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, Protocol, runtime_checkable

import numpy as np

from anticipate.config import EvolutionConfig
from anticipate.sim.streams import ES_INIT, ES_STREAM, ES_VARIATION

__all__ = [
    "ES_STREAM",
    "init_population",
    "uniform_crossover",
    "gaussian_mutation",
    "uniform_mutation",
    "clip_to_bounds",
    "mutate",
    "make_offspring",
    "select",
    "es_rng",
    "ESState",
    "Optimizer",
    "EvolutionStrategy",
]



# ---------------------------------------------------------------------------------------------
# operators: small pure functions, explicit Generator


def init_population(
    rng: np.random.Generator, n: int, n_genes: int, init_range: float
) -> np.ndarray:
    """``n`` genomes of ``n_genes`` genes, uniform in [-init_range, init_range]; (n, G) float64."""
    return rng.uniform(-init_range, init_range, size=(n, n_genes)).astype(np.float64, copy=False)


def uniform_crossover(rng: np.random.Generator, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Each gene from ``a`` or ``b`` with probability 1/2 (shapes broadcast row-wise)."""
    a = np.asarray(a, dtype=np.float64)
    b = np.asarray(b, dtype=np.float64)
    take_a = rng.random(np.broadcast_shapes(a.shape, b.shape)) < 0.5
    return np.where(take_a, a, b)


def gaussian_mutation(
    rng: np.random.Generator, x: np.ndarray, rate: float, sigma: float
) -> np.ndarray:
    """Each gene with probability ``rate`` gets + N(0, sigma^2); a new array."""
    x = np.asarray(x, dtype=np.float64)
    hit = rng.random(x.shape) < rate
    return np.where(hit, x + rng.normal(0.0, sigma, size=x.shape), x)


def uniform_mutation(
    rng: np.random.Generator, x: np.ndarray, rate: float, amplitude: float
) -> np.ndarray:
    """Each gene with probability ``rate`` gets + U(-amplitude, amplitude); a new array."""
    x = np.asarray(x, dtype=np.float64)
    hit = rng.random(x.shape) < rate
    return np.where(hit, x + rng.uniform(-amplitude, amplitude, size=x.shape), x)


def clip_to_bounds(x: np.ndarray, bound: float) -> np.ndarray:
    """Genes limited to [-bound, bound] (paper §2.1: [-10, 10])."""
    return np.clip(np.asarray(x, dtype=np.float64), -bound, bound)


def mutate(rng: np.random.Generator, x: np.ndarray, cfg: EvolutionConfig) -> np.ndarray:
    """The mutation operator named by ``cfg.mutation``."""
    if cfg.mutation == "gaussian":
        return gaussian_mutation(rng, x, cfg.mutation_rate, cfg.mutation_sigma)
    if cfg.mutation == "uniform":
        return uniform_mutation(rng, x, cfg.mutation_rate, cfg.mutation_amplitude)
    raise ValueError(f"unknown mutation {cfg.mutation!r}")


def make_offspring(
    rng: np.random.Generator,
    parents: np.ndarray,
    lam: int,
    cfg: EvolutionConfig,
    bound: float,
) -> np.ndarray:
    """``lam`` offspring of ``parents`` (mu, G) -> (lam, G) float64.

    Per offspring: a first parent drawn uniformly; with probability ``cfg.crossover_rate``
    (and mu >= 2) uniform crossover with a second parent drawn uniformly among the *other*
    mu - 1; then mutation; then clipping to [-bound, bound]. The draws are vectorised, in this
    fixed order: first parents, crossover coins, second parents, crossover masks, mutation.
    """
    parents = np.asarray(parents, dtype=np.float64)
    mu = parents.shape[0]
    first = rng.integers(0, mu, size=lam)
    children = parents[first]
    if mu >= 2 and cfg.crossover_rate > 0.0:
        cross = rng.random(lam) < cfg.crossover_rate
        second = rng.integers(0, mu - 1, size=lam)
        second += second >= first  # uniform over the mu - 1 parents other than `first`
        mixed = uniform_crossover(rng, children, parents[second])
        children = np.where(cross[:, None], mixed, children)
    return clip_to_bounds(mutate(rng, children, cfg), bound)


def select(genomes: np.ndarray, fitness: np.ndarray, mu: int) -> np.ndarray:
    """Indices of the ``mu`` fittest rows (higher is better), best first.

    Stable: among equal fitness the earlier row wins, so in a plus pool [parents; offspring]
    a parent is kept over an offspring of the same fitness. NaN fitness is rejected.
    """
    fitness = np.asarray(fitness, dtype=np.float64)
    if fitness.ndim != 1 or fitness.shape[0] != np.shape(genomes)[0]:
        raise ValueError(
            f"fitness shape {fitness.shape} does not match genomes {np.shape(genomes)}"
        )
    if np.isnan(fitness).any():
        raise ValueError("fitness contains NaN")
    if not 1 <= mu <= fitness.shape[0]:
        raise ValueError(f"cannot select mu={mu} of {fitness.shape[0]}")
    return np.argsort(-fitness, kind="stable")[:mu]


def told_fitness(asked: np.ndarray, X: np.ndarray, fitness: Any) -> np.ndarray:
    """``fitness`` as float64, checked against the genomes ``asked`` this generation: ``X``
    must be them, with one value each and none NaN (the tell of CMA-ES and OpenAI-ES, which
    sample a whole population every generation)."""
    fitness = np.asarray(fitness, dtype=np.float64).reshape(-1)
    if np.shape(X) != asked.shape or not np.array_equal(X, asked):
        raise ValueError(f"tell expects the {asked.shape} genomes of this generation's ask")
    if fitness.shape != (len(asked),):
        raise ValueError(f"tell expects {len(asked)} fitness values, got {fitness.shape}")
    if np.isnan(fitness).any():
        raise ValueError("fitness contains NaN")
    return fitness


def told_metrics(generation: int, fitness: np.ndarray) -> dict[str, float]:
    """The metrics a population-sampling optimizer's tell returns for generation
    ``generation`` (its best is also its ``parent_best``: no parents survive)."""
    return {
        "generation": generation,
        "evaluations": int(fitness.shape[0]),
        "best": float(np.max(fitness)),
        "mean": float(np.mean(fitness)),
        "median": float(np.median(fitness)),
        "std": float(np.std(fitness)),
        "parent_best": float(np.max(fitness)),
    }


def es_rng(seed: int, *coords: int) -> np.random.Generator:
    """The ES's Generator at ``coords`` (e.g. ``(1, generation)``) of run ``seed``."""
    return np.random.Generator(
        np.random.PCG64(np.random.SeedSequence(seed, spawn_key=(ES_STREAM, *coords)))
    )


# ---------------------------------------------------------------------------------------------
# state and strategy


def _frozen(a: Any) -> np.ndarray:
    a = np.array(a, dtype=np.float64, copy=True)
    a.flags.writeable = False
    return a


@dataclass(frozen=True, eq=False)
class ESState:
    """Everything that changes between generations; plain data (read-only float64 arrays).

    ``parent_fitness`` is NaN before the first ``tell``. There is no RNG state: each
    generation's Generator is derived from (``seed``, ``generation``), see the module docstring.
    """

    parents: np.ndarray  # (mu, G) genomes
    parent_fitness: np.ndarray  # (mu,) their last fitness, NaN before the first tell
    generation: int  # generations told so far
    seed: int  # run seed the streams derive from

    def __post_init__(self) -> None:
        object.__setattr__(self, "parents", _frozen(self.parents))
        object.__setattr__(self, "parent_fitness", _frozen(self.parent_fitness))
        object.__setattr__(self, "generation", int(self.generation))
        object.__setattr__(self, "seed", int(self.seed))
        if self.parents.ndim != 2 or self.parent_fitness.shape != (self.parents.shape[0],):
            raise ValueError(
                f"parents {self.parents.shape} and parent_fitness {self.parent_fitness.shape} "
                "must be (mu, G) and (mu,)"
            )
        if self.generation < 0 or self.seed < 0:
            raise ValueError("generation and seed must be >= 0")

    def as_arrays(self) -> dict[str, np.ndarray]:
        """Plain arrays for ``np.savez`` (no pickling needed to load them back)."""
        return {
            "parents": np.array(self.parents),
            "parent_fitness": np.array(self.parent_fitness),
            "generation": np.array(self.generation, dtype=np.int64),
            "seed": np.array(self.seed, dtype=np.uint64),
        }

    @classmethod
    def from_arrays(cls, arrays: Mapping[str, Any]) -> ESState:
        """Inverse of :meth:`as_arrays` (accepts an ``np.load`` result)."""
        return cls(
            parents=arrays["parents"],
            parent_fitness=arrays["parent_fitness"],
            generation=int(arrays["generation"]),
            seed=int(arrays["seed"]),
        )

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, ESState):
            return NotImplemented
        return (
            self.generation == other.generation
            and self.seed == other.seed
            and np.array_equal(self.parents, other.parents)
            and np.array_equal(self.parent_fitness, other.parent_fitness, equal_nan=True)
        )


@runtime_checkable
class Optimizer(Protocol):
    """The ask/tell seam: any optimizer (e.g. CMA-ES) with these members plugs in.

    ``ask()`` returns genomes (n, G) to evaluate; ``tell(X, fitness)`` (higher is better)
    updates the optimizer and returns a metrics dict; ``state`` is a plain-data snapshot from
    which the optimizer can be rebuilt (``state.as_arrays()``: plain arrays for checkpoint.npz,
    one of them ``generation``); ``best()`` is (genome, fitness); ``generation`` counts the
    tells; ``final_population()`` is what the final re-evaluation scores.
    """

    def ask(self) -> np.ndarray: ...

    def tell(self, X: np.ndarray, fitness: np.ndarray) -> dict[str, float]: ...

    @property
    def state(self) -> Any: ...

    def best(self) -> tuple[np.ndarray, float]: ...

    @property
    def generation(self) -> int: ...

    def final_population(self) -> np.ndarray: ...


class EvolutionStrategy:
    """(mu + lam) / (mu, lam) ES with the paper's operators (§2.1), ask/tell style.

    ``es = EvolutionStrategy(cfg.evolution, n_genes, bound, init_range, seed)``, then
    ``X = es.ask()`` and ``es.tell(X, fitness)`` once per generation.

    What ``ask`` returns:

    - plus selection, ``reevaluate_parents=True``: mu + lam rows, the current parents first
      (re-evaluated every generation), then the lam offspring;
    - plus selection, ``reevaluate_parents=False``: the lam offspring only, compared in
      ``tell`` with the parents' stored fitness; at generation 0 the parents have no fitness
      yet, so they are returned first as well;
    - comma selection: the lam offspring; the mu best become the parents.

    Generation 0's parents are a random population of mu genomes, uniform in
    [-init_range, init_range] (not a population of lam evaluated and truncated), so generation
    0 evaluates mu + lam genomes under plus selection, like every later generation.
    """

    def __init__(
        self,
        cfg: EvolutionConfig,
        n_genes: int,
        bound: float,
        init_range: float,
        seed: int,
    ) -> None:
        if n_genes < 1:
            raise ValueError(f"n_genes must be >= 1, got {n_genes}")
        parents = init_population(es_rng(seed, ES_INIT), cfg.mu, n_genes, init_range)
        self._setup(cfg, bound, ESState(parents, np.full(cfg.mu, np.nan), 0, seed))

    @classmethod
    def from_config(cls, cfg: Any, n_genes: int) -> EvolutionStrategy:
        """From a whole :class:`~anticipate.config.Config` (bound, init range, seed)."""
        return cls(
            cfg.evolution, n_genes, cfg.controller.genome_bound, cfg.controller.init_range,
            cfg.run.seed,
        )

    @classmethod
    def from_state(cls, cfg: EvolutionConfig, state: ESState, bound: float) -> EvolutionStrategy:
        """Resume from a stored state; the next generations are bit-identical."""
        if state.parents.shape[0] != cfg.mu:
            raise ValueError(f"state has {state.parents.shape[0]} parents, cfg.mu = {cfg.mu}")
        es = cls.__new__(cls)
        es._setup(cfg, bound, state)
        return es

    def _setup(self, cfg: EvolutionConfig, bound: float, state: ESState) -> None:
        if not bound > 0:
            raise ValueError(f"bound must be > 0, got {bound}")
        self.cfg = cfg
        self.bound = float(bound)
        self._state = state
        self._asked: np.ndarray | None = None

    # -- protocol ---------------------------------------------------------------------------

    @property
    def state(self) -> ESState:
        """The current :class:`ESState` (immutable; store it to checkpoint)."""
        return self._state

    @property
    def generation(self) -> int:
        return self._state.generation

    @property
    def n_genes(self) -> int:
        return self._state.parents.shape[1]

    def _parents_in_ask(self) -> bool:
        if self.cfg.selection != "plus":
            return False
        return self.cfg.reevaluate_parents or bool(np.isnan(self._state.parent_fitness).any())

    def offspring(self) -> np.ndarray:
        """This generation's lam offspring (deterministic given the state)."""
        rng = es_rng(self._state.seed, ES_VARIATION, self._state.generation)
        return make_offspring(rng, self._state.parents, self.cfg.lam, self.cfg, self.bound)

    def ask(self) -> np.ndarray:
        """Genomes to evaluate this generation, (n, G) float64 (see the class docstring)."""
        if self._asked is None:
            X = self.offspring()
            if self._parents_in_ask():
                X = np.concatenate([self._state.parents, X], axis=0)
            X.flags.writeable = False
            self._asked = X
        return self._asked.copy()

    def tell(self, X: np.ndarray, fitness: np.ndarray) -> dict[str, float]:
        """Select the next parents from ``X`` with ``fitness`` (higher is better).

        Returns metrics of the told fitness values: ``best``, ``mean``, ``median``, ``std``,
        ``evaluations`` (rows told), ``generation`` (the one just completed) and
        ``parent_best`` (best fitness among the new parents).
        """
        X = np.asarray(X, dtype=np.float64)
        fitness = np.asarray(fitness, dtype=np.float64).reshape(-1)
        expected = self.cfg.lam + (self.cfg.mu if self._parents_in_ask() else 0)
        if X.ndim != 2 or X.shape != (expected, self.n_genes):
            raise ValueError(f"tell expects X of shape {(expected, self.n_genes)}, got {X.shape}")
        if fitness.shape != (expected,):
            raise ValueError(f"tell expects {expected} fitness values, got {fitness.shape[0]}")
        if np.isnan(fitness).any():
            raise ValueError("fitness contains NaN")

        if self.cfg.selection == "comma":
            pool, pool_fitness = X, fitness
        elif self._parents_in_ask():
            pool, pool_fitness = X, fitness
        else:
            pool = np.concatenate([self._state.parents, X], axis=0)
            pool_fitness = np.concatenate([self._state.parent_fitness, fitness])
        keep = select(pool, pool_fitness, self.cfg.mu)
        self._state = ESState(
            parents=pool[keep],
            parent_fitness=pool_fitness[keep],
            generation=self._state.generation + 1,
            seed=self._state.seed,
        )
        self._asked = None
        return {
            "generation": self._state.generation - 1,
            "evaluations": int(fitness.shape[0]),
            "best": float(np.max(fitness)),
            "mean": float(np.mean(fitness)),
            "median": float(np.median(fitness)),
            "std": float(np.std(fitness)),
            "parent_best": float(pool_fitness[keep[0]]),
        }

    def final_population(self) -> np.ndarray:
        """The current parents (best first after a tell): what the final re-evaluation
        scores."""
        return np.array(self._state.parents)

    def best(self) -> tuple[np.ndarray, float]:
        """(genome, fitness) of the best current parent; before any tell, (parents[0], NaN)."""
        f = self._state.parent_fitness
        i = 0 if np.isnan(f).all() else int(np.nanargmax(f))
        return self._state.parents[i].copy(), float(f[i])
