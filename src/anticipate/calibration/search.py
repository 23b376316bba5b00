"""The search: Optuna's TPE proposes settings, each trial is a small study, SQLite keeps them.

``DIR`` (``anticipate calibrate FILE --out DIR``) holds::

    calibration.toml    the file as given
    calibration.json    its identity (:meth:`Calibration.identity`); a rerun must find the
                        same (only ``trials`` may change: more trials extend the search)
    optuna.db           Optuna's RDB storage (SQLite): every trial, its settings, statistics
                        and distance (``optuna-dashboard sqlite:///DIR/optuna.db`` shows it)
    jobs/<hash>/<arch>/seedNN/
                        one job's run directory, named by the hash of its config: a job that
                        two trials share (equal config hash and seed) runs once
    trials/kNNNN/       one trial's results.csv and cells.json (a study directory: ``anticipate
                        study --replot`` draws it)
    confirm/            the confirmation study of the best settings, at ``confirm_runs`` fresh
                        seeds (the trials' seeds are 1..runs; these are runs+1..runs+confirm_runs,
                        so the best is not judged on the seeds that chose it)
    trials.csv, best.toml, summary.md, figures/
                        :mod:`anticipate.calibration.report`

Trials follow one another; the jobs of a trial run in parallel on the executor.  Trial k's
proposal comes from a fresh TPE sampler seeded by ``SeedSequence(seed, spawn_key=(k,))`` over
the trials finished before it, so a resumed search proposes what the uninterrupted one would.
A trial interrupted before it was told its distance is run again (its finished jobs are
kept): a trial left with its full proposal is reused as it is, one left half-proposed is
marked failed (TPE ignores failed trials) and proposed anew.
"""

from __future__ import annotations

import contextlib
import dataclasses
import json
import math
import sys
import time
import warnings
from pathlib import Path
from typing import Any

import numpy as np

from anticipate import files
from anticipate.calibration.spec import Calibration, identity_text
from anticipate.files import RunError
from anticipate.protocol import runs
from anticipate.studies import runner, tables
from anticipate.studies.executors import Executor
from anticipate.studies.jobs import Job, finished, read_result

__all__ = ["OWN_FILES", "CalibrationRun", "run_calibration", "storage_url", "trial_seed"]

OWN_FILES = ("calibration.toml", "calibration.json", "optuna.db", "jobs", "trials", "confirm",
             "trials.csv", "best.toml", "summary.md", "figures")
#: the statistics every trial records besides its targets, per architecture
RECORDED = ("crash_free_fraction", "crashes_median", "crashes_mean", "online_best_mean")


def _optuna():
    try:
        import optuna
    except ImportError:
        raise RunError("anticipate calibrate needs Optuna; install it with "
                       "pip install 'anticipate[calibrate]'") from None
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    warnings.filterwarnings("ignore", category=optuna.exceptions.ExperimentalWarning)
    return optuna


def storage_url(out: Path) -> str:
    """The SQLite URL of ``out``'s Optuna storage."""
    return f"sqlite:///{Path(out).resolve() / 'optuna.db'}"


def trial_seed(seed: int, k: int) -> int:
    """The seed of trial ``k``'s sampler: a 32-bit word of ``SeedSequence(seed, (k,))``."""
    return int(np.random.SeedSequence(seed, spawn_key=(k,)).generate_state(1)[0])


def _prepare_out(cal: Calibration, out: Path) -> Path:
    """Check ``out`` (new, or this calibration's), then write calibration.toml and .json.
    (Under the directory's lock, :func:`~anticipate.files.hold_lock`.)"""
    out = runs.prepare_out(out, OWN_FILES, False, "calibration", recursive=True,
                           can_force=False).resolve()
    ident = cal.identity()
    stored = out / "calibration.json"
    if stored.exists():
        try:
            old = json.loads(stored.read_text())
        except ValueError:
            old = {}
        differ = sorted(k for k in ident if old.get(k) != json.loads(json.dumps(ident[k])))
        if differ:
            raise RunError(f"--out {out} holds another calibration ({stored} differs in "
                           f"{', '.join(differ)}); choose another --out")
    elif (out / "optuna.db").exists() or (out / "jobs").exists():
        raise RunError(f"--out {out} holds trials but no calibration.json; choose another --out")
    files.atomic_write_text(out / "calibration.toml", cal.text)
    files.atomic_write_text(stored, identity_text(cal))
    return out


class _Progress:
    """One line on stderr: trial k of N, the jobs of this trial, the best distance so far and
    the ETA (redrawn on a terminal; else a line per trial)."""

    def __init__(self, total: int, enabled: bool) -> None:
        self.total, self.enabled = total, enabled
        self.tty = sys.stderr.isatty()
        self.t0 = time.perf_counter()
        self.ran = 0

    def line(self, k: int, jobs: str, best: float | None, best_k: int | None,
             final: bool = False) -> None:
        if not self.enabled:
            return
        left = self.total - k - (1 if final else 0)
        per = (time.perf_counter() - self.t0) / self.ran if self.ran else None
        eta = "?" if per is None else f"{per * left:.0f} s"
        best_s = "-" if best is None else f"{best:.4g} (trial {best_k})"
        text = (f"calibrate: trial {k + 1}/{self.total} | jobs {jobs} | best distance "
                f"{best_s} | ETA {eta}")
        if self.tty:
            print("\r" + text.ljust(78), end="\n" if final else "", file=sys.stderr, flush=True)
        elif final:
            print(text, file=sys.stderr, flush=True)


class CalibrationRun:
    """One invocation of a calibration: ``run()`` does the trials not done yet, then the
    confirmation study; ``done`` says how many trials are finished (for an interrupt).

    It holds the lock of ``out`` (:func:`~anticipate.files.hold_lock`) from the moment the
    directory exists until :meth:`close` (or the end of a ``with`` block), so a second
    driver on the same ``out`` refuses at once, before it writes anything there."""

    def __init__(self, cal: Calibration, out: str | Path, executor: Executor,
                 progress: bool = True, batch: int = runner.MAX_BATCH) -> None:
        self.cal, self.executor, self.progress = cal, executor, progress
        self.batch = batch  # the most jobs a worker runs together (runner.batches)
        self.optuna = _optuna()
        self._lock = contextlib.ExitStack()
        try:
            self._lock.enter_context(files.hold_lock(runs.make_out(out), "calibrate"))
            self.out = _prepare_out(cal, Path(out))
            self.storage = self.optuna.storages.RDBStorage(storage_url(self.out))
            self.study = self.optuna.create_study(study_name=cal.name, storage=self.storage,
                                                  direction="minimize", load_if_exists=True)
        except BaseException:
            self._lock.close()
            raise
        self.distributions = {p.key: p.distribution() for p in cal.space}

    def close(self) -> None:
        """Let the executor's workers go and release the lock of ``out``."""
        try:
            self.executor.close()
        finally:
            self._lock.close()

    def __enter__(self) -> CalibrationRun:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # ------------------------------------------------------------------------ the trials

    def finished(self) -> dict[int, Any]:
        """The finished trials by their index k (each k once: a trial is told once)."""
        T = self.optuna.trial.TrialState
        done = {}
        for t in self.study.get_trials(deepcopy=False, states=(T.COMPLETE,)):
            done.setdefault(int(t.user_attrs["k"]), t)
        return dict(sorted(done.items()))

    @property
    def done(self) -> int:
        return len(self.finished())

    def _ask(self, k: int):
        """Trial k: the one an interrupted run left fully proposed, else a new proposal."""
        T = self.optuna.trial.TrialState
        for t in self.study.get_trials(deepcopy=False, states=(T.RUNNING,)):
            whole = t.user_attrs.get("k") == k and t.distributions == self.distributions
            if whole:
                return self.optuna.Trial(self.study, t._trial_id), dict(t.params)
            self.study.tell(t.number, state=T.FAIL)
        sampler = self.optuna.samplers.TPESampler(seed=trial_seed(self.cal.seed, k),
                                                  n_startup_trials=self.cal.startup_trials)
        study = self.optuna.load_study(study_name=self.cal.name, storage=self.storage,
                                       sampler=sampler)
        trial = study.ask(self.distributions)
        trial.set_user_attr("k", k)
        return trial, dict(trial.params)

    def _jobs(self, study) -> tuple[list, dict[tuple[str, int], Job]]:
        """The rows and distinct jobs of a trial's (or the confirmation's) study, each job in
        ``DIR/jobs/<hash>/<arch>/seedNN`` so that equal jobs of two trials are one."""
        rows, jobs = runner.plan(study, self.out)
        moved = {}
        for key, job in jobs.items():
            label = f"{key[0][:16]}/{job.arch}/seed{job.seed:02d}"
            moved[key] = dataclasses.replace(job, run_dir=str(self.out / "jobs" / label),
                                             label=label)
        return rows, moved

    def _run_jobs(self, jobs: dict[tuple[str, int], Job], say) -> dict[tuple[str, int], dict]:
        results = {}
        for key, job in jobs.items():
            r = read_result(job.run_dir)
            if finished(job, r):
                results[key] = r
        todo = [j for k, j in jobs.items() if k not in results]
        say(f"{len(results)}/{len(jobs)}")
        if not todo:
            return results
        self.executor.prepare(runner._variants(todo))
        errors = []
        it = runner.run_jobs(self.executor, jobs, todo, batch=self.batch)
        try:
            for r in it:
                if "error" in r:
                    errors.append(r)
                    continue
                results[(r["config_hash"], r["seed"])] = r
                say(f"{len(results)}/{len(jobs)}")
        finally:
            it.close()
        if errors:
            raise runner.jobs_failed(errors, len(jobs), self.out / "jobs")
        return results

    def _write_study(self, study, rows, results, d: Path) -> list[dict]:
        """A study directory ``d`` (results.csv, cells.json) and its rows of statistics."""
        d.mkdir(parents=True, exist_ok=True)
        files.atomic_write_text(d / "cells.json", json.dumps(study.identity(), indent=1) + "\n")
        runner.write_results(study, rows, results, d / "results.csv")
        if study.scenarios:
            runner.write_scenarios(rows, results, d / runner.SCENARIOS)
        else:
            (d / runner.SCENARIOS).unlink(missing_ok=True)
        return tables.cell_rows(tables.read_study(d))

    def statistics(self, cell_rows: list[dict]) -> dict[str, float]:
        """``{ARCH.STAT: value}`` of the targets and :data:`RECORDED` (NaN: no value)."""
        wanted = {(t.arch, t.stat) for t in self.cal.targets}
        wanted |= {(a, s) for a in self.cal.study.archs for s in RECORDED}
        out = {}
        for r in cell_rows:
            for arch, stat in sorted(wanted):
                if r["arch"] == arch:
                    v = r[stat]
                    out[f"{arch}.{stat}"] = math.nan if v is None else float(v)
        return dict(sorted(out.items()))

    def run_trial(self, k: int, bar: _Progress, best) -> float:
        trial, params = self._ask(k)
        study = self.cal.trial_study(params)
        rows, jobs = self._jobs(study)
        results = self._run_jobs(jobs, lambda j: bar.line(k, j, *best))
        stats = self.statistics(self._write_study(study, rows, results,
                                                  self.out / "trials" / f"k{k:04d}"))
        dist = self.cal.distance(stats)
        trial.set_user_attr("statistics", stats)
        self.study.tell(trial.number, dist)
        return dist

    def run_trials(self) -> None:
        cal = self.cal
        finished = self.finished()
        say = print if self.progress else (lambda *a, **k: None)
        say(f"calibrate {cal.name}: {cal.trials} trials of {len(cal.study.archs)} archs x "
            f"{cal.study.runs} runs, {len(finished)} done already -> {self.out}",
            file=sys.stderr, flush=True)
        say(f"calibrate: watch it live with optuna-dashboard {storage_url(self.out)}",
            file=sys.stderr, flush=True)
        bar = _Progress(cal.trials, self.progress)
        best = min(((t.value, k) for k, t in finished.items()), default=(None, None))
        for k in range(cal.trials):
            if k in finished:
                continue
            dist = self.run_trial(k, bar, best)
            bar.ran += 1
            if best[0] is None or dist < best[0]:
                best = (dist, k)
            bar.line(k, "done", *best, final=True)

    # ------------------------------------------------------------------ the confirmation

    def best(self) -> tuple[int, Any] | None:
        """The finished trial of least distance (the first of equals), as (k, trial)."""
        finished = self.finished()
        if not finished:
            return None
        return min(finished.items(), key=lambda kt: (kt[1].value, kt[0]))

    def confirm(self) -> list[dict] | None:
        """The best settings at ``confirm_runs`` fresh seeds, in ``DIR/confirm``: a study
        directory with the statistics and figures of ``anticipate study``; its cell rows."""
        cal = self.cal
        best = self.best()
        if best is None or cal.confirm_runs == 0:
            return None
        k, trial = best
        n = cal.study.runs + cal.confirm_runs
        study = dataclasses.replace(cal.trial_study(dict(trial.params), runs=cal.confirm_runs),
                                    name=f"{cal.name}-confirmed", first_seed=cal.study.runs + 1,
                                    frozen_control=cal.confirm_frozen_control,
                                    extended_epochs=cal.confirm_extended_epochs,
                                    scenarios=cal.confirm_scenarios)
        rows, jobs = self._jobs(study)
        if self.progress:
            print(f"calibrate: confirming trial {k} at {cal.confirm_runs} fresh seeds "
                  f"({cal.study.runs + 1}..{n}), {len(jobs)} jobs", file=sys.stderr, flush=True)
        bar = _Progress(1, self.progress)

        def say(j: str) -> None:
            if bar.enabled and bar.tty:
                print(f"\rcalibrate: confirmation jobs {j}".ljust(78), end="", file=sys.stderr,
                      flush=True)

        results = self._run_jobs(jobs, say)
        if bar.enabled and bar.tty:
            print(file=sys.stderr)
        d = self.out / "confirm"
        cell_rows = self._write_study(study, rows, results, d)
        runner.summarize(d)
        return cell_rows

    def run(self) -> Path:
        """The trials, the report, then the confirmation and the report again; trials.csv."""
        from anticipate.calibration import report

        self.run_trials()
        report.write(self)
        if self.confirm() is not None:
            report.write(self)
        return self.out / "trials.csv"


def run_calibration(path: str | Path, out: str | Path, trials: int | None = None,
                    executor: str = "local", workers: int | None = None,
                    address: str | None = None, overrides: tuple[str, ...] = (),
                    progress: bool = True) -> Path:
    """``anticipate calibrate``: the search of the file ``path`` into ``out``, then its
    confirmation; returns the path of trials.csv."""
    from anticipate.calibration.spec import load_calibration
    from anticipate.studies.executors import get_executor

    cal = load_calibration(path, trials=trials, overrides=overrides)
    with CalibrationRun(cal, out, get_executor(executor, workers, address), progress) as run:
        return run.run()
