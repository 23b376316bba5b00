#!/usr/bin/env python3
"""A fingerprint of the kernel's bits: a hash of every output of ``run_lives`` for each
architecture (both lane modes) and each task, on fixed genomes, keys and colours.

    python scripts/kernel_fingerprint.py [--out FILE.json] [--compare FILE.json]

Run it before and after a change that must keep the bits (a refactor, a faster loop): equal
fingerprints mean every outcome, step, fitness, error, weight norm, final weight and traced
step of these lives is bit-identical.  ``--compare`` exits 1 naming the variants that moved.
Learning is on (each architecture's config rate), noise on, 40 lives of 4 epochs (2 dark,
2 white), one epoch traced.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import sys
from pathlib import Path

import numpy as np

from anticipate import controllers, kernel, tasks
from anticipate.config import ControllerConfig

N_LIVES, N_EPOCHS = 40, 4


def fingerprint() -> dict[str, str]:
    out = {}
    rng = np.random.default_rng(7)
    colours = np.zeros((N_LIVES, N_EPOCHS), np.int8)
    colours[:, N_EPOCHS // 2:] = 1
    keys = np.arange(N_LIVES, dtype=np.uint64) + 11
    for arch, ctrl in controllers.REGISTRY.items():
        genomes = rng.uniform(-3, 3, (N_LIVES, ctrl.n_genes))
        rate = ControllerConfig(arch=arch).learning_rate
        for task in tasks.names():
            for full in ((True, False) if task == "target" else (True,)):
                params = kernel.KernelParams(learning_rate=rate, task=task)
                lives = kernel.run_lives(ctrl, genomes, colours, keys, keys + 1000, params,
                                         announce=False, full=full, trace=[(0, 1)])
                h = hashlib.sha256()
                for a in (lives.outcome, lives.step, lives.fitness, lives.error,
                          lives.weight_norm, lives.final_weights, np.nan_to_num(lives.traces)):
                    h.update(np.ascontiguousarray(a).tobytes())
                out[f"{arch}/{task}/{'all-lanes' if full else 'narrow-lanes'}"] = \
                    h.hexdigest()[:16]
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", type=Path, help="write the fingerprint here (JSON)")
    ap.add_argument("--compare", type=Path, help="a fingerprint to compare with")
    a = ap.parse_args()
    fp = fingerprint()
    text = json.dumps(fp, indent=1) + "\n"
    if a.out:
        a.out.write_text(text)
    else:
        print(text, end="")
    if a.compare:
        ref = json.loads(a.compare.read_text())
        moved = sorted(k for k in ref.keys() & fp.keys() if ref[k] != fp[k])
        print(f"{len(ref.keys() & fp.keys()) - len(moved)} variants bit-identical, "
              f"{len(moved)} moved{': ' + ', '.join(moved) if moved else ''}", file=sys.stderr)
        return 1 if moved else 0
    return 0


if __name__ == "__main__":
    sys.exit(main())
