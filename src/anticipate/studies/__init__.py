"""Studies: hundreds of runs and assumption sweeps, on one machine or a Ray cluster.

    files/      the packaged study files (``anticipate study --list``; a name is one of them)
    spec        the study file: keys, cells ([grid] or [[variant]]), validation
    jobs        one job = (cell, arch, seed): evolve, long life, frozen control, extended life,
                the adaptation scenarios (``scenarios = true``)
    executors   the Executor seam: ``local`` worker processes, ``ray`` tasks
    runner      planning (dedupe), the study directory, results.csv
    tables      results.csv and cells.json read back, and the statistics of each cell
    scenarios   scenarios.csv read back: Fig. 5's crash rate with bootstrap bands, and the
                paired test of the crashes after the switch against the last 100 epochs
    summary     the summary's tables, summary.md and figures from them alone (--replot)
    one_at_a_time  a center cell and cells that each move one setting: the tornado figure

From Python::

    from anticipate.studies import run_study
    run_study("smoke", "runs/smoke", executor="local", workers=2)   # a packaged study

The names are imported on first use: a local worker imports this package (for its
initializer) before it may import numba.
"""

from __future__ import annotations

from anticipate._lazy import lazy_getattr

_LAZY = {
    "run_study": "anticipate.studies.runner",
    "StudyRun": "anticipate.studies.runner",
    "summarize": "anticipate.studies.runner",
    "load_study": "anticipate.studies.spec",
    "Study": "anticipate.studies.spec",
    "EXECUTORS": "anticipate.studies.executors",
    "get_executor": "anticipate.studies.executors",
    "run_job": "anticipate.studies.jobs",
}

__all__ = list(_LAZY)


__getattr__ = lazy_getattr(globals(), _LAZY)
