#!/usr/bin/env python3
"""Numerical safety of online learning: a huge learning rate and genomes at the bounds.

    python scripts/numerics_check.py [--epochs 10000] [--lives 16] [--steps 500]
                                     [--lr 1e6] [--segment 1000] [--archs aaa,autoteaching]

For each learning architecture and each kind of genome (every gene at +-bound with random
signs; uniform in [-bound, bound]) it lives ``--lives`` lives of ``--epochs`` epochs with
learning rate ``--lr``, the wall colour alternating every 10 epochs, in segments of
``--segment`` epochs (the kernel's resumable form, ``epoch0``).  The first and last epoch of
every segment are traced step by step.  It checks, and prints:

- every weight finite after every segment, and the largest ``|weight|``;
- the motor outputs of every traced step in [0, 1] (min and max printed);
- the sensor inputs in [0, 1] and the learning error finite;
- the AAA model's sensor predictions in [0, 1]: at the first step of a segment's first epoch
  the weights are still those the previous segment ended with (no learning happens on an
  epoch's first step), so a numpy forward pass with them reproduces the kernel's motor
  outputs, and gives the predictions the kernel made;
- that no numpy floating-point warning (overflow, invalid, divide) happens on the numpy side
  (``np.errstate(all="raise")``; the compiled kernel uses the clamped sigmoid of
  :mod:`anticipate.sim._math`).

Exit status 1 if any check fails.  ``tests/test_numerics.py`` runs :func:`check` at a small
size; this script runs the issue's full 10,000 epochs.
"""

from __future__ import annotations

import argparse
import sys
import time
import warnings

import numpy as np

from anticipate import controllers, kernel
from anticipate.sim.rng import life_keys

EXP_CLAMP = 60.0
#: how far the kernel's motor outputs may be from this float64 forward pass: float32
#: rounding of sums of weights up to ~1e8 times inputs, and the float32 sigmoid (2e-6)
MOTOR_TOLERANCE = {"float32": 1e-5, "float64": 1e-9}


def stable_sigmoid(v: np.ndarray) -> np.ndarray:
    """The kernel's sigmoid in numpy: the argument clamped to [-60, 60] (no overflow)."""
    return 1.0 / (1.0 + np.exp(-np.clip(v, -EXP_CLAMP, EXP_CLAMP)))


def forward(arch: str, genome: np.ndarray, s: np.ndarray) -> tuple[np.ndarray, np.ndarray | None]:
    """Motor outputs (and, for AAA, the predicted inputs) of a genome on inputs ``s``, with the
    stable sigmoid (the controllers' own numpy references use an unclamped ``np.exp``)."""
    m = controllers.get(arch).matrices(genome)
    if arch == "autoteaching":
        return stable_sigmoid(m["Wa"] @ np.append(s, 1.0)), None
    h = stable_sigmoid(m["W1"] @ np.append(s, 1.0))
    a = stable_sigmoid(m["W2"] @ np.append(h, 1.0))
    z = stable_sigmoid(m["W3"] @ np.concatenate([h, a, [1.0]]))
    p = stable_sigmoid(m["W5"] @ np.append(z, 1.0))
    return a, p


def genomes_of(kind: str, n: int, n_genes: int, bound: float, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    if kind == "bounds":
        return bound * rng.choice([-1.0, 1.0], size=(n, n_genes))
    if kind == "uniform":
        return rng.uniform(-bound, bound, size=(n, n_genes))
    raise ValueError(kind)


def check(arch: str, kind: str, *, epochs: int, lives: int, epoch_steps: int = 500,
          lr: float = 1e6, segment: int = 1000, bound: float = 10.0, seed: int = 0,
          precision: str = "float32") -> dict:
    """Run the lives; return what was measured and a list of failed checks (``failures``)."""
    ctrl = controllers.get(arch)
    params = kernel.KernelParams(epoch_steps=epoch_steps, learning_rate=lr, precision=precision)
    weights = genomes_of(kind, lives, ctrl.n_genes, bound, seed)
    schedule = (np.arange(epochs) // 10 % 2).astype(np.int8)  # dark 10, white 10, ...
    starts, noise = life_keys((seed, 1), lives), life_keys((seed, 2), lives)
    ix = {f: kernel.TRACE_FIELDS.index(f) for f in ("in0", "out0", "error", "weight_norm")}
    out = dict(arch=arch, kind=kind, epochs=epochs, lives=lives, lr=lr, max_abs_weight=0.0,
               min_motor=1.0, max_motor=0.0, min_prediction=1.0, max_prediction=0.0,
               max_error=0.0, max_motor_mismatch=0.0, crashes=0, targets=0, failures=[])
    fail = out["failures"]
    done = 0
    while done < epochs:
        stop = min(epochs, done + segment)
        n_ep = stop - done
        trace = [(i, 0) for i in range(lives)]
        trace += [(i, n_ep - 1) for i in range(lives)] if n_ep > 1 else []
        with np.errstate(all="raise"), warnings.catch_warnings():
            warnings.simplefilter("error")
            colours = np.broadcast_to(schedule[done:stop], (lives, n_ep))
            res = kernel.run_lives(ctrl, weights, colours, starts, noise, params, trace=trace,
                                     epoch0=done, announce=False)
            tr = res.traces
            ok = np.isfinite(tr[:, :, ix["out0"]])  # rows past an epoch's end are NaN
            motors = tr[:, :, ix["out0"]:ix["out0"] + 2][ok]
            inputs = tr[:, :, ix["in0"]:ix["in0"] + 4][ok]
            errors = tr[:, :, ix["error"]][ok]
            if not np.all(np.isfinite(res.final_weights)):
                fail.append(f"non-finite weights after epoch {stop}")
            if not (np.all(np.isfinite(res.weight_norm)) and np.all(np.isfinite(res.error))):
                fail.append(f"non-finite weight norm or error before epoch {stop}")
            if not np.all((motors >= 0.0) & (motors <= 1.0)):
                fail.append(f"motor output outside [0, 1] before epoch {stop}")
            if not np.all((inputs >= 0.0) & (inputs <= 1.0)):
                fail.append(f"sensor input outside [0, 1] before epoch {stop}")
            if not np.all(np.isfinite(errors)):
                fail.append(f"non-finite learning error before epoch {stop}")
            # the first step of the segment's first epoch acts with the incoming weights
            for i in range(lives):
                a, p = forward(arch, weights[i], tr[i, 0, ix["in0"]:ix["in0"] + 4])
                kernel_motors = tr[i, 0, ix["out0"]:ix["out0"] + 2]
                out["max_motor_mismatch"] = max(out["max_motor_mismatch"],
                                                float(np.abs(a - kernel_motors).max()))
                if p is not None:
                    if not np.all((p >= 0.0) & (p <= 1.0)):
                        fail.append(f"sensor prediction outside [0, 1] at epoch {done}")
                    out["min_prediction"] = min(out["min_prediction"], float(p.min()))
                    out["max_prediction"] = max(out["max_prediction"], float(p.max()))
            out["max_abs_weight"] = max(out["max_abs_weight"],
                                        float(np.abs(res.final_weights).max()))
            out["min_motor"] = min(out["min_motor"], float(motors.min()))
            out["max_motor"] = max(out["max_motor"], float(motors.max()))
            out["max_error"] = max(out["max_error"], float(errors.max()))
            out["crashes"] += int((res.outcome == kernel.CRASH).sum())
            out["targets"] += int((res.outcome == kernel.TARGET).sum())
        weights = res.final_weights
        done = stop
    if out["max_motor_mismatch"] > MOTOR_TOLERANCE[precision]:
        fail.append("numpy forward pass differs from the kernel by "
                    f"{out['max_motor_mismatch']:.3g}")
    if arch != "aaa":
        out["min_prediction"] = out["max_prediction"] = float("nan")
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--epochs", type=int, default=10_000)
    ap.add_argument("--lives", type=int, default=16)
    ap.add_argument("--steps", type=int, default=500, help="steps per epoch")
    ap.add_argument("--lr", type=float, default=1e6)
    ap.add_argument("--segment", type=int, default=1000)
    ap.add_argument("--archs", default="aaa,autoteaching")
    args = ap.parse_args()
    bad = 0
    print(f"{'arch':12s} {'genomes':8s} {'epochs':>6s} {'lives':>5s} {'lr':>7s} {'max|w|':>10s} "
          f"{'motor min':>10s} {'motor max':>10s} {'pred min':>10s} {'pred max':>10s} "
          f"{'max err':>8s} {'crashes':>8s} {'targets':>7s} {'s':>6s}  checks")
    for arch in args.archs.split(","):
        for kind in ("bounds", "uniform"):
            t0 = time.perf_counter()
            r = check(arch, kind, epochs=args.epochs, lives=args.lives, epoch_steps=args.steps,
                      lr=args.lr, segment=args.segment)
            bad += bool(r["failures"])
            print(f"{arch:12s} {kind:8s} {r['epochs']:6d} {r['lives']:5d} {r['lr']:7.0e} "
                  f"{r['max_abs_weight']:10.4g} {r['min_motor']:10.4g} {r['max_motor']:10.4g} "
                  f"{r['min_prediction']:10.4g} {r['max_prediction']:10.4g} {r['max_error']:8.4f} "
                  f"{r['crashes']:8d} {r['targets']:7d} {time.perf_counter() - t0:6.1f}  "
                  + ("ok" if not r["failures"] else "; ".join(r["failures"][:3])), flush=True)
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
