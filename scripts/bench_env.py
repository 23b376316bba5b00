#!/usr/bin/env python3
"""Env-steps per second of the native vector env against Gymnasium's SyncVectorEnv, same run.

    python scripts/bench_env.py [--num-envs 1024] [--seconds 3] [--rounds 3] [--threads 1,0]
                                [--yardstick scripts/yardstick.py]

Both step ``anticipate/KheperaArena-v0`` with random actions (uniform in [-1, 1], drawn in
the timed loop) at the same N: ``gym.make_vec(..., vectorization_mode="vector_entry_point")``
(:class:`anticipate.envs.KheperaArenaVectorEnv`, once per ``--threads`` value: 1 is its
default, 0 every core) and ``vectorization_mode="sync"`` (N single envs).  Rounds alternate
them (the machine is shared and noisy); the yardstick (``scripts/yardstick.py``, never
modified) runs before and after.  The native variant is
compiled first in a child process (code loaded from numba's cache runs faster than code
compiled in the process that runs it, see ``kernel.build._compile_in_child``).  Prints a
table and one JSON line with the medians, their ratio and the CPU model.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
from _machine import cpu_model  # scripts/_machine.py, beside this script

ROOT = Path(__file__).resolve().parents[1]
ENV_ID = "anticipate/KheperaArena-v0"


def yardstick(path: Path) -> float | None:
    if not path.exists():
        return None
    out = subprocess.run([sys.executable, str(path)], capture_output=True, text=True, check=True)
    return float(json.loads(out.stdout.strip().splitlines()[-1])["yardstick_robot_steps_per_s"])


def warm(threads: int) -> None:
    """Compile the native variant in a child process (it writes numba's cache)."""
    code = ("import gymnasium as gym, anticipate.envs\n"
            f"e = gym.make_vec({ENV_ID!r}, num_envs=64, vectorization_mode='vector_entry_point',"
            f" threads={threads})\n"
            "e.reset(seed=0); e.step(e.action_space.sample())\n")
    subprocess.run([sys.executable, "-c", code], check=True)


def rate(env, n: int, seconds: float, seed: int) -> float:
    """Env-steps per second over at least ``seconds`` of random actions."""
    rng = np.random.default_rng(seed)
    env.reset(seed=seed)
    env.step(rng.uniform(-1.0, 1.0, (n, 2)).astype(np.float32))
    steps, t0 = 0, time.perf_counter()
    while True:
        env.step(rng.uniform(-1.0, 1.0, (n, 2)).astype(np.float32))
        steps += 1
        dt = time.perf_counter() - t0
        if dt >= seconds and steps >= 3:
            return n * steps / dt


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--num-envs", type=int, default=1024)
    ap.add_argument("--seconds", type=float, default=3.0, help="timed seconds a round and env")
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--threads", default="1,0",
                    help="threads of the native env, comma-separated (0: every core)")
    ap.add_argument("--yardstick", type=Path, default=ROOT / "scripts" / "yardstick.py")
    a = ap.parse_args()
    try:
        threads = [int(t) for t in a.threads.split(",")]
    except ValueError:
        threads = [-1]
    if a.num_envs < 1 or a.rounds < 1 or a.seconds <= 0 or min(threads) < 0:
        print("bench_env: --num-envs and --rounds must be >= 1, --threads >= 0, --seconds > 0",
              file=sys.stderr)
        sys.exit(2)
    os.environ.setdefault("NUMBA_CACHE_DIR", str(ROOT / ".numba_cache"))
    warm(threads[0])
    import gymnasium as gym

    import anticipate.envs  # noqa: F401  (registers the environment)

    y0 = yardstick(a.yardstick)
    envs = {}
    for t in threads:
        env = gym.make_vec(ENV_ID, num_envs=a.num_envs, vectorization_mode="vector_entry_point",
                           threads=t)
        envs[f"native_{env.unwrapped.threads}t"] = env
    envs["sync"] = gym.make_vec(ENV_ID, num_envs=a.num_envs, vectorization_mode="sync")
    rates: dict[str, list[float]] = {name: [] for name in envs}
    for r in range(a.rounds):
        for name, env in envs.items():
            rates[name].append(rate(env, a.num_envs, a.seconds, seed=r))
            print(f"round {r}: {name:10s} {rates[name][-1]:14,.0f} env-steps/s", flush=True)
    y1 = yardstick(a.yardstick)
    med = {k: statistics.median(v) for k, v in rates.items()}
    ys = [y for y in (y0, y1) if y is not None]
    result: dict = {"num_envs": a.num_envs, "cpu": cpu_model(),
                    "cores": len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity")
                    else None}
    for name, v in rates.items():
        result[f"{name}_env_steps_per_s"] = round(med[name])
        result[f"{name}_rounds"] = [round(x) for x in v]
        if name != "sync":
            result[f"{name}_over_sync"] = round(med[name] / med["sync"], 1)
            if ys:
                result[f"{name}_over_yardstick"] = round(med[name] / statistics.mean(ys), 3)
    result["yardstick_robot_steps_per_s"] = [round(y) for y in ys]
    print("  ".join(f"{k} {v:,.0f}" for k, v in med.items())
          + f"  yardstick {result['yardstick_robot_steps_per_s']}  ({result['cpu']})")
    print(json.dumps(result))
    for env in envs.values():
        env.close()


if __name__ == "__main__":
    main()
