#!/usr/bin/env python3
"""A study's throughput against the kernel's own, in one sitting.

    python scripts/bench_study.py [--runs 8] [--generations 60] [--long-epochs 200]
                                  [--batches 1,8] [--workers N] [--executor local]
                                  [--out runs/bench_study]

Runs the yardstick and `anticipate bench --arch aaa --json`, then the same AAA-only study (the
paper preset, ``--runs`` seeds of ``--generations`` generations, long lives of
``--long-epochs`` epochs, no frozen control, no extended life) once per ``--batches`` value
(`anticipate study --batch B`, each into a fresh directory, kernels compiled first and not
timed), then the bench and the yardstick again.  It prints each study's timing.json (the
total rate and each phase's rate per worker) as a ratio to the mean of the two bench rates.
The machines are noisy: compare the ratios of one sitting.
"""

from __future__ import annotations

import argparse
import json
import shutil
import statistics
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
CLI = [sys.executable, "-m", "anticipate.cli"]

STUDY = """\
# AAA alone at the paper's settings, short: the study throughput benchmark
name = "bench-study"
base = "paper"
archs = ["aaa"]
runs = {runs}
long_epochs = {long_epochs}
switch = 10
frozen_control = false
extended_epochs = 0
[set]
"evolution.generations" = {generations}
"""


def _last_json(cmd: list[str]) -> dict:
    out = subprocess.run(cmd, capture_output=True, text=True, check=True).stdout
    return json.loads(out.strip().splitlines()[-1])


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--runs", type=int, default=8)
    ap.add_argument("--generations", type=int, default=60)
    ap.add_argument("--long-epochs", type=int, default=200)
    ap.add_argument("--batches", default="1,8", help="comma-separated --batch values")
    ap.add_argument("--workers", type=int, help="study workers (default: one a core)")
    ap.add_argument("--executor", default="local", help="local or inline (default local)")
    ap.add_argument("--out", type=Path, default=ROOT / "runs" / "bench_study")
    ap.add_argument("--yardstick", type=Path,
                    default=ROOT / "scripts" / "yardstick.py")
    args = ap.parse_args()
    ystick = [sys.executable, str(args.yardstick)]
    bench = [*CLI, "bench", "--arch", "aaa", "--json"]
    subprocess.run([*CLI, "compile", "--archs", "aaa"], check=True, capture_output=True)
    args.out.mkdir(parents=True, exist_ok=True)
    study = args.out / "study.toml"
    study.write_text(STUDY.format(runs=args.runs, generations=args.generations,
                                  long_epochs=args.long_epochs))
    y0 = _last_json(ystick)["yardstick_robot_steps_per_s"]
    b0 = _last_json(bench)["robot_steps_per_s"]
    timings = {}
    for b in (int(x) for x in args.batches.split(",")):
        d = args.out / f"batch{b}"
        shutil.rmtree(d, ignore_errors=True)
        cmd = [*CLI, "study", str(study), "--out", str(d), "--batch", str(b), "--quiet",
               "--executor", args.executor]
        if args.workers:
            cmd += ["--workers", str(args.workers)]
        done = subprocess.run(cmd, capture_output=True, text=True)
        if done.returncode:
            print(done.stderr.strip(), file=sys.stderr)
            return done.returncode
        timings[b] = json.loads((d / "timing.json").read_text())
    b1 = _last_json(bench)["robot_steps_per_s"]
    y1 = _last_json(ystick)["yardstick_robot_steps_per_s"]
    kernel = statistics.mean((b0, b1))
    print(f"yardstick {y0 / 1e6:.2f}, {y1 / 1e6:.2f} M robot-steps/s; bench aaa "
          f"{b0 / 1e6:.2f}, {b1 / 1e6:.2f} M/s (mean {kernel / 1e6:.2f} M/s, "
          f"{kernel / statistics.mean((y0, y1)):.1f}x yardstick)")
    for b, t in timings.items():
        tot = t["total"]
        print(f"--batch {b}: {tot['seconds']:.1f} s, {tot['robot_steps'] / 1e6:.1f} M steps, "
              f"{tot['robot_steps_per_s'] / 1e6:.2f} M/s = "
              f"{tot['robot_steps_per_s'] / kernel:.2f} x bench ({t['workers']} workers)")
        for name, ph in t["phases"].items():
            if ph["robot_steps"]:
                r = ph["robot_steps_per_worker_s"] * t["workers"]
                print(f"  {name:11s} {ph['worker_seconds']:7.1f} worker-s "
                      f"{ph['robot_steps'] / 1e6:8.1f} M steps  x{t['workers']} workers: "
                      f"{r / 1e6:6.2f} M/s = {r / kernel:.2f} x bench")
    print(json.dumps({"yardstick": [y0, y1], "bench_aaa": [b0, b1],
                      "timing": {str(b): t for b, t in timings.items()}}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
