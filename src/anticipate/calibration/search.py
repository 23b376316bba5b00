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
                        study --replot`` draws it); with racing, at the first rung, and
    trials/kNNNN-rR/    the same trial at rung R (its seeds extend those of the rung below)
    confirm/            the confirmation study of the best settings, at ``confirm_runs`` fresh
                        seeds (the trials' seeds are 1..runs; these are runs+1..runs+confirm_runs,
                        so the best is not judged on the seeds that chose it)
    trials.csv, best.toml, summary.md, figures/
                        :mod:`anticipate.calibration.report`

Trials follow one another; the jobs of a trial run in parallel on the executor.  With
``rungs`` a trial races over seeds (:mod:`anticipate.calibration.racing`): the steps (a new
trial, or a trial promoted to the next rung) are a function of the distances alone, so a
resumed search replays them, and finds on disk what was done.  Optuna is told a trial's
distance at the first rung (TPE models the trials at one rung, comparable with each other);
the distances of the rungs above come from their tables.  Trial k's
proposal comes from a fresh TPE sampler seeded by ``SeedSequence(seed, spawn_key=(k,))`` over
the trials finished before it, so a resumed search proposes what the uninterrupted one would.
A trial interrupted before it was told its distance is run again (its finished jobs are
kept): a trial left with its full proposal is reused as it is, one left half-proposed is
marked failed (TPE ignores failed trials) and proposed anew.
"""

from __future__ import annotations

import dataclasses
import json
import math
import sys
import warnings
from pathlib import Path
from typing import Any

import numpy as np

from anticipate.calibration import report
from anticipate.calibration.racing import Step, best_of, race
from anticipate.calibration.spec import Calibration, identity_text
from anticipate.console import Meter, StatusLine
from anticipate.files import RunError
from anticipate.studies import plausibility, tables
from anticipate.studies.executors import Executor
from anticipate.studies.jobs import Job
from anticipate.studies.runner import MAX_BATCH, Row, StudyEngine, summarize
from anticipate.studies.scenarios import COMPARE, SCENARIO_SWITCH, read_scenarios
from anticipate.studies.spec import Study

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
                       "pip install 'anticipate-khepera[calibrate]'") from None
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    warnings.filterwarnings("ignore", category=optuna.exceptions.ExperimentalWarning)
    return optuna


def storage_url(out: Path) -> str:
    """The SQLite URL of ``out``'s Optuna storage."""
    return f"sqlite:///{Path(out).resolve() / 'optuna.db'}"


def trial_seed(seed: int, k: int) -> int:
    """The seed of trial ``k``'s sampler: a 32-bit word of ``SeedSequence(seed, (k,))``."""
    return int(np.random.SeedSequence(seed, spawn_key=(k,)).generate_state(1)[0])


class _TrialLine:
    """The status line of the trials: trial k of N, the jobs of this trial, the best distance
    so far and the time left (redrawn on a terminal; else a line per trial)."""

    def __init__(self, total: int, enabled: bool) -> None:
        self.total = total
        self.line = StatusLine(enabled, every=math.inf)
        self.meter = Meter(total)
        self.ran = 0  # trials run by this invocation (the rate counts these only)

    def show(self, k: int, jobs: str, best: float | None, best_k: int | None,
             final: bool = False, rung: str = "") -> None:
        per = self.meter.per_unit(self.ran)
        eta = "?" if per is None else f"{per * (self.total - k - (1 if final else 0)):.0f} s"
        best_s = "-" if best is None else f"{best:.4g} (trial {best_k})"
        self.line.show(f"calibrate: trial {k + 1}/{self.total}{rung} | jobs {jobs} | best "
                       f"distance {best_s} | ETA {eta}", final=final)


class _RaceLine(_TrialLine):
    """The status line of a race: the runs spent of the budget, the step's trial and rung,
    the best distance at the highest rung reached."""

    def show_step(self, step: Step, spent: int, jobs: str, best: str,
                  final: bool = False) -> None:
        per = self.meter.per_unit(self.ran)  # seconds a run, over this invocation's runs
        left = "" if per is None else f" | ETA {per * (self.total - spent):.0f} s"
        self.line.show(f"calibrate: runs {spent}/{self.total} | trial {step.k} rung "
                       f"{step.rung} | jobs {jobs} | best {best}{left}", final=final)


class CalibrationRun(StudyEngine):
    """One invocation of a calibration: ``run()`` does the trials not done yet, then the
    confirmation study; ``done`` says how many trials are finished (for an interrupt).

    Each trial is a study of the study engine (:class:`~anticipate.studies.runner.
    StudyEngine`), whose jobs live in ``DIR/jobs/<hash>/<arch>/seedNN`` so that equal jobs of
    two trials run once; its tables go to ``DIR/trials/kNNNN`` and are read back for the
    trial's statistics.  The engine holds the lock of ``out`` until :meth:`close`."""

    def __init__(self, cal: Calibration, out: str | Path, executor: Executor,
                 progress: bool = True, batch: int = MAX_BATCH) -> None:
        self.cal = cal
        self.optuna = _optuna()
        super().__init__(out, executor, "calibrate", what="calibration", progress=progress,
                         batch=batch)
        self.claim(OWN_FILES, "calibration.json", cal.identity(), identity_text(cal),
                   "calibration.toml", cal.text, holds=("optuna.db", "jobs"), held="trials")
        try:
            self.storage = self.optuna.storages.RDBStorage(storage_url(self.out))
            self.study = self.optuna.create_study(study_name=cal.name, storage=self.storage,
                                                  direction="minimize", load_if_exists=True)
        except BaseException:
            self._lock.close()
            raise
        self.distributions = {p.key: p.distribution() for p in cal.space}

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

    def progress_words(self) -> str:
        """How far the search got, for an interrupt's message."""
        if self.cal.raced:
            spent = sum(self.cal.racing.spent(len(v) - 1) for v in getattr(self, "rungs",
                                                                           {}).values())
            return (f"{self.done} trials started, {spent} of {self.cal.racing.budget or '-'} "
                    "runs spent")
        return f"{self.done} of {self.cal.trials} trials finished"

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
        waiting = study.get_trials(deepcopy=False, states=(T.WAITING,))
        if k == 0 and self.cal.racing.reference and not waiting:
            study.enqueue_trial(self.cal.defaults())  # the reference: the defaults
        trial = study.ask(self.distributions)
        trial.set_user_attr("k", k)
        return trial, dict(trial.params)

    def _jobs(self, study: Study) -> tuple[list[Row], dict[tuple[str, int], Job]]:
        """The rows and distinct jobs of a trial's (or the confirmation's) study, each job in
        ``DIR/jobs/<hash>/<arch>/seedNN`` so that equal jobs of two trials are one."""
        return self.plan(study, by_hash=True)

    def _run_jobs(self, jobs: dict[tuple[str, int], Job], say) -> dict[tuple[str, int], dict]:
        """The results of ``jobs``: those done already, and the others run by the engine
        (``say("done/total")`` as they end)."""
        results = self.finished_results(jobs)
        say(f"{len(results)}/{len(jobs)}")
        return self.run_jobs(jobs, results, lambda done, running, failed:
                             say(f"{done}/{len(jobs)}"))

    def _write_study(self, study: Study, rows: list[Row], results: dict,
                     d: Path) -> list[dict]:
        """A study directory ``d`` (results.csv, cells.json) and its rows of statistics."""
        from anticipate.files import atomic_write_text

        d.mkdir(parents=True, exist_ok=True)
        atomic_write_text(d / "cells.json", json.dumps(study.identity(), indent=1) + "\n")
        self.write_tables(study, rows, results, d)
        return tables.cell_rows(tables.read_study(d))

    def statistics(self, cell_rows: list[dict]) -> dict[str, float]:
        """``{ARCH.STAT: value}`` of the targets and :data:`RECORDED` (NaN: no value)."""
        from anticipate.calibration.spec import DERIVED

        wanted = {(t.arch, t.stat) for t in self.cal.targets if t.stat not in DERIVED}
        wanted |= {(a, s) for a in self.cal.study.archs for s in RECORDED}
        out = {}
        for r in cell_rows:
            for arch, stat in sorted(wanted):
                if r["arch"] == arch:
                    v = r[stat]
                    out[f"{arch}.{stat}"] = math.nan if v is None else float(v)
        return dict(sorted(out.items()))

    def run_trial(self, k: int, bar: _TrialLine, best, say=None) -> float:
        trial, params = self._ask(k)
        study = self.cal.rung_study(params, 0)
        rows, jobs = self._jobs(study)
        results = self._run_jobs(jobs, say or (lambda j: bar.show(k, j, *best)))
        d = self.out / "trials" / f"k{k:04d}"
        self._write_study(study, rows, results, d)
        stats = self.trial_statistics(study, d)
        dist = self.cal.distance(stats, rung=0)
        trial.set_user_attr("statistics", stats)
        self.study.tell(trial.number, dist)
        return dist

    def trial_statistics(self, study: Study, d: Path) -> dict[str, float]:
        """The statistics of the study directory ``d``: :meth:`statistics` of its cells,
        and :data:`~anticipate.calibration.spec.DERIVED` (the extended lives' crash-free
        share; Fig. 5-left's fall, with the scenarios)."""
        from anticipate.calibration.spec import DERIVED

        st = tables.read_study(d)
        out = self.statistics(tables.cell_rows(st))
        lives = read_scenarios(d / "scenarios.csv", st) if study.scenarios else []
        derived = {t.arch for t in self.cal.targets if t.stat in DERIVED}
        for arch in sorted(derived):  # for the archs a derived statistic is a target of
            ext = plausibility.run_values(st, "c00", arch, "extended_crash_free")
            out[f"{arch}.extended_crash_free_fraction"] = (sum(ext) / len(ext) if ext
                                                           else math.nan)
            if not study.scenarios:
                continue
            falls = []
            for v in lives:
                if v.arch == arch and v.scenario == "white_then_dark":
                    after = v.crashes_in(SCENARIO_SWITCH, SCENARIO_SWITCH + COMPARE)
                    last = v.crashes_in(v.epochs - COMPARE, v.epochs)
                    if after is not None and last is not None:
                        falls.append((after, last))
            mean_after = sum(a for a, _ in falls) / len(falls) if falls else math.nan
            fall = sum(a - b for a, b in falls) / len(falls) if falls else math.nan
            out[f"{arch}.fig5_fall_mean"] = fall
            out[f"{arch}.fig5_fall_fraction"] = (fall / mean_after if mean_after > 0
                                                 else math.nan)
        return dict(sorted(out.items()))

    def rung_dir(self, k: int, rung: int) -> Path:
        return self.out / "trials" / (f"k{k:04d}" if rung == 0 else f"k{k:04d}-r{rung}")

    def run_rung(self, k: int, rung: int, params: dict, say) -> dict[str, float]:
        """Trial k at ``rung`` (above the first): its study on the seeds of the rung below
        extended, its tables, and their statistics (idempotent: done jobs are kept)."""
        study = self.cal.rung_study(params, rung)
        rows, jobs = self._jobs(study)
        results = self._run_jobs(jobs, say)
        d = self.rung_dir(k, rung)
        self._write_study(study, rows, results, d)
        return self.trial_statistics(study, d)

    def race(self) -> None:
        """The racing search: its steps in order (:func:`~anticipate.calibration.racing.
        race`), each done or found done; the distances, statistics and plausibilities of
        every trial at every rung it reached end in ``self.rungs``."""
        cal = self.cal
        racing = cal.racing
        say = print if self.progress else (lambda *a, **k: None)
        finished = self.finished()
        say(f"calibrate {cal.name}: racing over rungs of {', '.join(map(str, racing.rungs))} "
            f"runs ({len(cal.study.archs)} archs), the best 1/{racing.promote} promoted, a "
            f"budget of {racing.budget or 'unlimited'} runs, at most {racing.trials} trials; "
            f"{len(finished)} trials started already -> {self.out}", file=sys.stderr, flush=True)
        say(f"calibrate: watch it live with optuna-dashboard {storage_url(self.out)}",
            file=sys.stderr, flush=True)
        bar = _RaceLine(racing.budget or racing.trials * racing.spent(racing.top),
                        self.progress)
        self.rungs: dict[int, list[dict]] = {}
        state = {"spent": 0, "best": "-"}

        def evaluate(step: Step) -> float:
            k, r = step.k, step.rung
            ran = []  # whether this step ran a job (a replayed step finds them all done)

            def show(jobs: str) -> None:
                done, _, total = jobs.partition("/")
                if done != total:
                    ran.append(True)
                bar.show_step(step, state["spent"], jobs, state["best"])

            if r == 0:
                if k in finished:
                    t = finished[k]
                else:
                    self.run_trial(k, bar, (None, None), say=show)
                    t = self.finished()[k]
                    finished[k] = t
                st, params = t.user_attrs["statistics"], dict(t.params)
            else:
                params = dict(finished[k].params)
                st = self.run_rung(k, r, params, show)
            dist = cal.distance(st, rung=r)
            entry = {"rung": r, "statistics": st, "distance": dist}
            if r == racing.top and cal.observed:
                tb = tables.read_study(self.rung_dir(k, r))
                entry["plausibility"] = plausibility.log10_plausibility(tb, "c00",
                                                                        cal.observed)
            self.rungs.setdefault(k, []).append(entry)
            if ran:  # the rate counts the runs of this invocation only
                bar.ran += racing.cost(r)
            state["spent"] += racing.cost(r)
            return dist

        for step, _, distances in race(racing, evaluate):
            k = best_of(racing, distances)
            if k is not None:
                state["best"] = f"{distances[k][-1]:.4g} (trial {k}, rung {len(distances[k]) - 1})"
            bar.show_step(step, state["spent"], "done", state["best"], final=True)
        self.distances = {k: [e["distance"] for e in v] for k, v in self.rungs.items()}

    def run_trials(self) -> None:
        cal = self.cal
        if cal.raced or cal.racing.reference:
            self.race()
            return
        finished = self.finished()
        say = print if self.progress else (lambda *a, **k: None)
        say(f"calibrate {cal.name}: {cal.trials} trials of {len(cal.study.archs)} archs x "
            f"{cal.study.runs} runs, {len(finished)} done already -> {self.out}",
            file=sys.stderr, flush=True)
        say(f"calibrate: watch it live with optuna-dashboard {storage_url(self.out)}",
            file=sys.stderr, flush=True)
        bar = _TrialLine(cal.trials, self.progress)
        best = min(((t.value, k) for k, t in finished.items()), default=(None, None))
        for k in range(cal.trials):
            if k in finished:
                continue
            dist = self.run_trial(k, bar, best)
            bar.ran += 1
            if best[0] is None or dist < best[0]:
                best = (dist, k)
            bar.show(k, "done", *best, final=True)

    # ------------------------------------------------------------------ the confirmation

    def best(self) -> tuple[int, Any] | None:
        """The finished trial of least distance (the first of equals), as (k, trial); with
        racing, of least distance among those at the highest rung reached."""
        finished = self.finished()
        if not finished:
            return None
        distances = getattr(self, "distances", None)
        if distances:
            k = best_of(self.cal.racing, distances)
            return k, finished[k]
        return min(finished.items(), key=lambda kt: (kt[1].value, kt[0]))

    def best_distance(self) -> float | None:
        """The best trial's distance (at the highest rung it reached)."""
        best = self.best()
        if best is None:
            return None
        distances = getattr(self, "distances", None)
        return distances[best[0]][-1] if distances else float(best[1].value)

    def confirm(self) -> list[dict] | None:
        """The best settings at ``confirm_runs`` fresh seeds, in ``DIR/confirm``: a study
        directory with the statistics and figures of ``anticipate study``; its cell rows."""
        cal = self.cal
        best = self.best()
        if best is None or cal.confirm_runs == 0:
            return None
        k, trial = best
        used = cal.racing.rungs[-1]  # the trials' seeds are 1..used
        n = used + cal.confirm_runs
        study = dataclasses.replace(cal.trial_study(dict(trial.params), runs=cal.confirm_runs),
                                    name=f"{cal.name}-confirmed", first_seed=used + 1,
                                    frozen_control=cal.confirm_frozen_control,
                                    extended_epochs=cal.confirm_extended_epochs,
                                    scenarios=cal.confirm_scenarios)
        rows, jobs = self._jobs(study)
        if self.progress:
            print(f"calibrate: confirming trial {k} at {cal.confirm_runs} fresh seeds "
                  f"({used + 1}..{n}), {len(jobs)} jobs", file=sys.stderr, flush=True)
        line = StatusLine(self.progress, every=math.inf)  # on a terminal only
        try:
            results = self._run_jobs(jobs, lambda j: line.show(f"calibrate: confirmation "
                                                               f"jobs {j}"))
        finally:
            line.close()
        d = self.out / "confirm"
        cell_rows = self._write_study(study, rows, results, d)
        summarize(d)
        return cell_rows

    def run(self) -> Path:
        """The trials, the report, then the confirmation and the report again; trials.csv."""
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
