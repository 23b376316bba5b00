"""OpenAI-ES (Salimans, Ho, Chen, Sidor & Sutskever 2017, "Evolution strategies as a scalable
alternative to reinforcement learning"), as evorobotpy2's ``openaies.py`` runs it.

One generation, with the run's own Generators::

    centre c (G,), Adam moments m, v (G,)         # generation 0: c uniform in [-r, r]
    rng  <- Generator(SeedSequence(seed, spawn_key=(ES_STREAM, OPENAI_ES, SAMPLE, g)))
    eps  <- rng.standard_normal((n/2, G)), interleaved [e1, -e1, e2, -e2, ...]  (antithetic)
            or rng.standard_normal((n, G))
    ask  -> X = clip(c + sigma eps, -bound, bound)
    tell(X, F):
       u      = centred ranks of F in [-0.5, 0.5] (or F itself)
       g      = (1/n) sum_i u_i eps_i          # the references' estimate of sigma * grad
       d      = -g + weight_decay * c          # a descent direction (L2 decay)
       Adam:  m = b1 m + (1-b1) d;  v = b2 v + (1-b2) d^2;  t = g + 1
              c = c - lr sqrt(1 - b2^t) / (1 - b1^t) m / (sqrt(v) + 1e-8)
       or     c = c - lr d
       c      = clip(c, -bound, bound)

``g`` is the estimate both reference codes compute (evorobotpy2's ``optimize`` and OpenAI's
``es_distributed``): the Monte-Carlo gradient of the Gaussian-smoothed fitness of Salimans et
al.'s eq. (1) times sigma; on a linear fitness a.x with raw fitness its expectation is
sigma * a.  Adam's constants (beta1 0.9, beta2 0.999, eps 1e-8) and the weight decay's form
are evorobotpy2's.  The antithetic pair of a sample meets the same start positions as every
individual of its generation (``evolution.common_starts``), like evorobotpy2's ``symseed``.

The state is plain arrays (centre, m, v, the last generation's samples and fitness):
:class:`OpenAIESState` goes into checkpoint.npz as it is, and resuming is bit-identical.  The
final re-evaluation scores the centre followed by the last generation's samples, best first.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from anticipate.config import EvolutionConfig
from anticipate.evolution.es import _frozen, es_rng, init_population, told_fitness, told_metrics
from anticipate.sim.streams import OPENAI_ES_STREAM, OPTIMIZER_INIT, OPTIMIZER_SAMPLE

__all__ = ["OpenAIES", "OpenAIESState", "OPENAI_ES_STREAM", "centred_ranks", "gradient"]

BETA1, BETA2, ADAM_EPS = 0.9, 0.999, 1e-8  # Adam, as evorobotpy2 (Kingma & Ba 2015)


def centred_ranks(fitness: np.ndarray) -> np.ndarray:
    """Ranks of ``fitness`` (0 = worst; ties by position) scaled to [-0.5, 0.5]."""
    f = np.asarray(fitness, dtype=np.float64).reshape(-1)
    ranks = np.empty(f.shape[0], dtype=np.float64)
    ranks[np.argsort(f, kind="stable")] = np.arange(f.shape[0])
    return ranks / (f.shape[0] - 1) - 0.5


def gradient(eps: np.ndarray, utilities: np.ndarray) -> np.ndarray:
    """The references' search gradient (1/n) sum_i u_i eps_i: (n, G), (n,) -> (G,).

    Summed row by row by numpy, not by BLAS (whose threads may split the sum: other bits on
    another core count)."""
    u = np.asarray(utilities, dtype=np.float64)
    return np.sum(u[:, None] * eps, axis=0) / eps.shape[0]


@dataclass(frozen=True, eq=False)
class OpenAIESState:
    """Everything that changes between generations, as read-only float64 arrays."""

    centre: np.ndarray  # (G,)
    m: np.ndarray  # (G,) Adam's first moment
    v: np.ndarray  # (G,) Adam's second moment
    last_population: np.ndarray  # (n, G) the last generation's samples; (0, G) before a tell
    last_fitness: np.ndarray  # (n,) their fitness
    generation: int
    seed: int

    def __post_init__(self) -> None:
        for k in ("centre", "m", "v", "last_population", "last_fitness"):
            object.__setattr__(self, k, _frozen(getattr(self, k)))
        object.__setattr__(self, "generation", int(self.generation))
        object.__setattr__(self, "seed", int(self.seed))
        G = self.centre.shape[0]
        if (self.centre.ndim != 1 or self.m.shape != (G,) or self.v.shape != (G,)
                or self.last_population.ndim != 2 or self.last_population.shape[1] != G
                or self.last_fitness.shape != (self.last_population.shape[0],)):
            raise ValueError("OpenAI-ES state arrays of inconsistent shapes")

    def as_arrays(self) -> dict[str, np.ndarray]:
        return {
            "algorithm": np.array("openai_es"),
            "centre": np.array(self.centre), "m": np.array(self.m), "v": np.array(self.v),
            "last_population": np.array(self.last_population),
            "last_fitness": np.array(self.last_fitness),
            "generation": np.array(self.generation, dtype=np.int64),
            "seed": np.array(self.seed, dtype=np.uint64),
        }

    @classmethod
    def from_arrays(cls, arrays: Mapping[str, Any]) -> OpenAIESState:
        return cls(centre=arrays["centre"], m=arrays["m"], v=arrays["v"],
                   last_population=arrays["last_population"],
                   last_fitness=arrays["last_fitness"], generation=int(arrays["generation"]),
                   seed=int(arrays["seed"]))

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, OpenAIESState):
            return NotImplemented
        return (self.generation == other.generation and self.seed == other.seed
                and all(np.array_equal(getattr(self, k), getattr(other, k))
                        for k in ("centre", "m", "v", "last_population", "last_fitness")))


class OpenAIES:
    """OpenAI-ES, ask/tell (see the module docstring).  Settings: ``evolution.openai_es_*``
    (popsize 0: the ES's lives per generation)."""

    def __init__(self, cfg: EvolutionConfig, n_genes: int, bound: float, init_range: float,
                 seed: int) -> None:
        if n_genes < 1:
            raise ValueError(f"n_genes must be >= 1, got {n_genes}")
        centre = init_population(es_rng(seed, OPENAI_ES_STREAM, OPTIMIZER_INIT), 1, n_genes,
                                 init_range)[0]
        zeros = np.zeros(n_genes)
        self._setup(cfg, bound, OpenAIESState(centre, zeros, zeros, np.zeros((0, n_genes)),
                                              np.zeros(0), 0, seed))

    @classmethod
    def from_config(cls, cfg: Any, n_genes: int) -> OpenAIES:
        return cls(cfg.evolution, n_genes, cfg.controller.genome_bound,
                   cfg.controller.init_range, cfg.run.seed)

    @classmethod
    def from_state(cls, cfg: EvolutionConfig, state: OpenAIESState, bound: float) -> OpenAIES:
        """Resume from a stored state; the next generations are bit-identical."""
        n = state.last_population.shape[0]
        if state.generation and n != cfg.popsize():
            raise ValueError(f"state holds {n} samples per generation, this run's popsize is "
                             f"{cfg.popsize()}")
        opt = cls.__new__(cls)
        opt._setup(cfg, bound, state)
        return opt

    def _setup(self, cfg: EvolutionConfig, bound: float, state: OpenAIESState) -> None:
        if not bound > 0:
            raise ValueError(f"bound must be > 0, got {bound}")
        self.cfg, self.bound, self._state = cfg, float(bound), state
        self.popsize = cfg.popsize()

    # -- protocol ---------------------------------------------------------------------------

    @property
    def state(self) -> OpenAIESState:
        return self._state

    @property
    def generation(self) -> int:
        return self._state.generation

    @property
    def n_genes(self) -> int:
        return self._state.centre.shape[0]

    def noise(self) -> np.ndarray:
        """This generation's standard-normal perturbations eps, (popsize, G)."""
        rng = es_rng(self._state.seed, OPENAI_ES_STREAM, OPTIMIZER_SAMPLE, self._state.generation)
        n, G = self.popsize, self.n_genes
        if not self.cfg.openai_es_antithetic:
            return rng.standard_normal((n, G))
        half = rng.standard_normal((n // 2, G))
        return np.stack([half, -half], axis=1).reshape(n, G)  # e1, -e1, e2, -e2, ...

    def ask(self) -> np.ndarray:
        """This generation's samples clip(c + sigma eps), (popsize, G) float64."""
        X = self._state.centre + self.cfg.openai_es_sigma * self.noise()
        return np.clip(X, -self.bound, self.bound)

    def tell(self, X: np.ndarray, fitness: np.ndarray) -> dict[str, float]:
        """Move the centre along the search gradient of ``fitness`` (higher is better)."""
        asked = self.ask()
        fitness = told_fitness(asked, X, fitness)
        cfg, s = self.cfg, self._state
        u = centred_ranks(fitness) if cfg.openai_es_centred_ranks else fitness
        d = -gradient(self.noise(), u) + cfg.openai_es_weight_decay * s.centre
        m, v = s.m, s.v
        if cfg.openai_es_adam:
            t = s.generation + 1
            m = BETA1 * m + (1.0 - BETA1) * d
            v = BETA2 * v + (1.0 - BETA2) * d * d
            a = cfg.openai_es_learning_rate * np.sqrt(1.0 - BETA2 ** t) / (1.0 - BETA1 ** t)
            centre = s.centre - a * m / (np.sqrt(v) + ADAM_EPS)
        else:
            centre = s.centre - cfg.openai_es_learning_rate * d
        self._state = OpenAIESState(np.clip(centre, -self.bound, self.bound), m, v, asked,
                                    fitness, s.generation + 1, s.seed)
        return told_metrics(s.generation, fitness)

    def best(self) -> tuple[np.ndarray, float]:
        """(genome, fitness) of the last generation's best sample; before a tell, (c, NaN)."""
        s = self._state
        if not s.last_fitness.size:
            return s.centre.copy(), float("nan")
        i = int(np.argmax(s.last_fitness))
        return s.last_population[i].copy(), float(s.last_fitness[i])

    def final_population(self) -> np.ndarray:
        """The centre, then the last generation's samples best first (stable)."""
        s = self._state
        order = np.argsort(-s.last_fitness, kind="stable")
        return np.concatenate([s.centre[None, :], s.last_population[order]])
