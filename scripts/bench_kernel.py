#!/usr/bin/env python3
"""Kernel throughput on one core, for A/B comparisons of kernel changes.

    python scripts/bench_kernel.py [--arch aaa] [--threads 1] [--repeats 5]
                                   [--precision float32] [--lives 4000] [--variant auto]

Times ``kernel.throughput`` (what ``anticipate bench`` times: one 500-step epoch per random
genome, learning and noise on) and prints the best and median robot-steps/s over the repeats,
by wall clock and by process CPU time (the CPU-time rate is steadier on a shared machine; with
--threads 1 both measure one core).  ``--variant full|lanes`` forces the all-lanes or the
narrow kernel (``kernel.compiled_kernel``).  Not a yardstick ratio: for that use
scripts/bench.py.
"""

from __future__ import annotations

import argparse

import numpy as np
from _machine import cpu_model  # scripts/_machine.py, beside this script

from anticipate import controllers, kernel
from anticipate.config import ControllerConfig


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--arch", default="aaa")
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--precision", default="float32", choices=("float32", "float64"))
    ap.add_argument("--lives", type=int, default=4000)
    ap.add_argument("--variant", default="auto", choices=("auto", "full", "lanes"))
    a = ap.parse_args()
    ctrl = controllers.get(a.arch)
    params = kernel.KernelParams(noise_sigma=0.03,
                                   learning_rate=ControllerConfig(arch=ctrl.name).learning_rate,
                                   precision=a.precision)
    genomes = np.random.default_rng(0).uniform(-1, 1, (a.lives, ctrl.n_genes))
    full = {"auto": None, "full": True, "lanes": False}[a.variant]
    _, wall, cpu = kernel.throughput(ctrl, genomes, params, a.repeats, a.threads, full)
    print(f"{a.arch} {a.precision} variant={a.variant} threads={a.threads} on {cpu_model()}: "
          "wall best "
          f"{max(wall) / 1e6:.2f} median {np.median(wall) / 1e6:.2f}, "
          f"cpu best {max(cpu) / 1e6:.2f} median {np.median(cpu) / 1e6:.2f} M robot-steps/s")


if __name__ == "__main__":
    main()
