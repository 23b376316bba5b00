"""A random agent in the Khepera arena: the smallest use of ``anticipate/KheperaArena-v0``.

    pip install "anticipate-khepera[gym]"
    python examples/random_agent.py --episodes 5 --seed 0
    python examples/random_agent.py --render            # a matplotlib window

Each step draws both wheel speeds uniformly in [-1, 1] (fractions of 0.08 m/s); an episode
ends on a crash, on reaching the target (reward 500 - t) or after 500 steps.
"""

from __future__ import annotations

import argparse

import gymnasium as gym

import anticipate.envs  # noqa: F401  (registers the environment)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--episodes", type=int, default=5, help="episodes to run")
    p.add_argument("--max-steps", type=int, default=None,
                   help="stop after this many steps in all (for smoke tests)")
    p.add_argument("--seed", type=int, default=0, help="seed of the starts, noise and actions")
    p.add_argument("--wall-colour", choices=("dark", "white"), default="dark")
    p.add_argument("--render", action="store_true", help="show the arena in a window")
    args = p.parse_args(argv)

    env = gym.make(anticipate.envs.ENV_ID, wall_colour=args.wall_colour,
                   render_mode="human" if args.render else None)
    env.action_space.seed(args.seed)
    steps = 0
    for episode in range(args.episodes):
        obs, info = env.reset(seed=args.seed if episode == 0 else None)
        ret, done = 0.0, False
        while not done and (args.max_steps is None or steps < args.max_steps):
            obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
            ret += reward
            steps += 1
            done = terminated or truncated
        x, y, th = info["pose"]
        print(f"episode {episode}: {info['step']:3d} steps, {info['outcome']:8s} "
              f"return {ret:5.1f}, final pose ({x:.3f} m, {y:.3f} m, {th:+.2f} rad)")
        if args.max_steps is not None and steps >= args.max_steps:
            break
    env.close()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
