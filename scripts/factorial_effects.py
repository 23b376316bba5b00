"""Main effects and interactions of a two-level factorial study, from its results.csv.

    python scripts/factorial_effects.py runs/interactions [--arch aaa] [--out FILE.csv]

Each grid key of the study must take exactly two values (its first, as the file lists it, is
the low level -1, the second the high level +1).  For each architecture and each effect (each
key alone, then every pair, then all three...), two quantities per cell:

* ``crash_free``: the fraction of runs with no crash;
* ``log_crashes``: the mean of ln(1 + crashes), on which additive effects multiply the crash
  counts (an effect of -0.69 halves them).

An effect is the classical factorial contrast: the mean of the cells at its sign +1 minus the
mean at -1 (for an interaction, the sign is the product of its keys' levels), so a main effect
is the change the key makes averaged over the other keys, and an interaction is how far two
keys' effects fail to add up.  Its 95 % CI is a percentile bootstrap over runs, resampled
within each cell (10,000 resamples, a fixed seed).  An architecture whose rows are equal
across a key (auto-teaching under AAA's step: it does not read it) has that key left out.
"""

from __future__ import annotations

import argparse
import csv
import itertools
import math
import sys
from pathlib import Path

import numpy as np

RESAMPLES = 10_000
SEED = 20041217


def read(out: Path) -> tuple[list[str], list[dict[str, str]]]:
    import json

    with open(out / "results.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    keys = json.loads((out / "cells.json").read_text())["grid_keys"]
    return keys, rows


def effects(keys: list[str], rows: list[dict[str, str]], arch: str) -> list[dict]:
    mine = [r for r in rows if r["arch"] == arch]
    levels = {k: list(dict.fromkeys(r[k] for r in rows)) for k in keys}
    for k, v in levels.items():
        if len(v) != 2:
            raise SystemExit(f"error: {k} takes {len(v)} values; a two-level factorial needs 2")
    # keys this architecture's rows do not depend on (equal crashes in both levels, seed by seed)
    def signature(k: str, level: str) -> list:
        return sorted((tuple(r[j] for j in keys if j != k), r["seed"], r["crashes"])
                      for r in mine if r[k] == level)

    live = [k for k in keys if signature(k, levels[k][0]) != signature(k, levels[k][1])]
    cells: dict[tuple[int, ...], np.ndarray] = {}
    for combo in itertools.product((-1, 1), repeat=len(live)):
        want = {k: levels[k][(s + 1) // 2] for k, s in zip(live, combo, strict=True)}
        dead = {k: levels[k][0] for k in keys if k not in live}
        c = [float(r["crashes"]) for r in mine
             if all(r[k] == v for k, v in {**want, **dead}.items())]
        cells[combo] = np.array(c)
    rng = np.random.default_rng(SEED)
    boot = {combo: rng.integers(0, len(c), size=(RESAMPLES, len(c))) for combo, c in cells.items()}
    out = []
    for order in range(1, len(live) + 1):
        for idx in itertools.combinations(range(len(live)), order):
            name = " × ".join(live[i] for i in idx)
            for q in ("crash_free", "log_crashes"):
                est, draws = 0.0, np.zeros(RESAMPLES)
                for combo, c in cells.items():
                    sign = math.prod(combo[i] for i in idx)
                    v = (c == 0) if q == "crash_free" else np.log1p(c)
                    est += sign * v.mean()
                    draws += sign * v[boot[combo]].mean(axis=1)
                half = len(cells) / 2
                lo, hi = np.percentile(draws / half, [2.5, 97.5])
                out.append({"arch": arch, "effect": name, "order": order, "quantity": q,
                            "estimate": est / half, "lo": float(lo), "hi": float(hi),
                            "runs_per_cell": min(len(c) for c in cells.values())})
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("study", type=Path, help="a finished study directory (results.csv)")
    ap.add_argument("--arch", action="append", help="architectures (default: all)")
    ap.add_argument("--out", type=Path, help="write the effects as CSV here")
    args = ap.parse_args(argv)
    keys, rows = read(args.study)
    archs = args.arch or sorted({r["arch"] for r in rows})
    table = [e for a in archs for e in effects(keys, rows, a)]
    cols = ["arch", "effect", "order", "quantity", "estimate", "lo", "hi", "runs_per_cell"]
    if args.out:
        with open(args.out, "w", newline="") as f:
            w = csv.DictWriter(f, cols, lineterminator="\n")
            w.writeheader()
            w.writerows({**e, **{k: f"{e[k]:.4f}" for k in ("estimate", "lo", "hi")}}
                        for e in table)
    print("| arch | effect | quantity | estimate [95 % CI] | |")
    print("|---|---|---|---:|---|")
    for e in table:
        sure = "clear" if e["lo"] > 0 or e["hi"] < 0 else ""
        print(f"| {e['arch']} | {e['effect']} | {e['quantity']} | {e['estimate']:+.3f} "
              f"[{e['lo']:+.3f}, {e['hi']:+.3f}] | {sure} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
