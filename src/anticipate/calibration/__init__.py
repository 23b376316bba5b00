"""Calibration: under which reading of the paper do its numbers come out?

``anticipate calibrate FILE --out DIR`` (FILE a path, or the name of a packaged calibration:
``anticipate calibrate --list``, ``files/*.toml`` beside this module) searches the settings
named in the file's ``[space]`` for those under which the protocol's statistics come closest
to the ``[target]`` values (the paper's numbers), each trial a small study
(:mod:`anticipate.studies`) on the same executors, then confirms the best at fresh seeds.

    spec        the calibration file: a study file plus ``trials``, ``seed``, ``[space]``,
                ``[target]`` (:func:`load_calibration`)
    search      Optuna's TPE, seeded per trial, over SQLite storage; trials, job reuse, the
                confirmation study (:class:`CalibrationRun`)
    report      trials.csv, best.toml, summary.md and Optuna's figures
    sensitivity the one-at-a-time study around a reading, each setting a step down and up
                (``calibrate FILE --sensitivity best.toml --write STUDY.toml``)

From Python::

    from anticipate.calibration import run_calibration
    run_calibration("paper", "runs/calibrate-paper", workers=2)

The names are imported on first use (Optuna only when a search runs).
"""

from __future__ import annotations

from anticipate._lazy import lazy_getattr

_LAZY = {
    "run_calibration": "anticipate.calibration.search",
    "CalibrationRun": "anticipate.calibration.search",
    "load_calibration": "anticipate.calibration.spec",
    "Calibration": "anticipate.calibration.spec",
    "STATISTICS": "anticipate.calibration.spec",
}

__all__ = list(_LAZY)


__getattr__ = lazy_getattr(globals(), _LAZY)
