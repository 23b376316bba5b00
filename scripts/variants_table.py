#!/usr/bin/env python3
"""The long-life table of several `anticipate reproduce` directories side by side.

    python scripts/variants_table.py runs/paper runs/variants [--against aaa]

Per architecture (in the order met): crashes per champion in the long life (learning on),
as `summary.md` gives them, the same lives with learning frozen where the architecture
learns, the median crashes after an epoch's first steps (start crashes excluded), the
on-line best fitness at the end of evolution (mean over runs of the last tenth of the
generations, as summary.md), and a two-sided Mann-Whitney U test of its
crashes against those of ``--against``.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from anticipate import files, kernel
from anticipate.protocol import stats


def _crashes(npz: Path) -> np.ndarray:
    t = files.load_npz(npz, ("outcome",), "long life")
    return (t["outcome"] == kernel.CRASH).sum(axis=1)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("dirs", nargs="+", type=Path, help="reproduce output directories")
    ap.add_argument("--against", default="aaa", help="the architecture every test compares to")
    ap.add_argument("--start-steps", type=int, default=5,
                    help="crashes within this many first steps are start crashes")
    a = ap.parse_args()
    crashes, late, frozen, online = {}, {}, {}, {}
    for d in a.dirs:
        for npz in sorted((d / "longlife").glob("*.npz")):
            arch = npz.stem
            t = files.load_npz(npz, ("outcome", "step"), "long life")
            crash = t["outcome"] == kernel.CRASH
            crashes[arch] = crash.sum(axis=1)
            late[arch] = (crash & (t["step"] > a.start_steps)).sum(axis=1)
            if (d / "frozen" / f"{arch}.npz").exists():
                frozen[arch] = _crashes(d / "frozen" / f"{arch}.npz")
            # as summary.md: the best fitness of the last tenth of the generations, mean of runs
            best = [np.asarray(files.read_csv(g / "generations.csv")["best"], dtype=float)
                    for g in sorted((d / "evolve" / arch).glob("seed*"))]
            online[arch] = (float(np.mean([b[-max(1, len(b) // 10):].mean() for b in best]))
                            if best else float("nan"))
    print("| architecture | runs | mean | median | min | max | no crash | median after "
          f"step {a.start_steps} | frozen: median | on-line best | vs {a.against}: U, p |")
    print("|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---|")
    for arch, c in crashes.items():
        r = stats.architecture_table({arch: c})[0]
        test = "—"
        if arch != a.against and a.against in crashes:
            u, p = stats.mann_whitney(c, crashes[a.against])
            test = f"{u:g}, {p:.3f}"
        fz = f"{float(np.median(frozen[arch])):g}" if arch in frozen else "—"
        print(f"| {arch} | {r['n_runs']} | {r['mean']:.1f} | {r['median']:g} | {r['min']:g} | "
              f"{r['max']:g} | {r['crash_free_runs']} of {r['n_runs']} | "
              f"{float(np.median(late[arch])):g} | {fz} | {online[arch]:.0f} | {test} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
