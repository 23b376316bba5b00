"""Stable-Baselines3's PPO on ``anticipate/KheperaArena-v0``, against a random policy.

    pip install "anticipate-khepera[gym]" stable-baselines3
    python examples/sb3_ppo.py --timesteps 50000 --episodes 20 --seed 0

Checks the env with SB3's ``check_env``, trains PPO (its defaults, an MLP policy, on one
env), then runs the trained policy (deterministic) and a random policy for the same seeded
episodes and prints each one's mean return, crash rate and target rate.  The reward is the
paper's and sparse: ``500 - t`` on the step the robot reaches the invisible target, 0
otherwise, so a short training learns first to stop crashing into the walls, long before it
finds the target; expect the trained policy to crash far less than the random one and to
score little more.  Not run by the test suite (it needs torch); the env docs
(docs/env.md) give a run's figures.
"""

from __future__ import annotations

import argparse
import time

import gymnasium as gym
import numpy as np
from stable_baselines3 import PPO
from stable_baselines3.common.env_checker import check_env

import anticipate.envs


def evaluate(env: gym.Env, policy, episodes: int, seed: int) -> dict[str, float]:
    """Mean return, crash and target fractions of ``policy(obs) -> action`` over
    ``episodes`` episodes, reset with seeds ``seed, seed + 1, ...``."""
    returns, outcomes = [], []
    for k in range(episodes):
        obs, info = env.reset(seed=seed + k)
        total, done = 0.0, False
        while not done:
            obs, reward, terminated, truncated, info = env.step(policy(obs))
            total += float(reward)
            done = terminated or truncated
        returns.append(total)
        outcomes.append(info["outcome"])
    return {"return": float(np.mean(returns)),
            "crash": outcomes.count("crash") / episodes,
            "target": outcomes.count("target") / episodes}


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--timesteps", type=int, default=50_000, help="PPO's training steps")
    p.add_argument("--episodes", type=int, default=20, help="evaluation episodes per policy")
    p.add_argument("--seed", type=int, default=0)
    a = p.parse_args(argv)

    env = gym.make(anticipate.envs.ENV_ID)
    check_env(env.unwrapped)  # SB3's checks of the spaces, reset and step (warns, or raises)
    print("check_env: passed")

    t0 = time.perf_counter()
    model = PPO("MlpPolicy", env, seed=a.seed, verbose=0)
    model.learn(total_timesteps=a.timesteps)
    train_s = time.perf_counter() - t0

    test_env = gym.make(anticipate.envs.ENV_ID)
    rng = np.random.default_rng(a.seed)
    ppo = evaluate(test_env, lambda o: model.predict(o, deterministic=True)[0],
                   a.episodes, seed=10_000 + a.seed)
    rand = evaluate(test_env, lambda o: rng.uniform(-1, 1, 2).astype(np.float32),
                    a.episodes, seed=10_000 + a.seed)
    print(f"PPO, {a.timesteps} steps in {train_s:.0f} s")
    for name, r in (("PPO", ppo), ("random", rand)):
        print(f"{name:>6}: mean return {r['return']:6.1f}, crashed {r['crash']:.0%}, "
              f"reached the target {r['target']:.0%} of {a.episodes} episodes")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
