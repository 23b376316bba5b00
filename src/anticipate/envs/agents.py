"""A kernel controller (reactive, auto-teaching, AAA) as an agent for the Gymnasium arena.

:class:`ControllerAgent` runs a controller's compiled ``step`` on a one-robot lane buffer,
writing the same rows the lifetime kernel writes (``kernel.loop._sense``) and reading the
motors it reads (``kernel.loop._act``), so a genome behaves -- and learns -- in the environment
as it
does in ``anticipate evolve`` (tests/test_env.py compares the two trace by trace).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from anticipate import controllers, files
from anticipate.config import Config, ControllerConfig, from_toml
from anticipate.controllers import Controller
from anticipate.controllers.base import (
    LANES,
    R_ERR,
    R_FIRST,
    R_IN0,
    R_LR,
    R_LR2,
    R_OUT0,
    R_OUT1,
    W0,
    new_buffer,
)
from anticipate.kernel import compiled_step
from anticipate.sim.math import PRECISIONS

__all__ = ["ControllerAgent", "load_champion", "random_genome"]


class ControllerAgent:
    """One robot's controller, learning (or not) over a life of many episodes.

    ``controller``: a :class:`~anticipate.controllers.Controller` or its name (``"reactive"``,
    ``"autoteaching"``, ``"aaa"``); ``genome``: its ``n_genes`` weights (the layout is
    ``controller.layout_table()``); ``learning_rate``: ``None`` takes the config default of
    the architecture (AAA 0.1, auto-teaching 0.2, reactive 0); ``model_learning_rate``: the
    AAA model's own rate (``None``: the agent's, ``learning_rate``; both the config's when
    ``learning_rate`` is ``None`` too); ``learning=False`` freezes the
    weights at the genome (the frozen control of docs/protocol.md); ``precision``: the
    kernel's floating-point type (``run.precision``, float32 by default) the step computes in.

    A life is many epochs (episodes): the weights carry over from one episode to the next, as
    in the kernel; :meth:`reset` starts a new life (genome weights, zero scratch).  Tell the
    agent when an episode starts (``first=True``): AAA does not learn on an epoch's first step.

    >>> import gymnasium as gym
    >>> from anticipate.envs import ControllerAgent, random_genome
    >>> env = gym.make("anticipate/KheperaArena-v0")
    >>> agent = ControllerAgent("aaa", random_genome("aaa", 0))
    >>> obs, info = env.reset(seed=0)
    >>> action = agent.policy(obs, info)
    >>> action.shape, env.action_space.contains(action)
    ((2,), True)
    """

    def __init__(
        self,
        controller: Controller | str,
        genome: np.ndarray,
        learning_rate: float | None = None,
        learning: bool = True,
        precision: str = "float32",
        model_learning_rate: float | None = None,
    ) -> None:
        if precision not in PRECISIONS:
            raise ValueError(f"precision {precision!r}; allowed: {sorted(PRECISIONS)}")
        self.real = PRECISIONS[precision]
        self.controller = controllers.get(controller) if isinstance(controller, str) else controller
        self._step = compiled_step(self.controller)
        genome = np.asarray(genome, dtype=np.float64)
        if genome.shape != (self.controller.n_genes,):
            raise ValueError(f"{self.controller.name} needs a genome of {self.controller.n_genes} "
                             f"genes, got shape {genome.shape}")
        if not np.all(np.isfinite(genome)):
            raise ValueError("the genome has non-finite genes")
        self.genome = genome.copy()
        if learning_rate is None:
            learning_rate, default_model = ControllerConfig(
                arch=self.controller.name).learning_rates
            if model_learning_rate is None:
                model_learning_rate = default_model
        self.learning_rate = float(learning_rate)
        self.model_learning_rate = float(learning_rate if model_learning_rate is None
                                         else model_learning_rate)
        self.learning = bool(learning)
        self.reset()

    def reset(self) -> None:
        """Start a new life: the genome's weights, zero scratch (the kernel's life start)."""
        self._S = new_buffer(self.controller, self.genome, dtype=self.real)

    def act(self, inputs, first: bool = False) -> np.ndarray:
        """One controller step on the 4 network inputs (pair means in [0, 1]).

        ``first``: True on an episode's first step.  Learns (if on) and returns the action
        ``2 o - 1`` in [-1, 1] (in the agent's precision) for motor outputs ``o`` in [0, 1].
        Pass ``info["inputs"]`` to match the kernel exactly (with a float64 kernel the float32
        observation differs in the 8th digit).
        """
        x = np.asarray(inputs, dtype=np.float64).astype(self.real)
        if x.shape != (4,):
            raise ValueError(f"a controller takes the 4 pair means, got shape {x.shape}")
        S = self._S
        S[(R_IN0 + np.arange(4)) * LANES] = x
        S[R_LR * LANES] = self.learning_rate if self.learning else 0.0
        S[R_LR2 * LANES] = self.model_learning_rate if self.learning else 0.0
        S[R_FIRST * LANES] = 1.0 if first else 0.0
        self._step(S, 1)  # one lane: this robot
        o = self.motors
        return self.real(2.0) * o - self.real(1.0)

    def policy(self, obs, info: dict) -> np.ndarray:
        """``act`` on an environment's ``info`` (its float64 ``inputs``; first step when
        ``info["step"] == 0``); ``obs`` is not used (it is ``inputs`` in float32)."""
        return self.act(info["inputs"], first=info["step"] == 0)

    __call__ = policy

    @property
    def motors(self) -> np.ndarray:
        """The last motor outputs (left, right) in [0, 1]."""
        return np.array([self._S[R_OUT0 * LANES], self._S[R_OUT1 * LANES]], dtype=self.real)

    @property
    def error(self) -> float:
        """The last step's learning error (AAA: prediction error; auto-teaching: distance to
        the teacher; 0 for reactive)."""
        return float(self._S[R_ERR * LANES])

    @property
    def weights(self) -> np.ndarray:
        """The current weights (a copy), in the genome's layout."""
        return self._S[(W0 + np.arange(self.controller.n_genes)) * LANES].copy()


def random_genome(arch: str, seed: int = 0, scale: float = 1.0) -> np.ndarray:
    """A genome of ``arch`` uniform in [-scale, scale] (docs/assumptions.md: initial genomes at
    scale 1)."""
    n = controllers.get(arch).n_genes
    return np.random.default_rng(seed).uniform(-scale, scale, n)


def load_champion(path: str | Path) -> tuple[Controller, np.ndarray, Config]:
    """Read a ``champion.npz`` of ``anticipate evolve``: (controller, genome, config).

    Keys read: ``genome`` (float64, 1-D), ``arch`` (a string), ``config`` (the run's whole
    config as TOML).  No pickles are loaded.
    """
    with files.open_input(path, "champion") as fp, np.load(fp, allow_pickle=False) as f:
        missing = {"genome", "arch", "config"} - set(f.files)
        if missing:
            raise ValueError(f"{path}: not a champion file, missing {sorted(missing)}")
        genome = np.array(f["genome"], dtype=np.float64).reshape(-1)
        arch = str(f["arch"])
        cfg = from_toml(str(f["config"]), source=f"{path}:config")
    return controllers.get(arch), genome, cfg
