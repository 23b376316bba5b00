"""Optimizers of the controllers' genomes, behind one ask/tell seam (:class:`Optimizer`).

``evolution.algorithm`` picks one; each sees the same fitness (one noisy life per genome in
the generation's wall colour, :func:`anticipate.protocol.experiments.evaluate`) and, at its default
popsize, the same number of lives per generation (120 in the ``paper`` preset)::

    es          es.py         the paper's (20+100)-ES with its operators (§2.1), the default
    cmaes       cmaes.py      CMA-ES: pycma (the extra anticipate-khepera[cma]), run's own Generator
    openai_es   openai_es.py  OpenAI-ES (Salimans et al. 2017) as evorobotpy2's openaies.py

:func:`make_optimizer` builds the configured one for a run, :func:`optimizer_from_arrays`
resumes it from the plain arrays its ``state.as_arrays()`` wrote into checkpoint.npz, and
``final_population()`` is what the protocol's final re-evaluation scores: the ES's parents;
CMA-ES's and OpenAI-ES's mean followed by the last generation's samples, best first.  No
optimizer touches numpy's global RNG.

Every optimizer is driven the same way, as in pycma::

    >>> import numpy as np
    >>> from anticipate.config import EvolutionConfig
    >>> def fitness(X):  # higher is better, optimum at x = 1
    ...     return -np.sum((X - 1.0) ** 2, axis=1)
    >>> for opt in (EvolutionStrategy(EvolutionConfig(mu=4, lam=12), 3, 10.0, 1.0, seed=1),
    ...             OpenAIES(EvolutionConfig(algorithm="openai_es", openai_es_popsize=20,
    ...                                      openai_es_sigma=0.1, openai_es_learning_rate=0.05,
    ...                                      openai_es_weight_decay=0.0), 3, 10.0, 1.0, seed=1)):
    ...     for _ in range(100):
    ...         X = opt.ask()
    ...         metrics = opt.tell(X, fitness(X))
    ...     best = fitness(opt.final_population())[0]  # the ES's best parent, OpenAI-ES's centre
    ...     print(type(opt).__name__, opt.generation, bool(best > -0.05))
    EvolutionStrategy 100 True
    OpenAIES 100 True
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from anticipate.evolution.cmaes import CMAES, CMAESState
from anticipate.evolution.es import (
    ES_STREAM,
    ESState,
    EvolutionStrategy,
    Optimizer,
    clip_to_bounds,
    es_rng,
    gaussian_mutation,
    init_population,
    make_offspring,
    mutate,
    select,
    uniform_crossover,
    uniform_mutation,
)
from anticipate.evolution.openai_es import OpenAIES, OpenAIESState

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
    "CMAES",
    "CMAESState",
    "OpenAIES",
    "OpenAIESState",
    "ALGORITHMS",
    "make_optimizer",
    "optimizer_from_arrays",
]

#: ``evolution.algorithm`` -> optimizer class
ALGORITHMS: dict[str, type] = {"es": EvolutionStrategy, "cmaes": CMAES, "openai_es": OpenAIES}


def make_optimizer(cfg: Any, n_genes: int) -> Optimizer:
    """The optimizer ``cfg.evolution.algorithm`` names, at generation 0 of run ``cfg``."""
    return ALGORITHMS[cfg.evolution.algorithm].from_config(cfg, n_genes)


def optimizer_from_arrays(cfg: Any, arrays: Mapping[str, Any], n_genes: int) -> Optimizer:
    """Resume ``cfg``'s optimizer from its ``state.as_arrays()``; a ``ValueError`` (or
    ``KeyError``) says why arrays do not fit this run."""
    ev, c = cfg.evolution, cfg.controller
    algorithm = str(arrays["algorithm"]) if "algorithm" in arrays else "es"
    if algorithm != ev.algorithm:
        raise ValueError(f"it holds the state of algorithm {algorithm!r}, this run's is "
                         f"{ev.algorithm!r}")
    if algorithm == "cmaes":
        return CMAES.from_state(ev, CMAESState.from_arrays(arrays), n_genes, c.genome_bound,
                                c.init_range)
    if algorithm == "openai_es":
        state = OpenAIESState.from_arrays(arrays)
        if state.centre.shape != (n_genes,):
            raise ValueError(f"it holds a centre of {state.centre.shape[0]} genes, this run "
                             f"needs {n_genes}")
        return OpenAIES.from_state(ev, state, c.genome_bound)
    state = ESState.from_arrays(arrays)
    if state.parents.shape != (ev.mu, n_genes):
        raise ValueError(f"it holds parents of shape {state.parents.shape}, this run needs "
                         f"{(ev.mu, n_genes)}")
    return EvolutionStrategy.from_state(ev, state, c.genome_bound)
