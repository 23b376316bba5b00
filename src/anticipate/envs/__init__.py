"""Gymnasium environments over the kernel's own world and sensor code.

``import anticipate.envs`` registers ``anticipate/KheperaArena-v0``::

    import gymnasium as gym
    import anticipate.envs

    env = gym.make("anticipate/KheperaArena-v0", render_mode="rgb_array")
    obs, info = env.reset(seed=0, options={"wall_colour": "white"})

The spec sheet is :class:`KheperaArenaEnv`'s docstring.  :class:`ControllerAgent` drives the
environment with one of the paper's controllers (reactive, auto-teaching, AAA), learning as it
does in the compiled kernel.  Needs the optional extra: ``pip install "anticipate[gym]"``.
"""

from __future__ import annotations

import importlib.util

if importlib.util.find_spec("gymnasium") is None:  # exercised in a subprocess by the tests
    raise ImportError(
        'anticipate.envs needs Gymnasium, an optional extra: pip install "anticipate[gym]"')

import gymnasium  # noqa: E402  (after the check that names the extra)

from anticipate.envs.agents import ControllerAgent, load_champion, random_genome
from anticipate.envs.khepera import KheperaArenaEnv

ENV_ID = "anticipate/KheperaArena-v0"

if ENV_ID not in gymnasium.registry:
    gymnasium.register(
        id=ENV_ID,
        entry_point="anticipate.envs.khepera:KheperaArenaEnv",
        max_episode_steps=500,
    )

__all__ = ["ENV_ID", "ControllerAgent", "KheperaArenaEnv", "load_champion", "random_genome"]
