"""Gymnasium environments over the kernel's own world and sensor code.

``import anticipate.envs`` registers ``anticipate/KheperaArena-v0``::

    import gymnasium as gym
    import anticipate.envs

    env = gym.make("anticipate/KheperaArena-v0", render_mode="rgb_array")
    obs, info = env.reset(seed=0, options={"wall_colour": "white"})

The spec sheet is :class:`KheperaArenaEnv`'s docstring.  ``gym.make_vec(ENV_ID, num_envs=N,
vectorization_mode="vector_entry_point")`` gives :class:`KheperaArenaVectorEnv`: N robots
stepped in one compiled call, equal to N single envs under ``SyncVectorEnv``.
:class:`ControllerAgent` drives the environment with one of the paper's controllers (reactive,
auto-teaching, AAA), learning as it does in the compiled kernel.  Needs the optional extra:
``pip install "anticipate-khepera[gym]"``.
"""

from __future__ import annotations

import importlib.util

if importlib.util.find_spec("gymnasium") is None:  # exercised in a subprocess by the tests
    raise ImportError(
        'anticipate.envs needs Gymnasium, an optional extra: pip install "anticipate-khepera[gym]"')

import gymnasium  # noqa: E402  (after the check that names the extra)

from anticipate.envs.agents import ControllerAgent, load_champion, random_genome
from anticipate.envs.khepera import KheperaArenaEnv
from anticipate.envs.vector import KheperaArenaVectorEnv

ENV_ID = "anticipate/KheperaArena-v0"

if ENV_ID not in gymnasium.registry:
    gymnasium.register(
        id=ENV_ID,
        entry_point="anticipate.envs.khepera:KheperaArenaEnv",
        vector_entry_point="anticipate.envs.vector:make_vector_env",
        max_episode_steps=500,
    )

__all__ = ["ENV_ID", "ControllerAgent", "KheperaArenaEnv", "KheperaArenaVectorEnv",
           "load_champion", "random_genome"]
