"""CMA-ES through the ask/tell seam: pycma's ``CMAEvolutionStrategy`` (Hansen's reference
implementation, the extra ``pip install "anticipate-khepera[cma]"``), nothing of it written here.

What this module adds is what a run of the paper's protocol needs of it:

- **its own random numbers only.** pycma draws its samples with the ``randn`` option and, when
  that is ``np.random.randn``, seeds numpy's global RNG from its ``seed`` option.  Here
  ``randn`` is the run's own Generator (``SeedSequence(seed, spawn_key=(ES_STREAM, CMAES,
  SAMPLE, generation))``, one per generation), ``seed=np.nan`` (pycma touches no global
  state), ``verb_log=0`` and ``verbose=-9`` (no files, no output), no signals file, and no
  mirrored samples (pycma rounds their number with the global RNG).  The initial mean is
  uniform in [-init_range, init_range] (the ES's initial population's law), from
  ``spawn_key=(ES_STREAM, CMAES, INIT)``.
- **one BLAS thread.** pycma's linear algebra (eigendecomposition, products) gives other bits
  with other numbers of BLAS threads (measured: OpenBLAS 1 thread vs 2), and is slower
  threaded at these sizes; every pycma call runs under ``threadpoolctl``'s limit of one BLAS
  thread, so a run's bits do not depend on the machine's core count.
- **bounds** [-genome_bound, genome_bound] through pycma's ``BoundTransform`` (its default
  boundary handler): ``ask`` returns genomes inside the box, pycma keeps their genotypes.
- **no pickles.** pycma's state (mean, step size, covariance, paths, ...) is large and private;
  the checkpoint instead holds the history of the fitness told (generations x popsize, plain
  float64), and :meth:`CMAES.from_state` rebuilds pycma's state by replaying ask/tell on it:
  the asks come again from the same Generators, so no life is simulated again.  The mean and
  step size after the last tell are stored beside the history and checked after the replay,
  so a checkpoint replayed by a pycma that computes otherwise is an error, not a silent fork.
- fitness is higher-is-better here, pycma minimises: it is told ``-fitness``.
- its :meth:`~CMAES.final_population` is the distribution's mean (in the box) followed by the
  last generation's samples, best first: the population the protocol re-evaluates.

No termination criterion of pycma is consulted: a run lasts ``evolution.generations``, like
the ES's.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from anticipate.config import EvolutionConfig
from anticipate.evolution.es import _frozen, es_rng, init_population, told_fitness, told_metrics
from anticipate.sim.streams import CMAES_STREAM, OPTIMIZER_INIT, OPTIMIZER_SAMPLE

__all__ = ["CMAES", "CMAESState", "CMAES_STREAM", "require_pycma"]


def require_pycma() -> Any:
    """The ``cma`` module, or a one-line error saying how to install it."""
    try:
        import cma
        import threadpoolctl  # noqa: F401
    except ImportError as e:  # pragma: no cover - the test extra installs both
        raise ImportError(f"evolution.algorithm = 'cmaes' needs pycma and threadpoolctl ({e}): "
                          "pip install \"anticipate-khepera[cma]\"") from None
    return cma


_BLAS: Any = None


def _one_blas_thread() -> Any:
    """A context in which BLAS uses one thread (threadpoolctl's controller, made once)."""
    global _BLAS
    if _BLAS is None:
        import threadpoolctl
        _BLAS = threadpoolctl.ThreadpoolController()
    return _BLAS.limit(limits=1, user_api="blas")


@dataclass(frozen=True, eq=False)
class CMAESState:
    """A CMA-ES run as plain data: the fitness told so far, generation by generation.

    ``fitness[g]`` is what generation g's samples scored (higher is better); ``mean`` and
    ``sigma`` are pycma's after the last tell (the initial ones before any), kept to check a
    replay.  Everything else of pycma's state follows from (seed, config, fitness)."""

    fitness: np.ndarray  # (generation, popsize)
    mean: np.ndarray  # (G,) pycma's mean (genotype) after the last tell
    sigma: float
    seed: int

    def __post_init__(self) -> None:
        object.__setattr__(self, "fitness", _frozen(self.fitness))
        object.__setattr__(self, "mean", _frozen(self.mean))
        object.__setattr__(self, "sigma", float(self.sigma))
        object.__setattr__(self, "seed", int(self.seed))
        if self.fitness.ndim != 2 or self.mean.ndim != 1:
            raise ValueError(f"fitness {self.fitness.shape} and mean {self.mean.shape} must be "
                             "(generations, popsize) and (G,)")

    @property
    def generation(self) -> int:
        return int(self.fitness.shape[0])

    def as_arrays(self) -> dict[str, np.ndarray]:
        """Plain arrays for ``np.savez`` (``generation`` too, which the CLI reads)."""
        return {
            "algorithm": np.array("cmaes"),
            "fitness": np.array(self.fitness),
            "mean": np.array(self.mean),
            "sigma": np.array(self.sigma, dtype=np.float64),
            "generation": np.array(self.generation, dtype=np.int64),
            "seed": np.array(self.seed, dtype=np.uint64),
        }

    @classmethod
    def from_arrays(cls, arrays: Mapping[str, Any]) -> CMAESState:
        return cls(fitness=arrays["fitness"], mean=arrays["mean"], sigma=float(arrays["sigma"]),
                   seed=int(arrays["seed"]))

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, CMAESState):
            return NotImplemented
        return (self.seed == other.seed and self.sigma == other.sigma
                and np.array_equal(self.fitness, other.fitness)
                and np.array_equal(self.mean, other.mean))


class CMAES:
    """pycma's CMA-ES, ask/tell, seeded by the run (see the module docstring).

    ``opt = CMAES(cfg.evolution, n_genes, bound, init_range, seed)``, then ``X = opt.ask()``
    and ``opt.tell(X, fitness)`` once per generation, like
    :class:`~anticipate.evolution.EvolutionStrategy`.  Settings: ``evolution.cmaes_popsize``
    (0: the ES's lives per generation), ``cmaes_sigma0``, ``cmaes_elitist``."""

    def __init__(self, cfg: EvolutionConfig, n_genes: int, bound: float, init_range: float,
                 seed: int) -> None:
        if n_genes < 1:
            raise ValueError(f"n_genes must be >= 1, got {n_genes}")
        if not bound > 0:
            raise ValueError(f"bound must be > 0, got {bound}")
        cma = require_pycma()
        self.cfg, self.bound, self.seed = cfg, float(bound), int(seed)
        self.popsize = cfg.popsize()
        x0 = init_population(es_rng(seed, CMAES_STREAM, OPTIMIZER_INIT), 1, n_genes, init_range)[0]
        self._rng: np.random.Generator | None = None
        opts = {
            "popsize": self.popsize,
            "bounds": [-self.bound, self.bound],
            "BoundaryHandler": cma.BoundTransform,
            "CMA_elitist": bool(cfg.cmaes_elitist),
            "CMA_mirrors": 0,
            "randn": self._randn,
            "seed": np.nan,
            "verb_log": 0,
            "verbose": -9,
            "verb_disp": 0,
            "signals_filename": "",
            "maxiter": np.inf,
            "maxfevals": np.inf,
        }
        with _one_blas_thread():
            self._es = cma.CMAEvolutionStrategy(x0, float(cfg.cmaes_sigma0), opts)
        self._fitness: list[np.ndarray] = []
        self._asked: list[np.ndarray] | None = None
        self._last: tuple[np.ndarray, np.ndarray] | None = None  # (X, fitness) last told

    def _randn(self, *shape: int) -> np.ndarray:
        """pycma's ``randn(lam, N)``: the standard normals of this generation's Generator."""
        if self._rng is None:
            self._rng = es_rng(self.seed, CMAES_STREAM, OPTIMIZER_SAMPLE, self.generation)
        return self._rng.standard_normal(shape)

    @classmethod
    def from_config(cls, cfg: Any, n_genes: int) -> CMAES:
        return cls(cfg.evolution, n_genes, cfg.controller.genome_bound,
                   cfg.controller.init_range, cfg.run.seed)

    @classmethod
    def from_state(cls, cfg: EvolutionConfig, state: CMAESState, n_genes: int, bound: float,
                   init_range: float) -> CMAES:
        """Rebuild pycma's state by replaying ``state.fitness`` (no lives are simulated);
        the next generations are bit-identical to the run's that wrote ``state``."""
        if state.mean.shape != (n_genes,):
            raise ValueError(f"state has a mean of {state.mean.shape[0]} genes, this run needs "
                             f"{n_genes}")
        opt = cls(cfg, n_genes, bound, init_range, state.seed)
        if state.generation and state.fitness.shape[1] != opt.popsize:
            raise ValueError(f"state holds {state.fitness.shape[1]} samples per generation, "
                             f"this run's popsize is {opt.popsize}")
        for f in state.fitness:
            opt.tell(opt.ask(), f)
        if not (np.array_equal(opt._es.mean, state.mean) and opt._es.sigma == state.sigma):
            raise ValueError("replaying the stored fitness does not give the stored CMA-ES mean "
                             "and step size (another pycma version?)")
        return opt

    # -- protocol ---------------------------------------------------------------------------

    @property
    def generation(self) -> int:
        return len(self._fitness)

    @property
    def n_genes(self) -> int:
        return int(self._es.N)

    @property
    def state(self) -> CMAESState:
        fitness = (np.array(self._fitness) if self._fitness
                   else np.zeros((0, self.popsize)))
        return CMAESState(fitness, np.array(self._es.mean, dtype=np.float64),
                          float(self._es.sigma), self.seed)

    def ask(self) -> np.ndarray:
        """This generation's popsize genomes, (popsize, G) float64 inside the bounds;
        idempotent until ``tell``."""
        if self._asked is None:
            with _one_blas_thread():
                self._asked = self._es.ask()
            self._rng = None
        return np.clip(np.array(self._asked, dtype=np.float64), -self.bound, self.bound)

    def tell(self, X: np.ndarray, fitness: np.ndarray) -> dict[str, float]:
        """Update pycma with ``fitness`` (higher is better) of the genomes ``X`` asked."""
        asked = self.ask()
        fitness = told_fitness(asked, X, fitness)
        with _one_blas_thread():
            self._es.tell(self._asked, (-fitness).tolist())  # pycma minimises
        self._asked = None
        self._fitness.append(fitness.copy())
        self._last = (asked, fitness.copy())
        return {**told_metrics(self.generation - 1, fitness), "sigma": float(self._es.sigma)}

    def best(self) -> tuple[np.ndarray, float]:
        """(genome, fitness) of the best sample of the last generation told; before any tell,
        (the mean, NaN)."""
        if self._last is None:
            return self.mean(), float("nan")
        X, f = self._last
        i = int(np.argmax(f))
        return X[i].copy(), float(f[i])

    def mean(self) -> np.ndarray:
        """The distribution's mean mapped into the bounds (pycma's ``xfavorite``)."""
        with _one_blas_thread():
            x = self._es.boundary_handler.repair(np.array(self._es.mean, dtype=np.float64))
        return np.clip(np.asarray(x, dtype=np.float64), -self.bound, self.bound)

    def final_population(self) -> np.ndarray:
        """The mean, then the last generation's samples best first (stable): (1 + popsize, G),
        the individuals the final re-evaluation scores."""
        if self._last is None:
            return self.mean()[None, :]
        X, f = self._last
        return np.concatenate([self.mean()[None, :], X[np.argsort(-f, kind="stable")]])

    def fingerprint(self) -> dict[str, np.ndarray]:
        """pycma's adaptive state (mean, step size, covariance, evolution paths, counters), to
        check that a replay rebuilds it exactly."""
        es = self._es
        return {
            "mean": np.array(es.mean), "sigma": np.array(es.sigma), "C": np.array(es.sm.C),
            "pc": np.array(es.pc), "ps": np.array(es.adapt_sigma.ps),
            "countiter": np.array(es.countiter), "countevals": np.array(es.countevals),
        }
