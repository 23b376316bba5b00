"""The sections of a :class:`Config`, one frozen dataclass per TOML table, and the checks
that span sections (:func:`validate`); every assumption (docs/assumptions.md) is one named
value here.

Every field carries its meaning and unit in ``_setting(default, doc, unit, ...)``; values are
validated when a section is constructed, so a section that exists is a valid one.  The
presets, loaders and writers are in :mod:`anticipate.config`.
"""

from __future__ import annotations

import dataclasses
import math
import sys
from dataclasses import dataclass, field
from typing import Any, ClassVar

from anticipate.config._settings import (
    ConfigError,
    _fail,
    _Section,
    _setting,
)
from anticipate.sim.fitted import CURVE_PARAMS, far_walls_out_of_range

#: the most individuals of a generation (``evolution.mu``, ``lam``, the other optimizers'
#: popsizes) and final lives: each holds a genome and lives in the kernel's lane buffers
MAX_POPULATION = 100_000
#: the most epochs of one life during evolution
MAX_LIFE_EPOCHS = 100_000
#: the most cells of the area task's arena (``task.cell_size``)
MAX_AREA_CELLS = 1_000_000

#: the default of ``controller.aaa_agent_learning_rate`` and ``aaa_model_learning_rate``: the
#: rate follows ``controller.aaa_learning_rate``
FOLLOW_RATE = -1.0
#: the keys of AAA's own agent and model rates (a controller's ``rate_settings``)
_SPLIT_RATES = ("aaa_agent_learning_rate", "aaa_model_learning_rate")


#: the package's own architectures (:mod:`anticipate.controllers` registers them, in this
#: order), named here so that a config loads without importing the controller modules, which
#: compile kernel helpers (numba)
_BUILTIN_ARCHS = ("reactive", "autoteaching", "aaa", "aaa_errin", "aaa_hidden", "recurrent")


def _architectures() -> tuple[str, ...]:
    """The choices of ``controller.arch``: the package's architectures and any registered
    since, read each time a value is checked or written (a controller registered from outside
    has imported the registry already)."""
    registry = sys.modules.get("anticipate.controllers")
    extra = tuple(n for n in registry.REGISTRY if n not in _BUILTIN_ARCHS) if registry else ()
    return _BUILTIN_ARCHS + extra


def _controller(arch: str) -> Any:
    """The registered controller ``arch`` (imports the registry, and so numba: called where
    a run is being built, never while a config loads)."""
    from anticipate import controllers

    return controllers.get(arch)


# ---------------------------------------------------------------------------------------------
# sections


@dataclass(frozen=True)
class WorldConfig(_Section):
    """Arena, Khepera robot, time and epoch (paper §2.1; docs/assumptions.md)."""

    SECTION: ClassVar[str] = "world"

    arena_width: float = _setting(0.60, "arena length along x (paper: 60 cm)", "m", gt=0.0)
    arena_height: float = _setting(0.20, "arena width along y (paper: 20 cm)", "m", gt=0.0)
    robot_radius: float = _setting(0.0275, "radius of the robot disc (Khepera I)", "m", gt=0.0)
    wheel_base: float = _setting(0.053, "distance between the two wheels (Khepera I)", "m", gt=0.0)
    time_step: float = _setting(0.1, "duration of one control step", "s", gt=0.0)
    max_speed: float = _setting(
        0.08, "wheel speed at motor output 1; output o in [0,1] drives (2o-1)*max_speed", "m/s",
        gt=0.0,
    )
    target_radius: float = _setting(
        0.02, "radius of the invisible target disc (paper: 2 cm)", "m", gt=0.0
    )
    epoch_steps: int = _setting(
        500, "steps per epoch, T; reaching the target at 1-based step t scores T - t", "steps",
        ge=1, le=100_000,
    )
    start_margin: float = _setting(
        0.001, "at start the robot disc lies at least this far inside the walls", "m", ge=0.0
    )
    start_crash_steps: int = _setting(
        5, "crashes within this many first steps of an epoch are also counted as start crashes",
        "steps", ge=0,
    )

    def _check(self) -> None:
        room = min(self.arena_width, self.arena_height)
        if not 2.0 * (self.robot_radius + self.start_margin) < room:
            raise _fail(
                "world.robot_radius",
                self.robot_radius,
                f"2 * (robot_radius + start_margin) < min(arena_width, arena_height) = {room!r}",
            )
        turn = 2.0 * self.max_speed * self.time_step / self.wheel_base
        if not turn <= 3.2:
            raise _fail(
                "world.max_speed",
                self.max_speed,
                f"2 * max_speed * time_step / wheel_base <= 3.2 rad (a step turns less than "
                f"half a circle; now {turn:.3g})",
            )
        if not 2.0 * self.target_radius <= room:
            raise _fail(
                "world.target_radius",
                self.target_radius,
                f"2 * target_radius <= min(arena_width, arena_height) = {room!r}",
            )


@dataclass(frozen=True)
class SensorConfig(_Section):
    """Infra-red sensor model (docs/assumptions.md: IR response, dark walls, noise)."""

    SECTION: ClassVar[str] = "sensors"

    model: str = _setting(
        "curve",
        "IR response: 'curve' (parametric fit of the sampled table) or 'table' (the table itself)",
        choices=("curve", "table"),
    )
    table_file: str = _setting(
        "", "path to an EvoRobot .sample file; required when model = 'table'", "path"
    )
    dark_factor: float = _setting(
        0.5, "dark walls are seen at this fraction of the range (distances divided by it)",
        "1", gt=0.0, le=1.0,
    )
    noise_sigma: float = _setting(
        0.03, "std of additive Gaussian noise per sensor, then clipped to [0,1]; 0 disables",
        "sensor units", ge=0.0,
    )
    curve_params: tuple[float, ...] = _setting(
        (), "parameters of the response curve; empty = anticipate.sim.sensors.CURVE_PARAMS", "mixed"
    )

    def _check(self) -> None:
        if self.model == "table" and not self.table_file:
            raise _fail(
                "sensors.table_file",
                self.table_file,
                "a non-empty path when sensors.model = 'table'",
            )
        if self.curve_params:
            allowed = ("() or 4 finite numbers (d_sat, d_max, decay, k_angle) in m with "
                       "0 <= d_sat < d_max, decay > 0, k_angle >= 0 and d_max - d_sat <= 8 decay")
            p = self.curve_params
            if len(p) != 4 or not all(math.isfinite(v) for v in p):
                raise _fail("sensors.curve_params", list(p), allowed)
            d_sat, d_max, decay, k_angle = p
            if not (0.0 <= d_sat < d_max and decay > 0.0 and k_angle >= 0.0
                    and d_max - d_sat <= 8.0 * decay):
                raise _fail("sensors.curve_params", list(p), allowed)


@dataclass(frozen=True)
class ControllerConfig(_Section):
    """Neural architecture and its online learning (paper §2.1, §3; docs/assumptions.md)."""

    SECTION: ClassVar[str] = "controller"

    arch: str = _setting(
        "aaa",
        "architecture: 'reactive' (no learning), 'autoteaching' (Nolfi & Parisi 1997), 'aaa', "
        "its variants 'aaa_errin' (prediction errors as inputs) and 'aaa_hidden' (the model "
        "predicts the agent's hidden layer), or 'recurrent' (Elman network, no learning)",
        choices=_architectures,
    )
    learning: bool = _setting(True, "whether the weights keep learning during life")
    # one key per learning rule (a controller names the key it reads: learning_rate_setting)
    aaa_learning_rate: float = _setting(
        0.1, "back-propagation step eta of the AAA architecture (assumption)", "1", ge=0.0,
    )
    autoteaching_learning_rate: float = _setting(
        0.2,
        "delta-rule step eta of the auto-teaching agent (assumption)", "1", ge=0.0,
    )
    # AAA and its variants: the agent's and the model's own rates (rows R_LR, R_LR2)
    aaa_agent_learning_rate: float = _setting(
        FOLLOW_RATE,
        "step of the AAA agent's weights (W1, W2; variants too); 0: only the model learns; "
        "-1: aaa_learning_rate", "1", ge=FOLLOW_RATE, since="0.2",
    )
    aaa_model_learning_rate: float = _setting(
        FOLLOW_RATE,
        "step of the AAA model's weights (W3, W5; variants too); -1: aaa_learning_rate", "1",
        ge=FOLLOW_RATE, since="0.2",
    )
    init_range: float = _setting(
        1.0, "initial genes are uniform in [-init_range, init_range]", "1", gt=0.0
    )
    genome_bound: float = _setting(
        10.0, "genes are limited to [-genome_bound, genome_bound] (paper: 10)", "1", gt=0.0
    )

    def _check(self) -> None:
        if not self.init_range <= self.genome_bound:
            raise _fail(
                "controller.init_range",
                self.init_range,
                f"0 < init_range <= genome_bound ({self.genome_bound!r})",
            )
        # a controller registered from outside may name a key that does not exist: say so here,
        # not in a run (the package's own name theirs right; their modules need not load)
        setting = (_controller(self.arch).learning_rate_setting
                   if self.arch not in _BUILTIN_ARCHS else None)
        rates = [f.name for f in dataclasses.fields(self) if f.name.endswith("_learning_rate")
                 and f.name not in _SPLIT_RATES]
        if setting is not None and setting not in rates:
            raise _fail("controller.arch", self.arch,
                        f"an architecture whose learning_rate_setting is one of "
                        f"{', '.join(map(repr, rates))} (this one names {setting!r})")
        for key in _SPLIT_RATES:
            v = getattr(self, key)
            if not (v == FOLLOW_RATE or v >= 0.0):
                raise _fail(f"controller.{key}", v,
                            f"{FOLLOW_RATE:g} (= aaa_learning_rate) or a finite number >= 0")

    @property
    def learning_rate(self) -> float:
        """The learning rate of ``arch``: the ``[controller]`` key its controller names in
        ``learning_rate_setting`` (0 for one that does not learn); ``learning`` is not applied."""
        setting = _controller(self.arch).learning_rate_setting
        return 0.0 if setting is None else getattr(self, setting)

    @property
    def learning_rates(self) -> tuple[float, float]:
        """(agent, model) learning rates of ``arch`` (rows ``R_LR``, ``R_LR2``): the keys its
        controller names in ``rate_settings``, each ``learning_rate`` at its default
        (:data:`FOLLOW_RATE`); both ``learning_rate`` for a one-rate controller."""
        base = self.learning_rate
        keys = _controller(self.arch).rate_settings
        if not keys:
            return base, base
        agent, model = (getattr(self, k) for k in keys)
        return (base if agent == FOLLOW_RATE else agent), (base if model == FOLLOW_RATE else model)


@dataclass(frozen=True)
class EvolutionConfig(_Section):
    """(mu + lam) or (mu, lam) evolution strategy and its budget (paper §2.1).

    ``algorithm`` swaps the ES for CMA-ES or OpenAI-ES on the same lives per generation and
    the same fitness (:mod:`anticipate.evolution`)."""

    SECTION: ClassVar[str] = "evolution"

    mu: int = _setting(20, "number of parents (paper: 20)", "individuals", ge=1,
                       le=MAX_POPULATION)
    lam: int = _setting(100, "number of offspring per generation (paper: 100)", "individuals",
                        ge=1, le=MAX_POPULATION)
    selection: str = _setting(
        "plus", "'plus': parents compete with offspring; 'comma': only offspring survive",
        choices=("plus", "comma"),
    )
    mutation: str = _setting(
        "gaussian", "'gaussian': + N(0, sigma^2); 'uniform': + U(-amplitude, amplitude)",
        choices=("gaussian", "uniform"),
    )
    mutation_rate: float = _setting(
        0.1, "probability that a gene is mutated (paper: 10%)", "per gene", ge=0.0, le=1.0
    )
    mutation_sigma: float = _setting(
        0.5, "std of Gaussian mutation (paper: 0.5)", "gene units", ge=0.0
    )
    mutation_amplitude: float = _setting(
        1.0, "half-width of uniform mutation (Nolfi & Parisi: 1)", "gene units", ge=0.0
    )
    crossover_rate: float = _setting(
        0.4, "probability of uniform crossover with a second, different parent (paper: 40%)",
        "per offspring", ge=0.0, le=1.0,
    )
    generations: int = _setting(200, "number of generations", "generations", ge=0)
    epochs: int = _setting(10, "epochs per life during evolution (paper: 10)", "epochs", ge=1,
                           le=MAX_LIFE_EPOCHS)
    reevaluate_parents: bool = _setting(
        True, "plus selection: re-evaluate parents every generation (no stale lucky fitness)"
    )
    common_starts: bool = _setting(
        True, "all individuals of a generation meet the same start draws"
    )
    first_colour: str = _setting(
        "dark", "wall colour of generation 0; it alternates every generation",
        choices=("dark", "white"),
    )
    final_lives: int = _setting(
        10, "final re-evaluation: independent lives per individual of the last population "
        "(colour alternates by life)", "lives", ge=1, le=MAX_POPULATION,
    )
    champion_by: str = _setting(
        "mean", "champion = best 'mean' or best 'max' (as the paper) over the final lives",
        choices=("mean", "max"),
    )
    # other optimizers through the ask/tell seam (anticipate.evolution); mu .. crossover_rate
    # above are the ES's own, generations .. champion_by every algorithm's
    algorithm: str = _setting(
        "es", "optimizer: 'es' (the paper's ES above), 'cmaes' (pycma's CMA-ES, the extra "
        "anticipate-khepera[cma]) or 'openai_es' (Salimans et al. 2017, as evorobotpy2's "
        "openaies.py)",
        choices=("es", "cmaes", "openai_es"), since="0.2",
    )
    cmaes_popsize: int = _setting(
        0, "CMA-ES samples per generation (lambda); 0 = the ES's lives per generation (mu + lam "
        "with parent re-evaluation, else lam: 120 in the paper preset; pycma's own default is "
        "4 + 3 ln G)", "individuals", ge=0, le=MAX_POPULATION, since="0.2",
    )
    cmaes_sigma0: float = _setting(
        5.0, "CMA-ES initial step size; pycma's rule: a quarter of the search interval "
        "[-genome_bound, genome_bound] (the mean starts uniform in [-init_range, init_range])",
        "gene units", gt=0.0, since="0.2",
    )
    cmaes_elitist: bool = _setting(
        False, "CMA-ES elitism (pycma's CMA_elitist; off, pycma's default: it impairs global "
        "search, and a lucky noisy fitness would persist)", since="0.2",
    )
    openai_es_popsize: int = _setting(
        0, "OpenAI-ES samples per generation (antithetic: pairs x 2); 0 = the ES's lives per "
        "generation (120 in the paper preset; evorobotpy2's default is 40)", "individuals",
        ge=0, le=MAX_POPULATION, since="0.2",
    )
    openai_es_sigma: float = _setting(
        0.02, "OpenAI-ES noise std of the samples around the centre (evorobotpy2: 0.02)",
        "gene units", gt=0.0, since="0.2",
    )
    openai_es_learning_rate: float = _setting(
        0.01, "OpenAI-ES step size of Adam (or of plain gradient ascent) (evorobotpy2: 0.01)",
        "gene units", gt=0.0, since="0.2",
    )
    openai_es_antithetic: bool = _setting(
        True, "OpenAI-ES mirrored samples centre +- sigma eps (evorobotpy2, Salimans et al.)",
        since="0.2",
    )
    openai_es_centred_ranks: bool = _setting(
        True, "OpenAI-ES fitness shaping: centred ranks in [-0.5, 0.5] instead of raw fitness",
        since="0.2",
    )
    openai_es_adam: bool = _setting(
        True, "OpenAI-ES update by Adam (beta1 0.9, beta2 0.999, eps 1e-8, as evorobotpy2); "
        "false: plain gradient ascent", since="0.2",
    )
    openai_es_weight_decay: float = _setting(
        0.005, "OpenAI-ES L2 weight decay coefficient added to the descent direction "
        "(Salimans et al.'s 0.005, evorobotpy2's wdecay = 1); 0 disables", "1", ge=0.0,
        since="0.2",
    )

    def lives_per_generation(self) -> int:
        """Lives the ES evaluates per generation: mu + lam under plus selection with parent
        re-evaluation, else lam (generation 0 of a plus ES without it also evaluates mu)."""
        plus = self.selection == "plus" and self.reevaluate_parents
        return self.lam + (self.mu if plus else 0)

    def popsize(self) -> int:
        """Samples per generation of ``algorithm`` (its popsize setting, 0 resolved)."""
        if self.algorithm == "es":
            return self.lives_per_generation()
        own = self.cmaes_popsize if self.algorithm == "cmaes" else self.openai_es_popsize
        return own or self.lives_per_generation()

    def _check(self) -> None:
        if self.selection == "comma" and not self.lam >= self.mu:
            raise _fail(
                "evolution.lam", self.lam, f"lam >= mu ({self.mu}) with selection = 'comma'"
            )
        if self.algorithm == "cmaes" and self.popsize() < 2:
            raise _fail("evolution.cmaes_popsize", self.cmaes_popsize,
                        "0 or an integer >= 2 (CMA-ES needs two samples to rank)")
        if self.algorithm == "openai_es":
            n = self.popsize()
            if self.openai_es_antithetic and (n < 2 or n % 2):
                raise _fail("evolution.openai_es_popsize", self.openai_es_popsize,
                            f"0 or an even integer >= 2 (antithetic samples come in pairs; "
                            f"now {n} samples per generation)")
            if n < 2:
                raise _fail("evolution.openai_es_popsize", self.openai_es_popsize,
                            "0 or an integer >= 2")


#: the package's own tasks (anticipate.tasks registers them, in this order)
_BUILTIN_TASKS = ("target", "area", "tracking")


def _task_kinds() -> tuple[str, ...]:
    """The choices of ``task.kind``: the package's tasks and any registered since
    (:mod:`anticipate.tasks`).  Read without importing the task modules, which compile
    kernel helpers: a task registered from outside has imported the registry already."""
    import sys

    registry = sys.modules.get("anticipate.tasks")
    extra = tuple(n for n in registry.names() if n not in _BUILTIN_TASKS) if registry else ()
    return _BUILTIN_TASKS + extra


@dataclass(frozen=True)
class TaskConfig(_Section):
    """What an epoch asks of the robot and how it scores (paper §2.1, §5, §6)."""

    SECTION: ClassVar[str] = "task"

    kind: str = _setting(
        "target", "'target': the paper's invisible target (epoch score T - t); 'area': distinct "
        "cells visited; 'tracking': steps near a moving cylinder", choices=_task_kinds,
        since="0.2",
    )
    crash_scores_zero: bool = _setting(
        True, "area, tracking: a crash scores the epoch 0 (else what was scored until then)",
        since="0.2",
    )
    cell_size: float = _setting(
        0.02, "area: side of a square cell of the arena (0.02: 30 x 10 cells)", "m", gt=0.0,
        since="0.2",
    )
    object_radius: float = _setting(
        0.0125, "tracking: radius of the moving cylinder (evorobotpy2's small cylinder)", "m",
        gt=0.0, since="0.2",
    )
    object_speed: float = _setting(
        0.02, "tracking: the cylinder's constant speed along its path", "m/s", ge=0.0,
        since="0.2",
    )
    path: str = _setting(
        "shuttle", "tracking: 'shuttle' (back and forth along the long axis at mid-height) or "
        "'loop' (an ellipse inside the arena, counter-clockwise)", choices=("shuttle", "loop"),
        since="0.2",
    )
    near: float = _setting(
        0.05, "tracking: a step scores 1 when the gap between robot and cylinder bodies is in "
        "(0, near]", "m", gt=0.0, since="0.2",
    )
    object_table_file: str = _setting(
        "", "tracking, sensors.model = 'table': an EvoRobot .sample file of the cylinder (e.g. "
        "khepera-scylinder.sample); empty: the cylinder is sensed by its fitted curve", "path",
        since="0.2",
    )


@dataclass(frozen=True)
class RunConfig(_Section):
    """Reproducibility and resources."""

    SECTION: ClassVar[str] = "run"

    seed: int = _setting(
        1, "root of every random stream; a default run is reproducible", "1", ge=0
    )
    threads: int = _setting(0, "worker threads; 0 = all cores (results do not depend on it)", "1",
                            ge=0)
    precision: str = _setting(
        "float32", "floating-point type of the lifetime kernel; float64 is ~2x slower, for "
        "checking that a result does not hinge on rounding (assumption)",
        choices=("float32", "float64"),
    )


#: Section name -> dataclass, in TOML order.
SECTIONS: dict[str, type[_Section]] = {
    "world": WorldConfig,
    "sensors": SensorConfig,
    "controller": ControllerConfig,
    "evolution": EvolutionConfig,
    "task": TaskConfig,
    "run": RunConfig,
}


@dataclass(frozen=True)
class Config:
    """A whole study configuration; the default is the ``paper`` preset."""

    world: WorldConfig = field(default_factory=WorldConfig)
    sensors: SensorConfig = field(default_factory=SensorConfig)
    controller: ControllerConfig = field(default_factory=ControllerConfig)
    evolution: EvolutionConfig = field(default_factory=EvolutionConfig)
    task: TaskConfig = field(default_factory=TaskConfig)
    run: RunConfig = field(default_factory=RunConfig)

    def __post_init__(self) -> None:
        validate(self)


def validate(cfg: Config) -> Config:
    """Check that every section has the right class; return ``cfg``.

    Field values are checked when each section is constructed, so this only guards against
    sections of the wrong type (and re-checks cross-field constraints).
    """
    for name, cls in SECTIONS.items():
        section = getattr(cfg, name)
        if type(section) is not cls:
            raise ConfigError(
                f"invalid type for '{name}': {type(section).__name__}",
                f"allowed: {cls.__name__}",
                key=name,
            )
        section._check()
    t, w = cfg.task, cfg.world
    if t.kind == "tracking":
        # the cylinder's path must keep its body inside the arena (tasks.tracking)
        room = 0.5 * w.arena_height if t.path == "shuttle" else 0.25 * w.arena_height
        if not t.object_radius < room:
            raise _fail("task.object_radius", t.object_radius,
                        f"object_radius < {room!r} m (the {t.path} path's distance to the "
                        "walls)")
        if not 2.0 * t.object_speed * w.time_step <= w.arena_height:
            raise _fail("task.object_speed", t.object_speed,
                        "object_speed * time_step <= arena_height / 2 (one step)")
        # the curve model evaluates only the nearer wall of each axis (sensing.curve_sensor)
    if t.kind == "area" and not (w.arena_width / t.cell_size) * (w.arena_height / t.cell_size) \
            <= MAX_AREA_CELLS:  # each lane keeps a bit a cell
        raise _fail("task.cell_size", t.cell_size, f"(arena_width / cell_size) * (arena_height "
                    f"/ cell_size) <= {MAX_AREA_CELLS:_} cells")
    if cfg.sensors.model == "curve":

        d_max = float((cfg.sensors.curve_params or CURVE_PARAMS)[1])
        room = min(cfg.world.arena_width, cfg.world.arena_height)
        if not far_walls_out_of_range(cfg.world.arena_width, cfg.world.arena_height, d_max):
            raise _fail("world.arena_height" if cfg.world.arena_height <= cfg.world.arena_width
                        else "world.arena_width", room,
                        f"half the shorter arena side >= the IR range d_max = {d_max!r} m "
                        "(sensors.curve_params[1])")
    return cfg
