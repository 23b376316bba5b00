"""A new optimizer behind the ask/tell seam, evolving a controller on the paper's lives.

The optimizer here is the cross-entropy method (Rubinstein 1999): a Gaussian per gene,
refitted each generation to the best ``elite`` fraction of its samples.  It has the members of
:class:`anticipate.evolution.Optimizer` (``ask``, ``tell``, ``state``, ``best``,
``generation``, ``final_population``), draws its randomness from the run's seed and the
generation only (no global RNG), and keeps its state as plain arrays.

It is driven exactly as the built-in optimizers are: each generation's genomes live one life
each through ``protocol.experiments.evaluate`` (the generation's wall colour, starts and
noise), and the final population is re-evaluated and the champion written as ``anticipate
evolve`` does.  No kernel is compiled beyond the architecture's own.

    python examples/extend_optimizer.py --generations 3 --out /tmp/cem
"""

from __future__ import annotations

import argparse
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

import anticipate
from anticipate import controllers
from anticipate.evolution import Optimizer
from anticipate.protocol import experiments

CEM_STREAM = 0x43454D  # "CEM": this optimizer's own tag inside the run's seed


@dataclass(frozen=True)
class CEMState:
    """Everything the optimizer is: plain arrays (a checkpoint could hold them as they are)."""

    mean: np.ndarray       # (G,) the Gaussian's centre
    std: np.ndarray        # (G,) its per-gene standard deviation
    generation: int
    seed: int
    last: np.ndarray       # (n, G) the last generation's samples, best first
    last_fitness: np.ndarray

    def as_arrays(self) -> dict[str, np.ndarray]:
        return {"algorithm": np.array("cem"), "mean": self.mean, "std": self.std,
                "generation": np.array(self.generation), "seed": np.array(self.seed),
                "last": self.last, "last_fitness": self.last_fitness}


class CrossEntropyMethod:
    """Sample ``popsize`` genomes from N(mean, std²), keep the best ``elite`` fraction, refit
    mean and std to them (plus ``extra_std`` so the search does not collapse early)."""

    def __init__(self, n_genes: int, popsize: int, seed: int, init_range: float = 1.0,
                 bound: float = 10.0, elite: float = 0.2, extra_std: float = 0.1) -> None:
        self.popsize, self.bound, self.extra_std = popsize, bound, extra_std
        self.n_elite = max(2, int(round(elite * popsize)))
        empty = np.zeros((0, n_genes))
        self._state = CEMState(np.zeros(n_genes), np.full(n_genes, init_range), 0, seed,
                               empty, np.zeros(0))

    def _rng(self) -> np.random.Generator:
        s = self._state
        return np.random.default_rng(np.random.SeedSequence(s.seed,
                                                            spawn_key=(CEM_STREAM, s.generation)))

    def ask(self) -> np.ndarray:
        """The generation's samples, clipped to the genome bounds; the same until ``tell``."""
        s = self._state
        X = s.mean + s.std * self._rng().standard_normal((self.popsize, s.mean.size))
        return np.clip(X, -self.bound, self.bound)

    def tell(self, X: np.ndarray, fitness: np.ndarray) -> dict[str, float]:
        """Refit to the elite (higher fitness is better); returns metrics for the log."""
        fitness = np.asarray(fitness, dtype=np.float64)
        order = np.argsort(-fitness, kind="stable")
        elite = X[order[:self.n_elite]]
        s = self._state
        self._state = CEMState(elite.mean(axis=0), elite.std(axis=0) + self.extra_std,
                               s.generation + 1, s.seed, X[order], fitness[order])
        return {"best": float(fitness.max()), "mean": float(fitness.mean()),
                "std": float(self._state.std.mean())}

    @property
    def state(self) -> CEMState:
        return self._state

    @property
    def generation(self) -> int:
        return self._state.generation

    def best(self) -> tuple[np.ndarray, float]:
        s = self._state
        return s.last[0], float(s.last_fitness[0])

    def final_population(self) -> np.ndarray:
        """What the final re-evaluation scores: the mean, then the last samples best first."""
        s = self._state
        return np.vstack([s.mean[None, :], s.last])


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--generations", type=int, default=10, help="generations of evolution")
    p.add_argument("--arch", default="reactive", help="the architecture to evolve")
    p.add_argument("--out", type=Path, default=None, help="output folder (default: a temp dir)")
    args = p.parse_args(argv)
    out = args.out or Path(tempfile.mkdtemp(prefix="extend-optimizer-"))
    out.mkdir(parents=True, exist_ok=True)

    cfg = anticipate.load_config("quick", overrides=[f"controller.arch={args.arch}"])
    genes = controllers.get(args.arch).n_genes
    opt = CrossEntropyMethod(genes, popsize=cfg.evolution.popsize(), seed=cfg.run.seed,
                             init_range=cfg.controller.init_range,
                             bound=cfg.controller.genome_bound)
    assert isinstance(opt, Optimizer)  # the seam is a runtime-checkable Protocol
    for g in range(args.generations):
        X = opt.ask()
        lives = experiments.evaluate(cfg, X, g)  # one life each, generation g's colour
        metrics = opt.tell(X, lives.life_fitness)
        print(f"generation {g}: best {metrics['best']:.0f}, mean {metrics['mean']:.1f}")
    population = opt.final_population()
    scores = experiments.reevaluate(cfg, population)  # [individual, life]
    champion = experiments.write_champion(cfg, population, scores, out)
    print(f"champion of {population.shape[0]} re-evaluated: score {champion.score:.1f}, "
          f"{champion.genome.size} genes -> {out / 'champion.npz'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
