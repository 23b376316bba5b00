"""The paper's protocols: evaluation during evolution (§2.1), evolution, final re-evaluation.

Every random number here comes from named coordinates through
:class:`numpy.random.SeedSequence` (:func:`anticipate.rng.life_keys`):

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
variation (mutation, ...)   inside :mod:`anticipate.evolution` (seed, ES stream, g)
==========================  =============================================================

so a run, interrupted and resumed or not, on any number of threads, gives the same bits.
"""

from __future__ import annotations

import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from anticipate import config as config_mod
from anticipate import controllers, lifetime, runs, sensors
from anticipate.evolution import ESState, EvolutionStrategy
from anticipate.lifetime import KernelParams, Lives
from anticipate.rng import life_keys
from anticipate.codes import COLOURS, DARK, WHITE

STARTS, NOISE, REEVAL_STARTS, REEVAL_NOISE, LONG_STARTS, LONG_NOISE = range(1, 7)

GENERATION_COLUMNS = ["generation", "colour", "best", "mean", "median", "std", "evaluations"]


_TABLES: dict[tuple, sensors.SampleTable] = {}


def _load_table(path: str) -> sensors.SampleTable:
    """A sample table, read once per process (keyed by path, size and modification time)."""
    import os
    try:
        st = os.stat(path)
        key = (os.path.abspath(path), st.st_size, st.st_mtime_ns)
    except OSError:
        return sensors.load_sample(path)  # let the loader say what is wrong
    if key not in _TABLES:
        _TABLES[key] = sensors.load_sample(path)
    return _TABLES[key]


def kernel_params(cfg: config_mod.Config, learning: bool | None = None) -> KernelParams:
    """The kernel's view of a config; ``learning`` overrides ``controller.learning``."""
    w, s, c = cfg.world, cfg.sensors, cfg.controller
    learn = c.learning if learning is None else learning
    table = None
    if s.model == "table":
        try:
            table = _load_table(s.table_file)
        except sensors.SampleFileError as e:
            if e.line == 0:  # not readable at all
                why = str(e).split(": line 0: ", 1)[-1]
                raise runs.RunError(f"sensors.table_file {e.path}: {why}; allowed: the path of "
                                    "a readable EvoRobot .sample file") from None
            raise runs.RunError(f"malformed sensors.table_file {e}") from None
    return KernelParams(
        arena_width=w.arena_width, arena_height=w.arena_height, robot_radius=w.robot_radius,
        wheel_base=w.wheel_base, time_step=w.time_step, max_speed=w.max_speed,
        target_radius=w.target_radius, start_margin=w.start_margin, epoch_steps=w.epoch_steps,
        noise_sigma=s.noise_sigma, dark_factor=s.dark_factor,
        learning_rate=c.learning_rate if learn else 0.0,
        sensor_model=s.model, curve_params=tuple(s.curve_params), table=table,
        precision=cfg.run.precision,
    )


def colour_of(name: str) -> int:
    return DARK if name == "dark" else WHITE


def generation_colour(cfg: config_mod.Config, generation: int) -> int:
    """Wall colour of a generation: alternating every generation from ``first_colour``."""
    first = colour_of(cfg.evolution.first_colour)
    return first if generation % 2 == 0 else 1 - first


def evaluate(cfg: config_mod.Config, genomes: np.ndarray, generation: int,
             threads: int | None = None) -> Lives:
    """One life of ``evolution.epochs`` epochs per genome, in the generation's wall colour
    (paper §2.1); fitness of a life = sum of its epochs' ``T - t``."""
    ctrl = controllers.get(cfg.controller.arch)
    n = genomes.shape[0]
    seed = cfg.run.seed
    colours = np.full((1, cfg.evolution.epochs), generation_colour(cfg, generation), np.int8)
    if cfg.evolution.common_starts:
        starts = np.repeat(life_keys((seed, STARTS, generation), 1), n)
    else:
        starts = life_keys((seed, STARTS, generation), n)
    noise = life_keys((seed, NOISE, generation), n)
    return lifetime.run_lives(ctrl, genomes, colours, starts, noise, kernel_params(cfg),
                              threads=cfg.run.threads if threads is None else threads)


def reevaluate(cfg: config_mod.Config, population: np.ndarray) -> np.ndarray:
    """Each individual lives ``final_lives`` independent lives of ``epochs`` epochs, the wall
    colour alternating by life from ``first_colour`` (SPEC §1); returns fitness[individual,
    life]."""
    ctrl = controllers.get(cfg.controller.arch)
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
    res = lifetime.run_lives(ctrl, np.repeat(population, L, axis=0), colours, starts, noise,
                             kernel_params(cfg), threads=cfg.run.threads)
    return res.life_fitness.reshape(n, L)


class Progress:
    """One status line on stderr: generation, fitness, wall colour, ETA."""

    def __init__(self, total: int, label: str, enabled: bool = True) -> None:
        self.total, self.label, self.enabled = total, label, enabled
        self.tty = sys.stderr.isatty()
        self.t0 = time.perf_counter()
        self.done0: int | None = None

    def update(self, done: int, text: str) -> None:
        if not self.enabled:
            return
        if self.done0 is None:
            self.done0, self.t0 = done - 1, time.perf_counter()
        rate = (time.perf_counter() - self.t0) / max(done - self.done0, 1)
        eta = rate * (self.total - done)
        line = f"{self.label} {done}/{self.total} | {text} | ETA {eta:5.1f} s"
        if self.tty:
            print("\r" + line.ljust(100), end="", file=sys.stderr, flush=True)
        elif done == self.total or done % max(1, self.total // 10) == 0:
            print(line, file=sys.stderr, flush=True)

    def close(self) -> None:
        if self.enabled and self.tty:
            print(file=sys.stderr, flush=True)


@dataclass
class EvolveResult:
    champion: runs.Champion
    rows: np.ndarray        # generations.csv as a (generations, 7) array
    out: Path


def _checkpoint_arrays(state: ESState, rows: list[list[float]], cfg_hash: str) -> dict:
    arrays = {f"es_{k}": v for k, v in state.as_arrays().items()}
    arrays["rows"] = np.array(rows, dtype=np.float64).reshape(-1, len(GENERATION_COLUMNS))
    arrays["config_hash"] = np.array(cfg_hash)
    return arrays


def _write_generations(out: Path, rows: np.ndarray) -> None:
    table = [[int(r[0]), COLOURS[int(r[1])], float(r[2]), float(r[3]), float(r[4]), float(r[5]),
              int(r[6])] for r in rows]
    runs.write_csv(out / "generations.csv", GENERATION_COLUMNS, table)


def _read_timing(path: Path, generations: int) -> list[str]:
    """The rows of timing.csv for the first ``generations`` generations (those a resumed run
    keeps; a row for a generation the checkpoint does not hold is dropped)."""
    try:
        lines = path.read_text().splitlines()[1:]
    except OSError:
        return []
    keep = []
    for line in lines:
        g, _, sec = line.partition(",")
        if g.isdigit() and int(g) == len(keep) and int(g) < generations and sec:
            keep.append(line)
    return keep


def _timing_text(rows: list[str]) -> str:
    return "\n".join(["generation,seconds", *rows]) + "\n"


def evolve(cfg: config_mod.Config, out: str | Path, *, resume: bool = False,
           force: bool = False, progress: bool = True,
           stop_after: int | None = None) -> EvolveResult | None:
    """Evolve ``cfg.controller.arch`` with ``cfg.run.seed`` into the run directory ``out``.

    Writes config.toml, generations.csv, timing.csv and checkpoint.npz after every generation,
    then the final re-evaluation (reevaluation.csv, champion.npz).  With ``resume`` it goes on
    from the checkpoint; the files come out byte-identical to an uninterrupted run.
    ``stop_after`` stops after that many generations (a test hook; returns None).
    """
    ctrl = controllers.get(cfg.controller.arch)
    kernel_params(cfg)  # a bad sensors.table_file fails here, before the run directory is made
    cfg_toml = config_mod.to_toml(cfg)
    cfg_hash = config_mod.config_hash(cfg)
    out = runs.prepare_run_dir(out, cfg_toml, resume=resume, force=force)
    ckpt = out / "checkpoint.npz"
    ev = cfg.evolution
    start_over = ("delete it and resume again to start this run over from generation 0, "
                  "or restore the run's own checkpoint")
    if resume and ckpt.exists():
        try:
            d = runs.load_npz(ckpt, ("rows", "config_hash", "es_parents", "es_generation"),
                              "checkpoint")
        except runs.RunError as e:
            raise runs.RunError(f"{str(e).split('; rerun or resume')[0]}; {start_over}") from None
        if str(d["config_hash"]) != cfg_hash:
            raise runs.RunError(f"checkpoint {ckpt} belongs to another config "
                                f"(hash {d['config_hash']}, this run {cfg_hash}); {start_over}")
        state = ESState.from_arrays({k[3:]: v for k, v in d.items() if k.startswith("es_")})
        if state.parents.shape != (ev.mu, ctrl.n_genes):
            raise runs.RunError(f"checkpoint {ckpt} holds parents of shape {state.parents.shape}, "
                                f"this run needs {(ev.mu, ctrl.n_genes)}; {start_over}")
        es = EvolutionStrategy.from_state(ev, state, cfg.controller.genome_bound)
        rows = d["rows"].tolist()
    else:
        es = EvolutionStrategy.from_config(cfg, ctrl.n_genes)
        rows = []
    _write_generations(out, np.array(rows).reshape(-1, len(GENERATION_COLUMNS)))
    timing = out / "timing.csv"
    times = _read_timing(timing, len(rows))
    runs.atomic_write_text(timing, _timing_text(times))
    bar = Progress(ev.generations, f"evolve {cfg.controller.arch} seed {cfg.run.seed}", progress)
    done_now = 0
    while es.generation < ev.generations:
        if stop_after is not None and done_now >= stop_after:
            bar.close()
            return None
        g = es.generation
        t0 = time.perf_counter()
        X = es.ask()
        fitness = evaluate(cfg, X, g).life_fitness.astype(np.float64)
        m = es.tell(X, fitness)
        colour = generation_colour(cfg, g)
        rows.append([g, colour, m["best"], m["mean"], m["median"], m["std"], m["evaluations"]])
        times.append(f"{g},{time.perf_counter() - t0:.6f}")
        with runs.deferred_signals():  # Ctrl-C lands between generations, never inside one
            runs.save_npz(ckpt, _checkpoint_arrays(es.state, rows, cfg_hash))
            _write_generations(out, np.array(rows))
            runs.atomic_write_text(timing, _timing_text(times))
        done_now += 1
        bar.update(g + 1, f"{COLOURS[colour]:5s} best {m['best']:6.0f} mean {m['mean']:7.1f}")
    bar.close()
    champ = final_champion(cfg, es.state.parents, out)
    return EvolveResult(champ, np.array(rows), out)


def final_champion(cfg: config_mod.Config, population: np.ndarray, out: Path) -> runs.Champion:
    """Re-evaluate the final population (SPEC §1) and write reevaluation.csv, champion.npz."""
    scores = reevaluate(cfg, population)
    by = scores.mean(axis=1) if cfg.evolution.champion_by == "mean" else scores.max(axis=1)
    best = int(np.argmax(by))  # ties: the first (the best-ranked parent)
    header = ["individual", "mean", "max", "min"] + [f"life{j}" for j in range(scores.shape[1])]
    rows = [[i, float(scores[i].mean()), int(scores[i].max()), int(scores[i].min()),
             *[int(v) for v in scores[i]]] for i in range(scores.shape[0])]
    runs.write_csv(out / "reevaluation.csv", header, rows)
    champ = runs.Champion(
        genome=population[best].copy(), arch=cfg.controller.arch, config=cfg,
        config_hash=config_mod.config_hash(cfg), scores=scores[best].astype(np.float64),
        score=float(by[best]), seed=cfg.run.seed, path=str(out / "champion.npz"))
    runs.save_champion(out / "champion.npz", champ)
    return champ
