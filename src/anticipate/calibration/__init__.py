"""Calibration: under which reading of the paper do its numbers come out?

``anticipate calibrate FILE --out DIR`` searches the settings named in the file's ``[space]``
for those under which the protocol's statistics come closest to the ``[target]`` values (the
paper's numbers), each trial a small study (:mod:`anticipate.studies`) on the same executors,
then confirms the best at fresh seeds.

``spec``     the calibration file: a study file plus ``trials``, ``seed``, ``[space]``,
             ``[target]`` (:func:`load_calibration`)
``search``   Optuna's TPE, seeded per trial, over SQLite storage; trials, job reuse, the
             confirmation study (:class:`CalibrationRun`)
``report``   trials.csv, best.toml, summary.md and Optuna's figures
"""

from __future__ import annotations

from anticipate.calibration.spec import STATISTICS, Calibration, load_calibration

__all__ = ["STATISTICS", "Calibration", "CalibrationRun", "load_calibration",
           "run_calibration"]


def __getattr__(name: str):
    if name == "CalibrationRun":  # imports Optuna only when a search runs
        from anticipate.calibration.search import CalibrationRun

        return CalibrationRun
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def run_calibration(path, out, trials: int | None = None, executor: str = "local",
                    workers: int | None = None, address: str | None = None,
                    overrides=(), progress: bool = True):
    """``anticipate calibrate``: the search of the file ``path`` into ``out``, then its
    confirmation; returns the path of trials.csv."""
    from anticipate.calibration.search import CalibrationRun
    from anticipate.studies.executors import get_executor

    cal = load_calibration(path, trials=trials, overrides=overrides)
    return CalibrationRun(cal, out, get_executor(executor, workers, address), progress).run()
