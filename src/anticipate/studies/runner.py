"""Running a study: its jobs planned, deduplicated, run by an executor, and collected.

:class:`StudyEngine` is the one engine of studies: the lock and identity of an output
directory, a study's plan, the job loop with its progress line, and the tables written from
the results.  ``anticipate study`` is :class:`StudyRun`, one study in it; a calibration asks it
for a study per trial (:mod:`anticipate.calibration.search`).

``DIR`` (``anticipate study FILE --out DIR``) holds::

    study.toml      the study file as given
    cells.json      the study's settings and resolved cells (:meth:`Study.identity`); a rerun
                    must find the same (only ``runs`` and ``scenarios`` may change: the seeds
                    done are kept, and scenarios turned on are added to them)
    skipped.json    the cells left out because a data file they read is not here (only when
                    there are such cells; a rerun that finds the files runs them)
    jobs/<cell>/<arch>/seedNN/
                    one job's run directory (:mod:`anticipate.studies.jobs`)
    results.csv     one row per (cell, arch, seed), sorted so (:mod:`anticipate.studies.
                    results`: its schema, writer and reader), written when every job is done
    scenarios.csv   with ``scenarios = true``: one row per (cell, arch, seed, scenario, window of
                    50 epochs) and its crashes (:mod:`anticipate.studies.results`),
                    in results.csv's row order, written with it
    summary.md, summary.csv, comparisons.csv, scenario_summary.csv, figures/
                    statistics and figures from results.csv and scenarios.csv
                    (:mod:`anticipate.studies.summary`)

Two jobs of equal identity, (config hash, seed), run once: auto-teaching under a grid of an
AAA-only setting, say.  The job runs in the directory of its first (cell, arch, seed) and its
result fills the row of each.

A cell whose data file (``sensors.table_file``, ...) is nowhere (:mod:`anticipate.data`) has no
rows and no jobs; the other cells' rows are what they would be with it.  Each such cell is one
line on stderr, it is listed in ``skipped.json`` and in summary.md; when every cell is such a
cell the study is refused before anything is written.
"""

from __future__ import annotations

import contextlib
import dataclasses
import importlib
import importlib.util
import json
import os
import sys
import threading
import time
from collections.abc import Callable, Iterable, Iterator, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from anticipate import data, faults, files
from anticipate.console import Meter, StatusLine
from anticipate.protocol import runs
from anticipate.studies import results as results_csv
from anticipate.studies.executors import Executor, JobFailed
from anticipate.studies.jobs import (
    PHASES,
    Job,
    finished,
    read_result,
    result_text,
    run_batch_safely,
    scenario_schedules,
)
from anticipate.studies.spec import Cell, Study

__all__ = ["MAX_BATCH", "OWN_FILES", "Row", "StudyEngine", "StudyRun", "StudyTiming", "batches",
           "claim_out", "jobs_failed", "plan", "results_header", "run_jobs", "run_study",
           "summarize"]

#: what a study writes in its --out (summary.py: summary.md, summary.csv, comparisons.csv,
#: scenario_summary.csv, figures/)
OWN_FILES = ("cells.json", "study.toml", "jobs", "results.csv", "summary.md", "summary.csv",
             "comparisons.csv", "figures", "skipped.json", "scenarios.csv",
             "scenario_summary.csv", "timing.json")
#: the crashes per window of the adaptation scenarios (``scenarios = true``)
SCENARIOS = "scenarios.csv"
#: the cell settings a rerun may change: more seeds, the scenarios added
MAY_CHANGE = ("runs", "scenarios")
#: the cells left out for want of a data file
SKIPPED = "skipped.json"
#: the time and robot-steps of the last invocation (:class:`StudyTiming`)
TIMING = "timing.json"
#: the most jobs one worker runs together (:func:`batches`): enough lives in flight to keep the
#: lanes busy; more would only coarsen the progress line and the balance between workers
MAX_BATCH = 8
#: the most extended lives one worker lives together: a unit's lanes
MAX_EXTENDED_BATCH = 64


@dataclass(frozen=True)
class Row:
    """One row of results.csv: (cell, arch, seed) and the identity of the job that fills it."""

    cell: Cell
    arch: str
    seed: int
    key: tuple[str, int]


def results_header(study: Study) -> list[str]:
    """The columns of results.csv: ``cell``, one per grid (or variant) key, then the job's."""
    return results_csv.results_header(study.grid_keys)


def plan(study: Study, out: Path, checkpoint_s: float = runs.CHECKPOINT_SECONDS,
         by_hash: bool = False) -> tuple[list[Row], dict[tuple[str, int], Job]]:
    """Every row of the study's runnable cells (those whose data files are here) in
    results.csv order, sorted by (cell, arch, seed), and the distinct jobs behind them
    (``checkpoint_s``: :attr:`Job.checkpoint_s`).  Each job's run directory is that of its
    first row, ``out/jobs/<cell>/<arch>/seedNN``, or with ``by_hash``
    ``out/jobs/<config hash>/<arch>/seedNN``, so that equal jobs of several studies in one
    ``out`` (a calibration's trials) are one."""
    rows: list[Row] = []
    jobs: dict[tuple[str, int], Job] = {}
    workdir = os.getcwd()
    scenarios = scenario_schedules() if study.scenarios else ()
    for cell in study.runnable:
        for arch in sorted(study.archs):
            for seed in study.seeds:
                job = Job(config=study.job_config(cell, arch, seed), run_dir="",
                          long_epochs=study.long_epochs, schedule=study.schedule,
                          frozen_control=study.frozen_control,
                          extended_epochs=study.extended_epochs, workdir=workdir,
                          scenarios=scenarios, checkpoint_s=checkpoint_s)
                rows.append(Row(cell, arch, seed, job.key))
                if job.key not in jobs:
                    where = job.config_hash[:16] if by_hash else cell.id
                    label = f"{where}/{arch}/seed{seed:02d}"
                    jobs[job.key] = dataclasses.replace(job, run_dir=str(out / "jobs" / label),
                                                        label=label)
    return rows, jobs


def claim_out(out: Path, what: str, own: tuple[str, ...], identity_file: str,
              identity: Mapping[str, Any], identity_text: str, text_file: str, text: str,
              may_change: tuple[str, ...] = (), holds: tuple[str, ...] = ("jobs",),
              held: str = "jobs") -> Path:
    """Check ``out`` (new, or holding this ``identity``: the same values in its
    ``identity_file`` but for the keys of ``may_change``), then write the file as given
    (``text_file``) and the identity.  An ``out`` that holds one of ``holds`` but no identity
    file is another's.  (Under the directory's lock, :func:`~anticipate.files.hold_lock`.)"""
    out = runs.prepare_out(out, own, False, what, recursive=True, can_force=False).resolve()
    stored_path = out / identity_file
    if stored_path.exists():
        try:
            stored = json.loads(files.read_input_text(stored_path, "study identity"))
        except ValueError:
            stored = {}
        differ = [k for k in identity if k not in may_change
                  and stored.get(k) != json.loads(json.dumps(identity[k]))]
        if differ:
            raise files.RunError(f"--out {out} holds another {what} ({stored_path} differs in "
                                 f"{', '.join(differ)}); choose another --out")
    elif any((out / name).exists() for name in holds):
        raise files.RunError(f"--out {out} holds {held} but no {identity_file}; choose another "
                             "--out")
    files.atomic_write_text(out / text_file, text)
    files.atomic_write_text(stored_path, identity_text)
    return out


def _comes_from(values: Iterable[str]) -> list[str]:
    """Where the known data files among ``values`` come from (``evorobotpy2, folder
    xdiscrim/``), each once."""
    out = []
    for v in values:
        src = data.SOURCES.get(Path(v).name)
        if src and f"{src[0]}, folder {src[1]}" not in out:
            out.append(f"{src[0]}, folder {src[1]}")
    return out


def skip_line(cell: Cell) -> str:
    """The line that says a cell is skipped, and why."""
    settings = ", ".join(f"{k} = {v}" for k, v in cell.missing)
    where = _comes_from(v for _, v in cell.missing)
    origin = f"; it comes from {' and '.join(where)}" if where else ""
    return f"skipping cell {cell.id} ({settings}): not found{origin} — set {data.ENV_VAR}"


def _check_cells(study: Study) -> None:
    """Refuse, in one line, a study none of whose cells can run for want of data files."""
    if study.runnable:
        return
    needs: dict[tuple[str, str], list[str]] = {}
    for cell in study.skipped:
        for kv in cell.missing:
            needs.setdefault(kv, []).append(cell.id)
    parts = []
    for (key, value), ids in needs.items():
        who = f"cell {ids[0]} needs" if len(ids) == 1 else f"cells {', '.join(ids)} need"
        parts.append(f"{who} {key} = {value}: {data.missing_message(value)}")
    raise files.RunError(f"no cell of study {study.name} can run: " + "; ".join(parts))


def _write_skipped(study: Study, out: Path) -> None:
    """``DIR/skipped.json``: the cells left out and the data files they lack (removed when
    there are none)."""
    path = out / SKIPPED
    if not study.skipped:
        path.unlink(missing_ok=True)
        return
    doc = {"cells": [{"id": c.id, "overrides": {k: list(v) if isinstance(v, tuple) else v
                                                for k, v in c.overrides.items()},
                      "missing": [{"key": k, "value": v, "comes_from": data.origin(v)}
                                  for k, v in c.missing]} for c in study.skipped],
           "searched": [str(d) for d in data.search_dirs()]}
    files.atomic_write_text(path, json.dumps(doc, indent=1) + "\n")


class StudyEngine:
    """The one engine of studies: the lock of an output directory and its identity
    (:meth:`claim`), a study's plan (:meth:`plan`), the job loop on an executor with its
    progress (:meth:`run_jobs`) and the tables of its results (:meth:`write_tables`).
    ``anticipate study`` is one study in it (:class:`StudyRun`); a calibration asks it for
    one study a trial and reads the tables back (:mod:`anticipate.calibration.search`).

    It holds the lock of ``out`` (:func:`~anticipate.files.hold_lock`) from the moment the
    directory exists until :meth:`close` (or the end of a ``with`` block), so a second
    driver on the same ``out`` refuses at once, before it writes anything there."""

    def __init__(self, out: str | Path, executor: Executor, command: str, *,
                 what: str | None = None, progress: bool = True, batch: int = MAX_BATCH,
                 checkpoint_s: float = runs.CHECKPOINT_SECONDS) -> None:
        """``command``: the command that holds the lock (``study``); ``what``: what its
        ``out`` holds, for messages (default: ``command``)."""
        self.executor, self.what, self.progress = executor, what or command, progress
        self.batch, self.checkpoint_s = batch, checkpoint_s
        self.out = Path(out)
        self.errors: list[dict[str, Any]] = []
        self._lock = contextlib.ExitStack()
        self._lock.enter_context(files.hold_lock(runs.make_out(out), command))

    def claim(self, own: tuple[str, ...], identity_file: str, identity: Mapping[str, Any],
              identity_text: str, text_file: str, text: str, **kw: Any) -> Path:
        """:func:`claim_out` of this engine's ``out``, which becomes its resolved path; on
        an error the lock is let go."""
        try:
            self.out = claim_out(self.out, self.what, own, identity_file, identity,
                                 identity_text, text_file, text, **kw)
        except BaseException:
            self._lock.close()
            raise
        return self.out

    def close(self) -> None:
        """Let the executor's workers go and release the lock of ``out``."""
        try:
            self.executor.close()
        finally:
            self._lock.close()

    def __enter__(self) -> StudyEngine:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def plan(self, study: Study, by_hash: bool = False,
             ) -> tuple[list[Row], dict[tuple[str, int], Job]]:
        """:func:`plan` of ``study`` in this engine's ``out``."""
        return plan(study, self.out, self.checkpoint_s, by_hash)

    @staticmethod
    def finished_results(jobs: Mapping[tuple[str, int], Job]) -> dict[tuple[str, int], dict]:
        """The results of the jobs that are done already (their ``result.json``), by key."""
        out = {}
        for key, job in jobs.items():
            r = read_result(job.run_dir)
            if finished(job, r):
                out[key] = r
        return out

    def run_jobs(self, jobs: Mapping[tuple[str, int], Job], results: dict[tuple[str, int], dict],
                 update: Callable[[int, int, int], None] | None = None,
                 prepared: Callable[[], None] | None = None,
                 timing: dict | None = None) -> dict[tuple[str, int], dict]:
        """Run the jobs of ``jobs`` not in ``results`` on the executor (their kernels
        compiled first, then ``prepared()``), adding each result to ``results`` as its job
        ends and calling ``update(done, running, failed)``; then, when a job failed, raise
        :func:`jobs_failed`'s error (the others are kept).  ``timing``: as :func:`run_jobs`'."""
        from anticipate import kernel

        todo = [j for k, j in jobs.items() if k not in results]
        if not todo:
            return results
        self.executor.prepare(kernel.config_variants(j.config for j in todo))
        if prepared is not None:
            prepared()
        errors: list[dict[str, Any]] = []
        if update is not None:
            update(len(results), 0, 0)
        it = run_jobs(self.executor, dict(jobs), todo, batch=self.batch, timing=timing)
        try:
            for r in it:
                if "error" in r:
                    errors.append(r)
                else:
                    results[(r["config_hash"], r["seed"])] = r
                if update is not None:
                    update(len(results), self.executor.running, len(errors))
        finally:
            it.close()
        self.errors = errors
        if errors:
            raise jobs_failed(errors, len(jobs), self.out / "jobs")
        return results

    @staticmethod
    def write_tables(study: Study, rows: list[Row], results: Mapping[tuple[str, int], dict],
                     d: Path) -> Path:
        """``d/results.csv`` and, with the study's scenarios, ``d/scenarios.csv`` (removed
        when a study turned them off); returns the path of results.csv."""
        path = d / "results.csv"
        results_csv.write_results(study.grid_keys, rows, results, path)
        scenarios = d / SCENARIOS
        if study.scenarios:
            results_csv.write_scenarios(rows, results,
                                        [name for name, _ in scenario_schedules()], scenarios)
        else:  # a study that turned them off: no table of lives it no longer asks for
            scenarios.unlink(missing_ok=True)
        return path


class StudyRun(StudyEngine):
    """One invocation of a study: ``run()`` does the jobs not done yet and writes
    results.csv; ``done``/``total`` say how far it got (for an interrupt's message)."""

    def __init__(self, study: Study, out: str | Path, executor: Executor,
                 progress: bool = True, batch: int = MAX_BATCH,
                 checkpoint_s: float = runs.CHECKPOINT_SECONDS) -> None:
        _check_cells(study)
        super().__init__(out, executor, "study", progress=progress, batch=batch,
                         checkpoint_s=checkpoint_s)
        self.study = study
        ident = study.identity()
        self.claim(OWN_FILES, "cells.json", ident, json.dumps(ident, indent=1) + "\n",
                   "study.toml", study.text, may_change=MAY_CHANGE)
        try:
            _write_skipped(study, self.out)
        except BaseException:
            self._lock.close()
            raise
        self.rows, self.jobs = self.plan(study)
        self.results = self.finished_results(self.jobs)
        self.total = len(self.jobs)
        self.errors: list[dict[str, Any]] = []

    @property
    def done(self) -> int:
        return len(self.results)

    def run(self) -> Path:
        todo = [j for k, j in self.jobs.items() if k not in self.results]
        for cell in self.study.skipped:
            print(skip_line(cell), file=sys.stderr, flush=True)
        say = print if self.progress else (lambda *a, **k: None)
        n_skipped = len(self.study.skipped)
        cells = f"{len(self.study.runnable)} cells" + (f" ({n_skipped} skipped)"
                                                        if n_skipped else "")
        say(f"study {self.study.name}: {cells} x {len(self.study.archs)} "
            f"archs x {self.study.runs} runs = {len(self.rows)} rows, {self.total} distinct "
            f"jobs, {self.total - len(todo)} done already -> {self.out}", file=sys.stderr,
            flush=True)
        self.timing = None
        if todo:
            t0 = time.perf_counter()
            _import_summary_meanwhile()
            if self.executor.compiles_up_front:
                say("study: compiling the kernels (cached after the first time)",
                    file=sys.stderr, flush=True)
            self.timing = timing = StudyTiming(self.executor, self.batch, len(todo), t0)
            line, meter = StatusLine(self.progress), Meter(self.total, self.done)

            def prepared() -> None:
                timing.compile_s = time.perf_counter() - t0
                meter.start(self.done)

            def update(done: int, running: int, failed: int) -> None:
                fail = f" | {failed} failed" if failed else ""
                line.show(f"study: {done}/{self.total} jobs done | {running} running{fail} | "
                          f"ETA {meter.eta(done)}", final=done == self.total)

            try:
                self.run_jobs(self.jobs, self.results, update, prepared, timing.by_arch)
            finally:
                line.close()
        path = self.write_tables(self.study, self.rows, self.results, self.out)
        if self.timing is not None:
            self.timing.wall_s = time.perf_counter() - self.timing.t0
            self.timing.write(self.out / TIMING)
        return path

    def summarize(self) -> Any:
        """:func:`summarize` of this run's ``out``, its time added to ``timing.json``."""
        t0 = time.perf_counter()
        written = summarize(self.out)
        if self.timing is not None:
            self.timing.summary_s = time.perf_counter() - t0
            self.timing.write(self.out / TIMING)
        return written


class StudyTiming:
    """``DIR/timing.json`` of one invocation of a study (only the work it did: a rerun that
    resumes reports its own): the driver's compile seconds, the workers' seconds and
    robot-steps per phase (:data:`~anticipate.studies.jobs.PHASES`), overall and by
    architecture, and the wall time and rate of the whole, from the start of compiling to the
    summary."""

    def __init__(self, executor: Executor, batch: int, jobs: int, t0: float) -> None:
        self.executor, self.batch, self.jobs, self.t0 = executor, batch, jobs, t0
        self.compile_s = 0.0  # set when the kernels are compiled
        self.by_arch: dict[str, dict[str, list[float]]] = {}
        self.summary_s = 0.0
        self.wall_s = 0.0  # from compiling to results.csv, set when the jobs are done

    def as_dict(self) -> dict[str, Any]:
        def entry(sec: float, steps: float) -> dict[str, Any]:
            return {"worker_seconds": round(sec, 3), "robot_steps": int(steps),
                    "robot_steps_per_worker_s": round(steps / sec, 1) if sec > 0 else 0.0}

        phases = {}
        for p in PHASES:
            got = [a[p] for a in self.by_arch.values() if p in a]
            phases[p] = entry(sum(g[0] for g in got), sum(g[1] for g in got))
        steps = sum(v["robot_steps"] for v in phases.values())
        wall = self.wall_s + self.summary_s
        return {"executor": self.executor.name, "workers": self.executor.workers,
                "batch": self.batch, "jobs_run": self.jobs,
                "compile_s": round(self.compile_s, 3), "phases": phases,
                "archs": {a: {p: entry(*v) for p, v in ph.items()}
                          for a, ph in sorted(self.by_arch.items())},
                "summary_s": round(self.summary_s, 3),
                "total": {"seconds": round(wall, 3), "robot_steps": steps,
                          "robot_steps_per_s": round(steps / wall, 1) if wall > 0 else 0.0}}

    def write(self, path: Path) -> None:
        files.atomic_write_text(path, json.dumps(self.as_dict(), indent=1) + "\n")


def batches(todo: list[Job], workers: int, most: int = MAX_BATCH) -> list[tuple[Job, ...]]:
    """``todo`` cut into the batches a worker runs together
    (:func:`~anticipate.studies.jobs.run_batch`): the jobs of one cell and architecture (one
    label prefix: they differ in seed only, so they evolve in lockstep), in batches of nearly
    equal size, at most ``most`` jobs and small enough that every one of ``workers`` gets
    work.  ``most`` 1: one job a task."""
    groups: dict[str, list[Job]] = {}
    for j in todo:
        groups.setdefault(j.label.rsplit("/", 1)[0], []).append(j)
    size = max(1, min(most, -(-len(todo) // max(1, workers))))
    out: list[tuple[Job, ...]] = []
    for g in groups.values():
        k = -(-len(g) // size)  # chunks of this group, sizes differing by one at most
        out += [tuple(g[i::k]) for i in range(k)]
    return out


def run_jobs(executor: Executor, jobs: dict[tuple[str, int], Job], todo: list[Job], *,
             batch: int = MAX_BATCH, timing: dict | None = None) -> Iterator[dict[str, Any]]:
    """Run ``todo`` (some of ``jobs``, by key) on ``executor``, in :func:`batches` of up to
    ``batch`` jobs a worker; yield each result as its job ends: the job's result (its
    ``result.json`` written here when the worker's machine does not share DIR), or
    ``{"error", "job", "config_hash", "seed"}`` for a job that failed.

    Two passes: first every job but its extended life, then the extended lives of the
    crash-free champions, pooled across the jobs (a lone extended life fills one lane of 16).
    A job yields once, when it is whole.  ``timing`` (``{}``) collects the workers' seconds and
    robot-steps by architecture and phase (:data:`~anticipate.studies.jobs.PHASES`)."""
    workers = executor.slots
    first = [dataclasses.replace(j, extended_epochs=0) for j in todo]
    failed = set()
    for r in _run_batches(executor, jobs, batches(first, workers, batch), timing):
        if "error" in r:
            failed.add((r["config_hash"], r["seed"]))
            yield r
        elif finished(jobs[(r["config_hash"], r["seed"])], r):
            yield r
    rest = [j for j in todo if j.key not in failed and not finished(j, read_result(j.run_dir))]
    yield from _run_batches(executor, jobs, batches(rest, workers, MAX_EXTENDED_BATCH), timing)


def _run_batches(executor: Executor, jobs: dict[tuple[str, int], Job],
                 todo: list[tuple[Job, ...]], timing: dict | None) -> Iterator[dict[str, Any]]:
    """One pass of :func:`run_jobs`: each result of each batch, as its batch ends."""
    if not todo:
        return
    out = executor.map(run_batch_safely, todo)
    try:
        for got in out:
            if isinstance(got, JobFailed):
                got = {"results": [{"error": got.error, "job": j.label,
                                    "config_hash": j.config_hash, "seed": j.seed}
                                   for j in got.job], "timing": {}}
            if timing is not None:
                add_timing(timing, got["timing"])
            for r in got["results"]:
                job = None if "error" in r else jobs[(r["config_hash"], r["seed"])]
                if job is not None and read_result(job.run_dir) != r:  # a worker elsewhere
                    p = Path(job.run_dir) / "result.json"
                    p.parent.mkdir(parents=True, exist_ok=True)
                    files.atomic_write_text(p, result_text(r))
                yield r
                if job is not None:  # the caller has taken it in: a test's stop of the driver
                    faults.at("result", job.label)
    finally:
        out.close()


def add_timing(into: dict, timing: dict) -> None:
    """Add a batch's ``timing`` (architecture -> phase -> [seconds, robot-steps]) to ``into``."""
    for arch, phases in timing.items():
        for phase, (sec, steps) in phases.items():
            acc = into.setdefault(arch, {}).setdefault(phase, [0.0, 0])
            acc[0] += sec
            acc[1] += steps


def jobs_failed(errors: list[dict[str, Any]], total: int, jobs_dir: Path) -> files.RunError:
    """The one-line error of a run in which ``errors`` of ``total`` jobs failed."""
    e = errors[0]
    return files.RunError(f"{len(errors)} of {total} jobs failed (first: {e['job']}: "
                          f"{e['error']}); the others are kept in {jobs_dir}; fix it and rerun "
                          "the command")


def _import_summary_meanwhile() -> None:
    """Import the summary's modules (scipy.stats, matplotlib: seconds) on a thread while the
    workers run the jobs, not after them; and the summary that runs is then the code of the
    study's start, even when the source changes meanwhile."""
    if importlib.util.find_spec("anticipate.studies.summary") is not None:
        threading.Thread(target=importlib.import_module, args=("anticipate.studies.summary",),
                         name="anticipate-import-summary", daemon=True).start()


def summarize(out: str | Path) -> Any:
    """The statistics and figures of ``out`` (``anticipate.studies.summary.summarize``),
    when that module is there; else None."""
    if importlib.util.find_spec("anticipate.studies.summary") is None:
        return None
    return importlib.import_module("anticipate.studies.summary").summarize(Path(out))


def run_study(path: str | Path, out: str | Path, executor: str = "local",
              workers: int | None = None, address: str | None = None, runs_: int | None = None,
              overrides: list[str] = (), progress: bool = True,
              batch: int = MAX_BATCH) -> Path:
    """Run a study into ``out``: what ``anticipate study`` does; returns results.csv's path.

    Loads the study (:func:`anticipate.studies.spec.load_study`), runs every job that is not
    finished in ``out`` yet on the executor, then writes the summary (summary.md,
    summary.csv, comparisons.csv) and the figures.  A job is one (cell, architecture, seed):
    its evolution, its long life and, as the file asks, its frozen control, adaptation
    scenarios and extended life; its result does not depend on the executor or on the number
    of workers.  The same call again skips the finished jobs, so a stopped study resumes.

    :param path: a shipped study's name (``anticipate study --list``: ``"smoke"``,
        ``"paper-100"``, ...) or the path of a study file.
    :param out: the study's directory (created; refused when it holds another study).
    :param executor: where the jobs run: ``"local"`` (worker processes on this machine),
        ``"inline"`` (this process) or ``"ray"`` (:mod:`anticipate.studies.executors`).
    :param workers: jobs at a time; None: one a core (with ``address``: the cluster's CPUs).
    :param address: with ``"ray"``, a running cluster (``"auto"``, ``"ray://HOST:10001"``);
        None starts a local Ray instance.
    :param runs_: seeds 1..N per (cell, architecture), instead of the file's ``runs``.
    :param overrides: ``section.key=value`` settings of every cell, added to the file's
        ``[set]`` (as ``--set``).
    :param progress: print a progress line.
    :param batch: the most jobs a worker runs together, in lockstep (``--batch``).
    :returns: the path of ``out/results.csv``.

    From Python::

        import anticipate
        anticipate.run_study("smoke", "runs/smoke", workers=2)
    """
    from anticipate.studies.executors import get_executor
    from anticipate.studies.spec import load_study

    study = load_study(path, runs=runs_, overrides=overrides)
    with StudyRun(study, out, get_executor(executor, workers, address), progress,
                  batch) as run:
        csv_path = run.run()
        run.summarize()
    return csv_path
