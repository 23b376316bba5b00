"""The paper's protocols: evaluation during evolution (§2.1), evolution, final re-evaluation.

Every random number here comes from named coordinates through
:class:`numpy.random.SeedSequence` (:func:`anticipate.sim.rng.life_keys`):

==========================  =============================================================
stream                      coordinates
==========================  =============================================================
starts of generation g      (seed, STARTS, g): one key shared by the generation when
                            ``evolution.common_starts`` (all individuals meet the same
                            start draws), else one per individual
sensor noise of generation  (seed, NOISE, g), one key per individual
re-evaluation starts        (seed, REEVAL_STARTS): one key per life, shared by individuals
                            when ``common_starts``
re-evaluation noise         (seed, REEVAL_NOISE, individual), one key per life
variation (mutation, ...)   inside :mod:`anticipate.evolution` (seed, ES stream, g); the
                            same for CMA-ES's and OpenAI-ES's samples (their own sub-streams)
==========================  =============================================================

Every optimizer (``evolution.algorithm``) is evaluated by these same lives: one life per
genome asked, in the generation's wall colour, with the generation's starts and noise;
so a run, interrupted and resumed or not, on any number of threads, gives the same bits.
"""

from __future__ import annotations

import contextlib
import threading
import time
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from anticipate import config as config_mod
from anticipate import controllers, faults, files, kernel
from anticipate.console import Meter, StatusLine
from anticipate.evolution import Optimizer, make_optimizer, optimizer_from_arrays
from anticipate.kernel import KernelParams, Lives
from anticipate.protocol import runs
from anticipate.protocol.lockstep import run_generations
from anticipate.protocol.runs import CHECKPOINT_SECONDS
from anticipate.sim.codes import COLOURS, DARK, WHITE
from anticipate.sim.rng import life_keys
from anticipate.sim.streams import (
    NOISE,
    REEVAL_NOISE,
    REEVAL_STARTS,
    STARTS,
)

GENERATION_COLUMNS = ["generation", "colour", "best", "mean", "median", "std", "evaluations"]


def colour_of(name: str) -> int:
    return DARK if name == "dark" else WHITE


def generation_colour(cfg: config_mod.Config, generation: int) -> int:
    """Wall colour of a generation: alternating every generation from ``first_colour``."""
    first = colour_of(cfg.evolution.first_colour)
    return first if generation % 2 == 0 else 1 - first


def _evaluation_lives(cfg: config_mod.Config, genomes: np.ndarray, generation: int) -> tuple:
    """(genomes, colours, start keys, noise keys) of a generation's lives."""
    n = genomes.shape[0]
    seed = cfg.run.seed
    colours = np.full((n, cfg.evolution.epochs), generation_colour(cfg, generation), np.int8)
    if cfg.evolution.common_starts:
        starts = np.repeat(life_keys((seed, STARTS, generation), 1), n)
    else:
        starts = life_keys((seed, STARTS, generation), n)
    noise = life_keys((seed, NOISE, generation), n)
    return genomes, colours, starts, noise


def _reevaluation_lives(cfg: config_mod.Config, population: np.ndarray) -> tuple:
    """(genomes, colours, start keys, noise keys) of the final re-evaluation's lives:
    individual i's lives are rows i*L .. i*L + L - 1."""
    ev = cfg.evolution
    n, L = population.shape[0], ev.final_lives
    seed = cfg.run.seed
    first = colour_of(ev.first_colour)
    life_colour = np.array([first if j % 2 == 0 else 1 - first for j in range(L)], np.int8)
    colours = np.repeat(np.tile(life_colour, n)[:, None], ev.epochs, axis=1)
    if ev.common_starts:
        starts = np.tile(life_keys((seed, REEVAL_STARTS), L), n)
    else:
        starts = life_keys((seed, REEVAL_STARTS), n * L)
    noise = np.concatenate([life_keys((seed, REEVAL_NOISE, i), L) for i in range(n)])
    return np.repeat(population, L, axis=0), colours, starts, noise


def run_batch(cfgs: list[config_mod.Config], batches: list[tuple],
              threads: int | None = None,
              params: list[KernelParams] | None = None) -> list[Lives]:
    """The lives of several runs in one kernel call: ``batches[j]`` = (genomes, colours,
    start keys, noise keys) of run ``cfgs[j]``, whose learning rate its lives get.  Returns
    each run's :class:`Lives`, equal to what a call of its own would give (a life's result
    depends on its genome and keys only).  The configs must share
    :func:`anticipate.kernel.batch_key`.  ``params``: each run's
    :meth:`KernelParams.from_config <anticipate.kernel.KernelParams.from_config>`, when the
    caller holds them already (an :class:`Evolution` computes its own once)."""
    params = params or [KernelParams.from_config(c) for c in cfgs]
    ctrl = controllers.get(cfgs[0].controller.arch)
    sizes = [len(b[0]) for b in batches]
    rates = np.concatenate([np.tile(p.rates, (k, 1)) for p, k in zip(params, sizes, strict=True)])
    genomes, colours, starts, noise = (np.concatenate([b[i] for b in batches]) for i in range(4))
    res = kernel.run_lives(ctrl, genomes, colours, starts, noise, params[0],
                             threads=cfgs[0].run.threads if threads is None else threads,
                             learning_rates=rates)
    out, lo = [], 0
    for k in sizes:
        sl = slice(lo, lo + k)
        out.append(Lives(res.outcome[sl], res.step[sl], res.fitness[sl], res.error[sl],
                         res.weight_norm[sl], res.final_weights[sl], res.traces[:0],
                         int(res.step[sl].sum(dtype=np.int64)), res.score[sl]))
        lo += k
    return out


def evaluate(cfg: config_mod.Config, genomes: np.ndarray, generation: int,
             threads: int | None = None) -> Lives:
    """One life of ``evolution.epochs`` epochs per genome, in the generation's wall colour
    (paper §2.1); fitness of a life = sum of its epochs' ``T - t``."""
    return run_batch([cfg], [_evaluation_lives(cfg, genomes, generation)], threads)[0]


def evaluate_batch(cfgs: list[config_mod.Config], genomes: list[np.ndarray],
                   generations: list[int], threads: int | None = None,
                   params: list[KernelParams] | None = None) -> list[Lives]:
    """:func:`evaluate` of several runs (one generation each) in one kernel call
    (``threads``: its kernel threads; None: the first config's ``run.threads``; ``params``:
    as :func:`run_batch`'s)."""
    return run_batch(cfgs, [_evaluation_lives(c, g, gen)
                            for c, g, gen in zip(cfgs, genomes, generations, strict=True)],
                     threads, params)


def reevaluate(cfg: config_mod.Config, population: np.ndarray) -> np.ndarray:
    """Each individual lives ``final_lives`` independent lives of ``epochs`` epochs, the wall
    colour alternating by life from ``first_colour`` (docs/assumptions.md); returns
    fitness[individual, life]."""
    return reevaluate_batch([cfg], [population])[0]


def reevaluate_batch(cfgs: list[config_mod.Config], populations: list[np.ndarray],
                     params: list[KernelParams] | None = None) -> list[np.ndarray]:
    """:func:`reevaluate` of several runs in one kernel call (``params``: as
    :func:`run_batch`'s)."""
    lives = run_batch(cfgs, [_reevaluation_lives(c, p)
                             for c, p in zip(cfgs, populations, strict=True)], params=params)
    return [lv.life_fitness.reshape(len(p), c.evolution.final_lives)
            for c, p, lv in zip(cfgs, populations, lives, strict=True)]


class Progress:
    """One status line on stderr: generation, fitness, wall colour, ETA (a line at every tenth
    of the total when stderr is no terminal)."""

    def __init__(self, total: int, label: str, enabled: bool = True) -> None:
        self.total, self.label, self.enabled = total, label, enabled
        self.line = StatusLine(enabled, width=100)
        self.meter: Meter | None = None  # started at the first update: resumed work not timed

    def update(self, done: int, text: str) -> None:
        if not self.enabled:
            return
        if self.meter is None:
            self.meter = Meter(self.total, done - 1)
        eta = self.meter.left(done) or 0.0
        self.line.show(f"{self.label} {done}/{self.total} | {text} | ETA {eta:5.1f} s",
                       due=done == self.total or done % max(1, self.total // 10) == 0)

    def close(self) -> None:
        self.line.close()


@dataclass
class EvolveResult:
    champion: runs.Champion
    rows: np.ndarray        # generations.csv as a (generations, 7) array
    out: Path


def _checkpoint_arrays(opt: Optimizer, rows: list[list[float]], cfg_hash: str) -> dict:
    """The optimizer's state (as plain arrays, prefixed ``es_``), the rows and the config's
    hash: everything a resumed run needs, nothing pickled."""
    arrays = {f"es_{k}": v for k, v in opt.state.as_arrays().items()}
    arrays["rows"] = np.array(rows, dtype=np.float64).reshape(-1, len(GENERATION_COLUMNS))
    arrays["config_hash"] = np.array(cfg_hash)
    return arrays


def _generation_cells(r) -> list:
    """A row of generations.csv as its cells (the checkpoint stores it as floats)."""
    return [int(r[0]), COLOURS[int(r[1])], float(r[2]), float(r[3]), float(r[4]), float(r[5]),
            int(r[6])]


def _write_generations(out: Path, rows: np.ndarray, durable: bool = True) -> None:
    files.write_csv(out / "generations.csv", GENERATION_COLUMNS,
                    [_generation_cells(r) for r in rows], durable)


TIMING_HEADER = "generation,seconds,robot_steps"


def _read_timing(path: Path, generations: int) -> list[str]:
    """The rows of timing.csv for the first ``generations`` generations (those a resumed run
    keeps; a row for a generation the checkpoint does not hold is dropped).  Rows of an older
    timing.csv without the robot_steps column are kept as they are."""
    try:
        lines = files.read_input_text(path, "timing table").splitlines()[1:]
    except OSError:
        return []
    keep = []
    for line in lines:
        g, _, rest = line.partition(",")
        if g.isdigit() and int(g) == len(keep) and int(g) < generations and rest:
            keep.append(line)
    return keep


def _timing_text(rows: list[str]) -> str:
    return "\n".join([TIMING_HEADER, *rows]) + "\n"


class Evolution:
    """One evolution run between generations: its run directory, ES and rows (``evolve``'s
    body, so that :func:`evolve_batch` can step several runs in one kernel call).

    ``ask()`` gives the genomes of the next generation; ``tell(X, lives, seconds)`` selects,
    then writes the generation's row, timing and checkpoint atomically; ``finish(scores)``
    writes the re-evaluation and the champion.  A run stepped alone or inside a batch writes
    the same bytes (``timing.csv`` aside: wall-clock seconds)."""

    def __init__(self, cfg: config_mod.Config, out: str | Path, *, resume: bool = False,
                 force: bool = False, options: bool = True,
                 checkpoint_s: float = CHECKPOINT_SECONDS) -> None:
        if not checkpoint_s >= 0:
            raise ValueError(f"checkpoint_s {checkpoint_s} must be >= 0 (seconds)")
        ctrl = controllers.get(cfg.controller.arch)
        # once a run; a bad sensors.table_file fails here, before the run directory is made
        self.params = KernelParams.from_config(cfg)
        self.cfg = cfg
        # the run's identity: the config without the settings that change no result
        # (run.threads); a run directory that stored them (an older one) resumes too
        cfg_toml = config_mod.to_toml(config_mod.identity(cfg))
        self.cfg_hash = config_mod.config_hash(cfg)
        accepted = {self.cfg_hash, *_stored_hashes(Path(out))}
        self.out = out = runs.prepare_run_dir(out, cfg_toml, resume=resume, force=force,
                                              options=options)
        self.ckpt = ckpt = out / "checkpoint.npz"
        start_over = ("delete it and resume again to start this run over from generation 0, "
                      "or restore the run's own checkpoint")
        if resume and ckpt.exists():
            try:
                d = files.load_npz(ckpt, ("rows", "config_hash", "es_generation"), "checkpoint")
            except files.RunError as e:
                why = str(e).split("; rerun or resume")[0]
                raise files.RunError(f"{why}; {start_over}") from None
            if str(d["config_hash"]) not in accepted:
                raise files.RunError(f"checkpoint {ckpt} belongs to another config "
                                     f"(hash {d['config_hash']}, this run {self.cfg_hash}); "
                                     f"{start_over}")
            arrays = {k[3:]: v for k, v in d.items() if k.startswith("es_")}
            try:
                self.es: Optimizer = optimizer_from_arrays(cfg, arrays, ctrl.n_genes)
            except (ValueError, KeyError) as e:
                why = f"lacks {e}" if isinstance(e, KeyError) else str(e)
                raise files.RunError(f"checkpoint {ckpt}: {why}; {start_over}") from None
            self.rows = d["rows"].tolist()
        else:
            self.es = make_optimizer(cfg, ctrl.n_genes)
            self.rows = []
        _write_generations(out, np.array(self.rows).reshape(-1, len(GENERATION_COLUMNS)))
        self.timing = out / "timing.csv"
        self.times = _read_timing(self.timing, len(self.rows))
        files.atomic_write_text(self.timing, _timing_text(self.times))
        self.checkpoint_s = checkpoint_s
        self.saved = self.es.generation  # generations in checkpoint.npz
        self._saved_at = time.monotonic()
        self._failed = False

    @property
    def generation(self) -> int:
        return self.es.generation

    @property
    def done(self) -> bool:
        return self.es.generation >= self.cfg.evolution.generations

    def ask(self) -> np.ndarray:
        return self.es.ask()

    def tell(self, X: np.ndarray, lives: Lives, seconds: float) -> dict[str, float]:
        """Select from this generation's ``lives`` (of the genomes ``X``), then write: the
        checkpoint when ``checkpoint_s`` seconds have passed since the last one (or this is
        the last generation), and the generation's rows of generations.csv and timing.csv."""
        with files.deferred_signals():  # Ctrl-C lands between generations, never inside one
            g = self.es.generation
            m = self.es.tell(X, lives.life_fitness.astype(np.float64))
            colour = generation_colour(self.cfg, g)
            self.rows.append([g, colour, m["best"], m["mean"], m["median"], m["std"],
                              m["evaluations"]])
            self.times.append(f"{g},{seconds:.6f},{lives.robot_steps}")
            due = self.done or time.monotonic() - self._saved_at >= self.checkpoint_s
            if due:
                self._write_checkpoint()
            # rebuilt from the checkpoint on resume / informative: appended, no fsync
            files.append_csv_row(self.out / "generations.csv", _generation_cells(self.rows[-1]))
            files.append_text(self.timing, self.times[-1] + "\n")
        if due:
            faults.at("checkpoint", self.ckpt)  # a test's kill or Ctrl-C after this checkpoint
        m["colour"] = colour
        return m

    def _write_checkpoint(self) -> None:
        self._failed = True  # until the write is through: save() does not try it again
        files.save_npz(self.ckpt, _checkpoint_arrays(self.es, self.rows, self.cfg_hash))
        self.saved, self._saved_at, self._failed = self.es.generation, time.monotonic(), False

    def save(self) -> None:
        """Write the checkpoint now if generations were told since the last one: what an
        interrupted run (Ctrl-C, SIGTERM, an error) does before it stops, so that it loses no
        finished generation.  (The ES's state between ``ask`` and ``tell`` is the state after
        the last ``tell``: ``ask`` is idempotent.)  Not after a checkpoint write failed (a full
        disk): the older checkpoint stays, and so does that error."""
        if self.es.generation != self.saved and not self._failed:
            with files.deferred_signals():
                self._write_checkpoint()

    def population(self) -> np.ndarray:
        """What the final re-evaluation scores: the ES's parents; CMA-ES's and OpenAI-ES's
        mean followed by the last generation's samples, best first."""
        return self.es.final_population()

    def finish(self, scores: np.ndarray) -> EvolveResult:
        _write_generations(self.out, np.array(self.rows))  # durable, before the champion
        champ = write_champion(self.cfg, self.population(), scores, self.out)
        return EvolveResult(champ, np.array(self.rows), self.out)


def _stored_hashes(out: Path) -> tuple[str, ...]:
    """The hashes a checkpoint of the run stored in ``out`` may hold
    (:func:`anticipate.config.hashes` of its config.toml); none when there is none, or it
    does not parse (then :func:`~anticipate.protocol.runs.prepare_run_dir` says why)."""
    try:
        return config_mod.hashes(config_mod.from_toml(
            files.read_input_text(out / "config.toml", "config file")))
    except (OSError, ValueError, config_mod.ConfigError):
        return ()


@contextlib.contextmanager
def _saved_on_exit(batch: list[Evolution]) -> Iterator[None]:
    """On any exception (Ctrl-C, SIGTERM, a full disk, a bug), each run's finished generations
    go to its checkpoint before the exception goes on (a failing save, e.g. on the same full
    disk, leaves the older checkpoint and the first error stands)."""
    try:
        yield
    except BaseException:
        for r in batch:
            with contextlib.suppress(Exception):
                r.save()
        raise


def evolve(cfg: config_mod.Config, out: str | Path, *, resume: bool = False,
           force: bool = False, progress: bool = True,
           stop_after: int | None = None, options: bool = True,
           checkpoint_s: float = CHECKPOINT_SECONDS) -> EvolveResult | None:
    """Evolve ``cfg.controller.arch`` with ``cfg.run.seed`` into the run directory ``out``.

    Writes config.toml, then after every generation its rows of generations.csv and timing.csv
    and, every ``checkpoint_s`` seconds and after the last generation, checkpoint.npz; then
    the final re-evaluation (reevaluation.csv, champion.npz).  With ``resume`` it goes on
    from the checkpoint; the files come out byte-identical to an uninterrupted run.
    ``stop_after`` stops after that many generations (a test hook; returns None).
    ``options``: whether an error about ``out`` may advise ``evolve``'s flags (False: a
    study's job, :func:`anticipate.protocol.runs.prepare_run_dir`).
    """
    run = Evolution(cfg, out, resume=resume, force=force, options=options,
                    checkpoint_s=checkpoint_s)
    ev = cfg.evolution
    bar = Progress(ev.generations, f"evolve {cfg.controller.arch} seed {cfg.run.seed}", progress)
    done_now = 0
    with _saved_on_exit([run]):
        while not run.done:
            if stop_after is not None and done_now >= stop_after:
                run.save()
                bar.close()
                return None
            g = run.generation
            t0 = time.perf_counter()
            X = run.ask()
            m = run.tell(X, evaluate_batch([cfg], [X], [g], params=[run.params])[0],
                         time.perf_counter() - t0)
            done_now += 1
            bar.update(g + 1, f"{COLOURS[int(m['colour'])]:5s} best {m['best']:6.0f} "
                              f"mean {m['mean']:7.1f}")
    bar.close()
    return run.finish(reevaluate_batch([cfg], [run.population()], [run.params])[0])


def kernel_threads(cfg: config_mod.Config) -> int:
    """The kernel threads a run may use: ``run.threads``, 0 meaning every core numba has."""
    cores = kernel.default_threads()
    return min(cfg.run.threads or cores, cores)


def evolve_batch(cfgs: list[config_mod.Config], outs: list[str | Path], *,
                 resume: bool | list[bool] = False, progress: bool = True,
                 label: str | None = None, options: bool = True,
                 checkpoint_s: float = CHECKPOINT_SECONDS) -> list[EvolveResult]:
    """Evolve several runs in lockstep: each generation, the lives of every run go into one
    kernel call, so the lanes stay busy (a lane whose life ends takes the next life of any
    run); then each run's final re-evaluation, also in one call.

    Each run's files are byte-identical to the same run evolved alone by :func:`evolve`
    (every life's result is a function of its own genome and keys only; ``timing.csv`` aside,
    which holds each run's share of the wall time by robot-steps).  The configs must share
    :func:`anticipate.kernel.batch_key` (seeds and learning rates may differ); runs may be
    at different generations (resumed).  ``options``, ``checkpoint_s``: as :func:`evolve`'s."""
    if not cfgs:
        return []
    if len({kernel.batch_key(c) for c in cfgs}) != 1:
        raise ValueError("evolve_batch: the configs differ in more than seed and learning rate")
    resumes = resume if isinstance(resume, list) else [resume] * len(cfgs)
    batch = [Evolution(c, o, resume=r, options=options, checkpoint_s=checkpoint_s)
             for c, o, r in zip(cfgs, outs, resumes, strict=True)]
    total = max(c.evolution.generations for c in cfgs)
    bar = Progress(total, label or f"evolve {cfgs[0].controller.arch} x{len(cfgs)} runs", progress)
    shown = threading.Lock()  # the progress line, from every thread of run_generations

    def generation(live: list[Evolution], threads: int) -> None:
        """One generation of each of ``live``, in one kernel call on ``threads`` threads
        (0: the configs' own ``run.threads``)."""
        t0 = time.perf_counter()
        asks = [r.ask() for r in live]
        lives = evaluate_batch([r.cfg for r in live], asks, [r.generation for r in live],
                               threads or None, [r.params for r in live])
        seconds = time.perf_counter() - t0
        steps = sum(lv.robot_steps for lv in lives) or 1
        for r, X, lv in zip(live, asks, lives, strict=True):
            r.tell(X, lv, seconds * lv.robot_steps / steps)
        with shown:
            best = max(r.rows[-1][2] for r in batch if r.rows)
            bar.update(min(r.generation for r in batch),
                       f"{sum(not r.done for r in batch)} runs, best {best:6.0f}")

    with _saved_on_exit(batch):
        # on several kernel threads, as many Python threads each take a share of the runs
        # (lockstep.run_generations): the ES of one overlaps the kernels of the others
        run_generations(batch, generation, kernel_threads(cfgs[0]))
    bar.close()
    scores = reevaluate_batch([r.cfg for r in batch], [r.population() for r in batch],
                              [r.params for r in batch])
    return [r.finish(sc) for r, sc in zip(batch, scores, strict=True)]


def write_champion(cfg: config_mod.Config, population: np.ndarray, scores: np.ndarray,
                   out: Path) -> runs.Champion:
    """The champion by re-evaluation ``scores[individual, life]``: reevaluation.csv and
    champion.npz."""
    by = scores.mean(axis=1) if cfg.evolution.champion_by == "mean" else scores.max(axis=1)
    best = int(np.argmax(by))  # ties: the first (the best-ranked parent)
    header = ["individual", "mean", "max", "min"] + [f"life{j}" for j in range(scores.shape[1])]
    rows = [[i, float(scores[i].mean()), int(scores[i].max()), int(scores[i].min()),
             *[int(v) for v in scores[i]]] for i in range(scores.shape[0])]
    files.write_csv(out / "reevaluation.csv", header, rows)
    champ = runs.Champion(
        genome=population[best].copy(), arch=cfg.controller.arch,
        config=config_mod.identity(cfg),
        config_hash=config_mod.config_hash(cfg), scores=scores[best].astype(np.float64),
        score=float(by[best]), seed=cfg.run.seed, path=str(out / "champion.npz"))
    runs.save_champion(out / "champion.npz", champ)
    return champ
