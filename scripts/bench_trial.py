#!/usr/bin/env python3
"""A first-rung calibration trial's wall time against its robot-steps at the bench's rate.

    python scripts/bench_trial.py [--calibration paper] [--out runs/bench_trial]

A racing search starts every trial small (the paper calibration: 5 runs per architecture),
so a trial's fixed costs (worker start, kernel load, tables) must not dominate it.  This
runs the yardstick and ``anticipate bench --json`` (the kernel's rate per architecture),
then the calibration's first-rung trial alone (its file with one trial of one rung, the
reference's defaults, no confirmation: ``anticipate calibrate``, kernels compiled first and
not timed), then the bench and the yardstick again.  It prints the trial's wall time, its
evolutions' robot-steps (each job's ``timing.csv``; the long lives and scenarios add about
1 % more), the time those steps take at the bench's rate, and the ratio of the two: 1 is a
trial that costs no more than its kernel work.  The machines are noisy: compare the ratios
of one sitting.
"""

from __future__ import annotations

import argparse
import csv
import json
import re
import shutil
import statistics
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
CLI = [sys.executable, "-m", "anticipate.cli"]


def _json_lines(cmd: list[str]) -> list[dict]:
    out = subprocess.run(cmd, capture_output=True, text=True, check=True).stdout
    return [json.loads(line) for line in out.splitlines() if line.startswith("{")]


def first_rung_file(text: str) -> str:
    """The calibration file's text with one trial of its first rung, and no reference,
    budget or confirmation (nor the extended-life target, which the top rung measures): its
    first trial as a search would start it."""
    drop = ("rungs", "promote", "budget", "top_rung_extended_epochs", "reference", "trials",
            "confirm_runs")
    lines = [line for line in text.splitlines()
             if not re.match(rf"^({'|'.join(drop)})\s*=", line)
             and not re.match(r'^"\w+\.extended_', line)]  # measured at the top rung only
    return "\n".join(["trials = 1", "confirm_runs = 0", *lines]) + "\n"


def robot_steps(out: Path) -> dict[str, int]:
    """The robot-steps of every evolution under ``out/jobs``, by architecture."""
    steps: dict[str, int] = {}
    for t in sorted(out.glob("jobs/*/*/seed*/timing.csv")):
        arch = t.parent.parent.name
        with t.open(newline="") as fh:
            steps[arch] = steps.get(arch, 0) + sum(int(r["robot_steps"])
                                                  for r in csv.DictReader(fh))
    return steps


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--calibration", default="paper", help="a calibration file or name")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--out", type=Path, default=ROOT / "runs" / "bench_trial")
    ap.add_argument("--yardstick", type=Path, default=ROOT / "scripts" / "yardstick.py")
    args = ap.parse_args()
    from anticipate.calibration.spec import calibration_path, load_calibration

    src = calibration_path(args.calibration)
    args.out.mkdir(parents=True, exist_ok=True)
    f = args.out / "first-rung.toml"
    f.write_text(first_rung_file(src.read_text()))
    cal = load_calibration(f)
    archs = ",".join(cal.study.archs)
    subprocess.run([*CLI, "compile", "--archs", archs], check=True, capture_output=True)
    ystick = [sys.executable, str(args.yardstick)]
    def bench() -> dict[str, float]:
        return {a: _json_lines([*CLI, "bench", "--arch", a, "--json"])[-1]["robot_steps_per_s"]
                for a in cal.study.archs}

    y0 = _json_lines(ystick)[-1]["yardstick_robot_steps_per_s"]
    b0 = bench()
    d = args.out / "trial"
    shutil.rmtree(d, ignore_errors=True)
    t0 = time.perf_counter()
    subprocess.run([*CLI, "calibrate", str(f), "--out", str(d), "--quiet", "--workers",
                    str(args.workers)], check=True, capture_output=True)
    wall = time.perf_counter() - t0
    b1 = bench()
    y1 = _json_lines(ystick)[-1]["yardstick_robot_steps_per_s"]
    steps = robot_steps(d)
    rate = {a: statistics.mean((b0[a], b1[a])) for a in steps}
    at_bench = sum(steps[a] / rate[a] for a in steps)
    print(f"yardstick {y0 / 1e6:.2f}, {y1 / 1e6:.2f} M robot-steps/s; bench "
          + ", ".join(f"{a} {rate[a] / 1e6:.1f} M/s" for a in steps))
    print(f"first-rung trial ({cal.study.runs} runs x {len(steps)} archs): wall {wall:.1f} s; "
          f"evolutions {sum(steps.values()) / 1e6:.0f} M robot-steps = {at_bench:.1f} s at the "
          f"bench's rate; wall / that = {wall / at_bench:.2f}")
    print(json.dumps({"yardstick": [y0, y1], "bench": {a: [b0[a], b1[a]] for a in steps},
                      "wall_s": wall, "robot_steps": steps, "at_bench_s": at_bench}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
