"""A new executor for studies: where a study's jobs run.

The executor here, ``serial``, runs the jobs in this very process, one after another, in the
order given, each compiling what it needs: no worker processes, so a debugger's breakpoint
inside a job is reached, and a traceback points into the job itself.  An executor is a class
with ``name``, ``prepare``, ``map`` and ``running``; one line,
``EXECUTORS["serial"] = SerialExecutor``, makes ``run_study(..., executor="serial")`` (and
``anticipate study --executor serial`` in a process that ran that line) use it.  A name is
bound once: the package's own ``local``, ``inline`` and ``ray`` are refused
(``register_executor(name, cls, replace=True)`` replaces one on purpose).  Results do not
depend on the executor: a job is a pure function of its config and seed.

    python examples/extend_executor.py --runs 2 --out /tmp/serial-study

It writes a tiny study file (the ``quick`` preset, 2 generations, a 20-epoch long life), runs
it with the new executor and prints its results.csv.
"""

from __future__ import annotations

import argparse
import csv
import tempfile
from collections.abc import Callable, Iterable, Iterator
from pathlib import Path
from typing import Any

from anticipate.studies import executors, runner

STUDY = """\
name = "serial-demo"
base = "quick"
archs = ["reactive", "autoteaching"]
runs = {runs}
long_epochs = 20
switch = 10
frozen_control = true
extended_epochs = 0

[set]
"evolution.generations" = 2
"""


class SerialExecutor(executors.Executor):
    """Every job in this process, in order (see the module docstring)."""

    name = "serial"
    compiles_up_front = False  # each job compiles what it needs (cached after the first time)

    def __init__(self, workers: int | None = None, address: str | None = None) -> None:
        if address:
            raise executors.ExecutorError("the serial executor runs in this process: no --address")
        super().__init__(1)
        self._running = 0

    def map(self, fn: Callable[[Any], Any], jobs: Iterable[Any]) -> Iterator[Any]:
        for job in jobs:
            self._running = 1
            try:
                yield fn(job)
            finally:
                self._running = 0

    @property
    def running(self) -> int:
        return self._running


executors.EXECUTORS["serial"] = SerialExecutor


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--runs", type=int, default=2, help="seeds per architecture")
    p.add_argument("--out", type=Path, default=None, help="output folder (default: a temp dir)")
    args = p.parse_args(argv)
    out = args.out or Path(tempfile.mkdtemp(prefix="extend-executor-"))
    out.mkdir(parents=True, exist_ok=True)

    study = out / "serial-demo.toml"
    study.write_text(STUDY.format(runs=args.runs))
    results = runner.run_study(study, out / "study", executor="serial", progress=False)
    with open(results, newline="") as f:
        rows = list(csv.DictReader(f))
    for r in rows:
        print(f"{r['cell']} {r['arch']:12s} seed {r['seed']}: {r['crashes']} crashes in "
              f"20 epochs (frozen: {r['frozen_crashes']})")
    print(f"{len(rows)} jobs by the {SerialExecutor.name} executor -> {results}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
