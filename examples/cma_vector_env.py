"""pycma's CMA-ES, its own ask/tell loop, evolving a policy on the native vector env.

    pip install "anticipate-khepera[gym,cma]"
    python examples/cma_vector_env.py --generations 40 --popsize 16 --episodes 16
    python examples/cma_vector_env.py --policy reactive      # the paper's 4-5-2 network

An optimizer that is not the project's drives ``anticipate/KheperaArena-v0`` through
Gymnasium's vector API only: each generation, every candidate lives ``--episodes`` episodes
side by side in one ``gym.make_vec(..., vectorization_mode="vector_entry_point")`` env of
``popsize x episodes`` robots (episode e of every candidate from the same seed: common random
numbers), its fitness the mean return (the paper's 500 - t on reaching the target, 0 on a
crash or a timeout).  Two policies:

``linear``    wheel speeds ``tanh(W [inputs, 1])``, W 2 x 5, computed here in NumPy from the
              observations: motor actions through ``step(actions)``;
``reactive``  the paper's reactive network (37 genes), run by the env itself on its lanes
              (``controller="reactive"``, the genomes through ``reset(options=...)``,
              ``step(None)``).

The best mean of CMA-ES is then re-evaluated on fresh seeds.
"""

from __future__ import annotations

import argparse
import time

import cma
import gymnasium as gym
import numpy as np

import anticipate.envs  # noqa: F401  (registers the environment)
from anticipate import controllers

N_LINEAR = 2 * 5


def returns(env, thetas: np.ndarray, episodes: int, seed: int, policy: str) -> np.ndarray:
    """Each candidate's return in each of ``episodes`` first episodes, [candidate, episode]
    (robot c * episodes + e is candidate c in episode e, seeded ``seed + e``)."""
    n_cand = len(thetas)
    n = n_cand * episodes
    seeds = [seed + e for _ in range(n_cand) for e in range(episodes)]
    per_robot = np.repeat(thetas, episodes, axis=0)
    options = {"genomes": per_robot} if policy == "reactive" else None
    obs, _ = env.reset(seed=seeds, options=options)
    W = per_robot.reshape(n, 2, 5) if policy == "linear" else None
    total, running = np.zeros(n), np.ones(n, dtype=bool)
    while running.any():
        if W is None:
            actions = None
        else:
            x = np.concatenate([obs, np.ones((n, 1), np.float32)], axis=1)
            actions = np.tanh(np.einsum("nij,nj->ni", W, x)).astype(np.float32)
        obs, reward, terminated, truncated, _ = env.step(actions)
        total += np.where(running, reward, 0.0)
        running &= ~(terminated | truncated)
    return total.reshape(n_cand, episodes)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--policy", choices=("linear", "reactive"), default="linear")
    p.add_argument("--generations", type=int, default=40)
    p.add_argument("--popsize", type=int, default=16)
    p.add_argument("--episodes", type=int, default=16, help="episodes a candidate, a generation")
    p.add_argument("--final-episodes", type=int, default=256,
                   help="fresh episodes that judge CMA-ES's final mean")
    p.add_argument("--sigma", type=float, default=None,
                   help="CMA-ES's initial step size (default: 0.5 linear, 2 reactive: the "
                        "sigmoid network needs larger weights to move at all)")
    p.add_argument("--seed", type=int, default=1)
    args = p.parse_args(argv)
    for name in ("generations", "popsize", "episodes", "final_episodes"):
        if getattr(args, name) < 1:
            p.error(f"--{name.replace('_', '-')} must be >= 1, got {getattr(args, name)}")

    sigma = args.sigma if args.sigma is not None else 0.5 if args.policy == "linear" else 2.0
    dim = N_LINEAR if args.policy == "linear" else controllers.get("reactive").n_genes
    extra = {"controller": "reactive"} if args.policy == "reactive" else {}
    env = gym.make_vec(anticipate.envs.ENV_ID, num_envs=args.popsize * args.episodes,
                       vectorization_mode="vector_entry_point", **extra)
    es = cma.CMAEvolutionStrategy(np.zeros(dim), sigma,
                                  {"popsize": args.popsize, "seed": args.seed, "verbose": -9})
    t0 = time.perf_counter()
    for g in range(args.generations):
        X = np.array(es.ask())
        fit = returns(env, X, args.episodes, seed=10_000 * (args.seed + 1) + g * args.episodes,
                      policy=args.policy).mean(axis=1)
        es.tell(list(X), list(-fit))  # CMA-ES minimises
        print(f"generation {g}: best {fit.max():6.1f}  mean {fit.mean():6.1f}", flush=True)
    env.close()

    # the final mean on fresh seeds, in batches of the generation's env size
    best = np.asarray(es.result.xfavorite)
    k = args.final_episodes
    judge = gym.make_vec(anticipate.envs.ENV_ID, num_envs=k,
                         vectorization_mode="vector_entry_point", **extra)
    final = returns(judge, best[None, :], k, seed=2**30, policy=args.policy)[0]
    judge.close()
    print(f"final: mean return {final.mean():.1f} over {k} fresh episodes, the target reached "
          f"in {int((final > 0).sum())} ({args.policy} policy, {args.generations} generations, "
          f"{time.perf_counter() - t0:.1f} s)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
