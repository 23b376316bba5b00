"""One job of a study: one (config, seed) evolved, re-evaluated and lived long.

A job is a pure function of its identity, the resolved config (which holds the architecture
and the seed): :func:`run_job` gives the same result wherever and however often it runs.
Its run directory ``DIR/jobs/<cell>/<arch>/seedNN/`` holds::

    config.toml, generations.csv, timing.csv, checkpoint.npz, reevaluation.csv, champion.npz
                        the evolution run (as ``anticipate evolve`` writes it)
    long.npz            the champion's long life: ``long_epochs`` epochs, ``alternate:switch``
    frozen.npz          the same life with learning frozen (``frozen_control``)
    extended.npz        a crash-free champion's extended life (``extended_epochs`` > 0)
    scenario_<name>.npz the champion's life in each adaptation scenario of Fig. 5, learning on
                        (``scenarios``: :func:`scenario_schedules`)
    result.json         the job's row of results.csv (:data:`~anticipate.studies.results.
                        RESULT_KEYS`), and with the
                        scenarios their crashes per window of :data:`SCENARIO_WINDOW` epochs
                        (``scenarios``: :func:`scenario_entry`), written last

Every file is written atomically; a job that is stopped (a killed worker, Ctrl-C) and run
again resumes from its evolution checkpoint and its lives' ``.partial.npz`` files, and a job
whose ``result.json`` exists returns it without work (:func:`finished`: one that lacks the
scenarios a job asks for is not finished, and the job lives them).  The long life of the job
with seed S meets the start draws of ``anticipate longrun champion.npz --seed S`` (the same
life); its scenario lives are lived with the same keys (``seed=S``), in the same kernel calls
as the long life and its frozen control.

The first step of a job makes sure the kernels it needs are compiled on its machine, once per
machine: :func:`~anticipate.kernel.compile_lock.ensure_compiled` holds an exclusive lock in
numba's cache directory while compiling, so the other workers of the machine wait for that
one compile.  Which variants those are, and which jobs share kernel calls, the job's config says
(:func:`anticipate.kernel.config_variants`, :func:`anticipate.kernel.batch_key`).
"""

from __future__ import annotations

import json
import os
import traceback
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path
from typing import Any

from anticipate import config as config_mod
from anticipate import faults, files
from anticipate.console import PhaseTimer
from anticipate.protocol.runs import CHECKPOINT_SECONDS
from anticipate.studies.results import RESULT_KEYS

__all__ = ["PHASES", "Job", "finished",
           "new_timing", "run_batch", "run_batch_safely", "run_job", "run_job_safely",
           "read_result", "scenario_schedules"]

#: the keys of a result that results.csv leaves out (in result.json when the job has them)
OPTIONAL_KEYS = ("scenarios",)

#: the adaptation scenarios (paper §4.3, Fig. 5) as ``reproduce`` lives them at its paper scale
#: (:func:`scenario_schedules`): lives of 1000 epochs, the walls switching after the first 100,
#: crashes counted per window of 50 epochs.  Whatever a study's ``long_epochs``: the paper's
#: figure is of 1000-epoch lives.
SCENARIO_EPOCHS, SCENARIO_SWITCH, SCENARIO_WINDOW = 1000, 100, 50


@dataclass(frozen=True)
class Job:
    """What a worker needs to run one job: its config and the study's protocol, plain data
    (it is pickled to the worker).  Everything the config decides (the architecture, the
    seed, the kernel variants, which jobs share kernel calls) is read from the config."""

    config: config_mod.Config  # the resolved config (arch and seed included): its identity
    run_dir: str            # absolute
    long_epochs: int
    schedule: str           # of the long and extended lives
    frozen_control: bool
    extended_epochs: int
    workdir: str            # where relative paths (sensors.table_file) are read from
    label: str = ""         # "c00/aaa/seed01", for messages
    #: the adaptation scenarios the champion lives, (name, schedule), each SCENARIO_EPOCHS long
    scenarios: tuple[tuple[str, str], ...] = ()
    #: seconds between its evolution's checkpoints (``--checkpoint-seconds``); not part of its
    #: identity: results do not depend on it
    checkpoint_s: float = CHECKPOINT_SECONDS

    @cached_property
    def config_hash(self) -> str:
        return config_mod.config_hash(self.config)

    @property
    def arch(self) -> str:
        return self.config.controller.arch

    @property
    def seed(self) -> int:
        return self.config.run.seed

    @property
    def key(self) -> tuple[str, int]:
        """The job's identity: equal keys, equal results."""
        return (self.config_hash, self.seed)


def read_result(run_dir: str | Path) -> dict[str, Any] | None:
    """The ``result.json`` in ``run_dir``, or None when there is none (yet)."""
    p = Path(run_dir) / "result.json"
    try:
        return json.loads(files.read_input_text(p, "job result"))
    except FileNotFoundError:
        return None
    except (OSError, ValueError):
        return None  # unreadable: the job runs again and rewrites it


def result_text(result: dict[str, Any]) -> str:
    """``result.json``: :data:`RESULT_KEYS`, then the :data:`OPTIONAL_KEYS` it has."""
    keys = (*RESULT_KEYS, *(k for k in OPTIONAL_KEYS if k in result))
    return json.dumps({k: result[k] for k in keys}, indent=1) + "\n"


def finished(job: Job, result: dict[str, Any] | None) -> bool:
    """Whether ``result`` (a ``result.json`` read back, or None) is ``job``'s, whole: its
    identity, the frozen control and the extended life when the job asks for them, and the
    crashes of every scenario it asks for.  A job found not whole resumes from its files
    (its evolution and long life are kept) and adds what is missing."""
    if result is None or (result.get("config_hash"), result.get("seed")) != job.key:
        return False
    if job.frozen_control and result.get("frozen_crashes") is None:
        return False  # a study that turned the frozen control on
    if (job.extended_epochs > 0 and result.get("crash_free") == "yes"
            and result.get("extended_epochs") != job.extended_epochs):
        return False  # a crash-free champion whose extended life is not this long
    have = result.get("scenarios")
    return not job.scenarios or (isinstance(have, dict)
                                 and all(name in have for name, _ in job.scenarios))


def scenario_schedules() -> tuple[tuple[str, str], ...]:
    """The adaptation scenarios of a study's jobs, (name, schedule): ``reproduce``'s at its
    paper scale (:func:`anticipate.protocol.reproduce.scenarios`), whose lengths are
    :data:`SCENARIO_EPOCHS` and :data:`SCENARIO_SWITCH`."""
    from anticipate.protocol import reproduce

    scale = reproduce.SCALES["paper"]
    if (scale.scenario_epochs, scale.phase, scale.window) != (SCENARIO_EPOCHS, SCENARIO_SWITCH,
                                                              SCENARIO_WINDOW):
        raise RuntimeError("reproduce's paper scale and the studies' scenarios disagree")
    return tuple(reproduce.scenarios(scale).items())


def scenario_entry(table: dict, schedule: str) -> dict[str, Any]:
    """What ``result.json`` keeps of one scenario life (a :func:`longlife.long_lives` table of
    one life): its schedule, length, window and crashes per window of :data:`SCENARIO_WINDOW`
    epochs (the last one shorter when the length is not a multiple)."""
    import numpy as np

    from anticipate import kernel

    crash = np.asarray(table["outcome"])[0] == kernel.CRASH
    starts = np.arange(0, crash.size, SCENARIO_WINDOW)
    counts = np.add.reduceat(crash.astype(np.int64), starts) if crash.size else []
    return {"schedule": schedule, "epochs": int(crash.size), "window": SCENARIO_WINDOW,
            "crashes": [int(c) for c in counts]}


def run_job(job: Job) -> dict[str, Any]:
    """Run ``job`` (or resume it) and return its result (:data:`RESULT_KEYS`, and
    ``scenarios`` when the job has them): :func:`run_batch` of the job alone."""
    return run_batch([job])[0]


#: the phases of a worker's time (:func:`run_batch`'s ``timing``; a study's ``timing.json``)
PHASES = ("compile", "evolve", "long_lives", "extended")


def new_timing() -> dict[str, dict[str, list[float]]]:
    """An empty ``timing`` for :func:`run_batch`: architecture -> phase -> [seconds,
    robot-steps]."""
    return {}


def _groups(items: list, key: Callable[[Any], Any]) -> list[list]:
    """``items`` grouped by ``key`` (groups in order of first appearance)."""
    out: dict[Any, list] = {}
    for it in items:
        out.setdefault(key(it), []).append(it)
    return list(out.values())


def run_batch(jobs: Sequence[Job], timing: dict | None = None) -> list[dict[str, Any]]:
    """Run (or resume) several jobs together and return their results, in order.

    The jobs' evolutions go in lockstep (:func:`~anticipate.protocol.experiments.evolve_batch`:
    a generation of every run in one kernel call), then every long life, frozen control and
    scenario life in shared kernel calls, then the crash-free champions' extended lives
    together: more lives in flight, busier lanes.  Jobs whose configs differ in more than seed
    and learning rate go in separate calls.  Each job's files and result are byte-identical to
    the job run alone (a life's result depends on its genome, keys and learning rate only), and
    each resumes from its own checkpoint and partial files.  ``timing`` (:func:`new_timing`)
    collects the seconds and robot-steps of each architecture's phases (:data:`PHASES`)."""
    from anticipate import kernel
    from anticipate.protocol import experiments, longlife, runs, stats

    meter = PhaseTimer(kernel.robot_steps_total, new_timing() if timing is None else timing)
    results: list[dict[str, Any] | None] = [read_result(j.run_dir) for j in jobs]
    todo = [i for i, j in enumerate(jobs) if not finished(j, results[i])]
    if not todo:
        return results  # type: ignore[return-value]
    first = jobs[todo[0]]
    if first.workdir and os.path.isdir(first.workdir) and os.getcwd() != first.workdir:
        os.chdir(first.workdir)  # a Ray worker starts elsewhere; relative paths are the driver's
    def variants(job: Job) -> tuple:
        return tuple(kernel.config_variants([job.config]))

    for group in _groups([jobs[i] for i in todo], variants):
        with meter.phase("compile", group[0].arch):
            ensure_compiled(kernel.config_variants(j.config for j in group))
    cfgs = {i: jobs[i].config for i in todo}
    for i in todo:
        job = jobs[i]
        Path(job.run_dir).mkdir(parents=True, exist_ok=True)
        # what a killed attempt at this job left mid-write (a long life's table, not only
        # the evolution's files, which Evolution clears when it resumes): the job is ours now
        files.remove_temp_files(job.run_dir)

    keys = {i: kernel.batch_key(cfgs[i]) for i in todo}  # which jobs share kernel calls

    # 1. evolution, in lockstep by batch key (a job whose champion exists has evolved)
    evolving = [i for i in todo if not (Path(jobs[i].run_dir) / "champion.npz").exists()]
    for group in _groups(evolving, keys.__getitem__):
        with meter.phase("evolve", jobs[group[0]].arch):
            experiments.evolve_batch([cfgs[i] for i in group], [jobs[i].run_dir for i in group],
                                     resume=True, progress=False, options=False,
                                     checkpoint_s=jobs[group[0]].checkpoint_s)
    champs = {i: runs.load_champion(jobs[i].run_dir, arch=jobs[i].arch, config=cfgs[i])
              for i in todo}

    # 2. the long lives, frozen controls and scenarios of every job, in shared kernel calls
    lives = {i: _job_lives(jobs[i], champs[i]) for i in todo}
    tables: dict[int, list[dict]] = {}
    for group in _groups(todo, keys.__getitem__):
        with meter.phase("long_lives", jobs[group[0]].arch):
            got = longlife.long_lives_batch([lv for i in group for lv in lives[i]],
                                            progress=False)
        for i in group:
            tables[i], got = got[:len(lives[i])], got[len(lives[i]):]
    rows = {i: _job_result(jobs[i], cfgs[i], champs[i], tables[i]) for i in todo}

    # 3. the crash-free champions' extended lives, together
    ext = [i for i in todo if rows[i]["crashes"] == 0 and jobs[i].extended_epochs > 0]
    for group in _groups(ext, keys.__getitem__):
        with meter.phase("extended", jobs[group[0]].arch):
            got = longlife.long_lives_batch(
                [longlife.LongLife([champs[i]], jobs[i].extended_epochs, jobs[i].schedule,
                                   Path(jobs[i].run_dir) / "extended.npz", seed=jobs[i].seed,
                                   label=f"extended life {jobs[i].label}") for i in group],
                progress=False)
        for i, t in zip(group, got, strict=True):
            rows[i]["extended_epochs"] = int(t["outcome"].shape[1])
            rows[i]["extended_crashes"] = int(stats.crash_summary(t["outcome"])["crashes"][0])
    for i in todo:
        files.atomic_write_text(Path(jobs[i].run_dir) / "result.json", result_text(rows[i]))
        results[i] = rows[i]
        faults.at("job", jobs[i].label)  # a test's kill between one job and the next
    return results  # type: ignore[return-value]


def ensure_compiled(variants: Sequence[Any]) -> bool:
    """The kernel ``variants``, compiled once on this machine
    (:func:`anticipate.kernel.compile_lock.ensure_compiled`, imported when a job runs: the
    summary imports this module, and no kernel)."""
    from anticipate.kernel import compile_lock

    return compile_lock.ensure_compiled(variants)


def _job_lives(job: Job, champ: Any) -> list:
    """The :class:`~anticipate.protocol.longlife.LongLife` tables of a job's champion: its long
    life, then its frozen control (``frozen_control``), then each scenario life."""
    from anticipate.protocol import longlife

    lives = [longlife.LongLife([champ], job.long_epochs, job.schedule,
                               Path(job.run_dir) / "long.npz", seed=job.seed,
                               label=f"long life {job.label}")]
    if job.frozen_control:
        lives.append(longlife.LongLife([champ], job.long_epochs, job.schedule,
                                       Path(job.run_dir) / "frozen.npz", seed=job.seed,
                                       learning=False, label=f"frozen control {job.label}"))
    for name, schedule in job.scenarios:
        lives.append(longlife.LongLife([champ], SCENARIO_EPOCHS, schedule,
                                       Path(job.run_dir) / f"scenario_{name}.npz",
                                       seed=job.seed, label=f"scenario {name} {job.label}"))
    return lives


def _job_result(job: Job, cfg: Any, champ: Any, tables: list[dict]) -> dict[str, Any]:
    """A job's result from its champion and :func:`_job_lives`' tables (the extended life's
    keys filled in after it)."""
    from anticipate.protocol import stats

    gens = files.read_csv(Path(job.run_dir) / "generations.csv")
    online_best = float(gens["best"][-1]) if len(gens.get("best", ())) else None
    long = tables[0]
    s = stats.crash_summary(long["outcome"], long["colour"], cfg.world.start_crash_steps,
                            long["step"])
    crashes = int(s["crashes"][0])
    first = s["first_crash_epoch"][0]
    frozen = (int(stats.crash_summary(tables[1]["outcome"])["crashes"][0])
              if job.frozen_control else None)
    result = {
        "arch": job.arch, "seed": job.seed, "config_hash": job.config_hash,
        "online_best": online_best, "reeval_score": float(champ.score),
        "crashes": crashes, "start_crashes": int(s["start_crashes"][0]),
        "targets": int(s["targets"][0]), "crash_free": "yes" if crashes == 0 else "no",
        "first_crash_epoch": None if first is None else int(first),
        "frozen_crashes": frozen, "extended_epochs": 0, "extended_crashes": None,
    }
    if job.scenarios:
        first_scenario = 2 if job.frozen_control else 1
        result["scenarios"] = {
            name: scenario_entry(t, schedule)
            for (name, schedule), t in zip(job.scenarios, tables[first_scenario:], strict=True)}
    return result


def _error(job: Job, e: BaseException) -> dict[str, Any]:
    from anticipate.files import RunError

    # a RunError is already the user's line; anything else says what it is
    last = (str(e) if isinstance(e, RunError)
            else traceback.format_exception_only(type(e), e)[-1].strip())
    return {"error": last, "job": job.label, "config_hash": job.config_hash, "seed": job.seed}


def run_job_safely(job: Job) -> dict[str, Any]:
    """:func:`run_job`, with an error returned as ``{"error": ..., "job": label}`` (so that
    one failing job does not stop the others; the study reports it at the end)."""
    try:
        return run_job(job)
    except Exception as e:  # noqa: BLE001 - reported with the job's name
        return _error(job, e)


def run_batch_safely(jobs: Sequence[Job]) -> dict[str, Any]:
    """:func:`run_batch` on a worker: ``{"results": [...], "timing": ...}``.  When the batch
    fails, each of its jobs is run alone (resuming what the batch did), so a failing job
    fails alone, as ``{"error": ..., "job": label, ...}``, and the others finish."""
    timing = new_timing()
    try:
        return {"results": run_batch(jobs, timing), "timing": timing}
    except Exception as e:  # noqa: BLE001 - the jobs alone say which one fails
        if len(jobs) == 1:
            return {"results": [_error(jobs[0], e)], "timing": timing}
        out = []
        for job in jobs:
            try:
                out.append(run_batch([job], timing)[0])
            except Exception as e:  # noqa: BLE001 - reported with the job's name
                out.append(_error(job, e))
        return {"results": out, "timing": timing}
