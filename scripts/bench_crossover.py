#!/usr/bin/env python3
"""The narrow kernel against the all-lanes kernel by unit size: where ``FULL_MIN_LIVES`` goes.

    python scripts/bench_crossover.py [--arch aaa] [--lives 64,128,240,480] [--epochs 10]

One thread, random genomes (uniform in [-1, 1]), learning at the architecture's default rate,
walls alternating by epoch; each unit size runs in both lane modes (``run_lives(full=...)``),
best of 3 by process CPU time, in M robot-steps/s.  A unit of at least
``kernel.FULL_MIN_LIVES`` lives runs all lanes.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from _machine import cpu_model  # scripts/_machine.py, beside this script

from anticipate import controllers, kernel
from anticipate.config import ControllerConfig
from anticipate.sim.rng import life_keys


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--arch", default="aaa")
    ap.add_argument("--lives", default="64,128,240,480")
    ap.add_argument("--epochs", type=int, default=10)
    a = ap.parse_args()
    ctrl = controllers.get(a.arch)
    params = kernel.KernelParams(learning_rate=ControllerConfig(arch=ctrl.name).learning_rate)
    colours = np.resize(np.array([0, 1], np.int8), a.epochs)
    print(f"{a.arch} on {cpu_model()}, one thread, FULL_MIN_LIVES = {kernel.FULL_MIN_LIVES}")
    for n in (int(x) for x in a.lives.split(",")):
        genomes = np.random.default_rng(n).uniform(-1, 1, (n, ctrl.n_genes))
        rates = []
        for full in (False, True):
            best = 0.0
            for rep in range(3):
                c0 = time.process_time()
                res = kernel.run_lives(ctrl, genomes, colours, life_keys((n, rep), n),
                                       life_keys((n, rep, 1), n), params, threads=1, full=full)
                best = max(best, res.robot_steps / (time.process_time() - c0))
            rates.append(best / 1e6)
        print(f"{n:5d} lives: narrow {rates[0]:6.2f}, all lanes {rates[1]:6.2f} M robot-steps/s")


if __name__ == "__main__":
    main()
