"""The Khepera arena of the paper (§2.1) as a Gymnasium environment, on the kernel's physics.

The environment is a batch of one robot on the vector env's compiled step
(:mod:`anticipate.envs._lanes`), which is the lifetime kernel's own loop code (sensing, move,
task: :mod:`anticipate.kernel.loop`, :mod:`anticipate.tasks`): there is no second physics,
so a controller tried here behaves as it does in ``anticipate evolve`` (tests/test_env.py
replays noise-free kernel traces through this class: every bit agrees), and a robot of
:class:`~anticipate.envs.KheperaArenaVectorEnv` is this env reset with the same seed.
"""

from __future__ import annotations

import math
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from anticipate import tasks
from anticipate.config import Config, preset
from anticipate.envs import _lanes
from anticipate.sim import codes, lanes, sensors, world
from anticipate.sim.math import PRECISIONS
from anticipate.sim.rng import pcg_set_state, pcg_state
from anticipate.viz.drawing import RENDER_BORDER, draw_arena, update_arena

#: outcome names in ``info["outcome"]``: the kernel's step events (codes.EVENTS; "running"
#: before an episode ends)
OUTCOMES = codes.EVENTS
OBSERVATIONS = ("pairs", "raw")
RENDER_PX_PER_M = 1000.0  # rendering scale: 1 pixel a millimetre


class KheperaArenaEnv(gym.Env):
    """A simulated Khepera I looking for an invisible target in a 60 x 20 cm arena.

    ## Description

    The arena of "Robustness in the long run: Auto-teaching vs Anticipation in Evolutionary
    Robotics" (PPSN 2004, §2.1), with the assumptions of docs/assumptions.md where the paper is
    silent.
    A disc-shaped differential-drive robot (radius 2.75 cm, wheel base 5.3 cm) senses the
    four walls with 8 infra-red proximity sensors and must reach a target disc of radius 2 cm
    that it cannot see.  All walls have one colour at a time: *white* walls are seen up to
    ~4 cm from the body, *dark* walls at half that range.  The physics is the compiled
    kernel's own (:mod:`anticipate.sim.world`, :mod:`anticipate.sim.sensing`), called step by step.

    ## Action Space

    ``Box(-1, 1, (2,), float32)``: the wheel speeds as fractions of the maximum speed.

    | Num | Action            | Min | Max | Unit                                  |
    |-----|-------------------|-----|-----|---------------------------------------|
    | 0   | left wheel speed  | -1  | 1   | fraction of ``max_speed`` (0.08 m/s)  |
    | 1   | right wheel speed | -1  | 1   | fraction of ``max_speed`` (0.08 m/s)  |

    Wheel speed ``v = a * max_speed`` m/s; a network's motor output ``o`` in [0, 1] is
    ``a = 2 o - 1`` (``world.wheel_speeds``).  Actions outside [-1, 1] are clipped, ``+inf``
    and ``-inf`` included (full speed forward, full speed back); an action that holds a NaN
    is refused with a ``ValueError``, before anything moves.  The vector env applies the
    same rule, in the same code (``envs._lanes.set_wheels``).  Any real dtype is accepted;
    the physics runs in the kernel's precision (``run.precision`` of the config, float32 by
    default), so actions are rounded to it.

    ## Observation Space

    ``Box(0, 1, (4,), float32)``: the 4 pair means of the IR sensors, the network inputs of
    the paper (§4.1).  Sensor units: 0 = nothing in range, 1 = saturated (a white wall
    straight ahead within ~1.7 cm of the sensor).  ``info["inputs"]`` holds the same values
    (in float64 arrays, exactly the values the kernel's controllers see).

    | Num | Observation                                  | Min | Max | Unit         |
    |-----|----------------------------------------------|-----|-----|--------------|
    | 0   | left:  mean of sensors 0, 1 (+90, +45 deg)   | 0   | 1   | sensor units |
    | 1   | front: mean of sensors 2, 3 (+10, -10 deg)   | 0   | 1   | sensor units |
    | 2   | right: mean of sensors 4, 5 (-45, -90 deg)   | 0   | 1   | sensor units |
    | 3   | back:  mean of sensors 6, 7 (-165, +165 deg) | 0   | 1   | sensor units |

    With ``observation="raw"``: ``Box(0, 1, (8,), float32)``, sensor i at its rim angle
    (+90, +45, +10, -10, -45, -90, -165, +165 degrees counter-clockwise from the heading).
    Each reading has additive Gaussian noise of std ``noise_sigma`` and is clipped to [0, 1];
    the noise comes from the environment's ``np_random`` (Gymnasium seeding), not the kernel's
    counter-based streams, so only noise-free runs are the kernel's bit for bit.

    ## Rewards

    The paper's epoch fitness, given once: ``epoch_steps - t`` (500 - t) on the step t
    (1-based) the robot centre enters the target, 0 on every other step.  A crash scores 0.
    The return of an episode is therefore the epoch fitness of the kernel.

    Other tasks (``config.task.kind``, :mod:`anticipate.tasks`): the reward of a step is the
    change of the epoch fitness so far, so the return is again the kernel's epoch fitness.
    ``area``: +1 on each step whose centre enters a cell not visited before (the start cell's
    1 comes with the first step); ``tracking``: +1 on each step within ``task.near`` of the
    moving cylinder without touching it.  With ``task.crash_scores_zero`` (default) a crash
    takes back what the epoch had scored (its reward is minus the score so far).

    ## Starting State

    Robot centre uniform with its disc at least 1 mm inside the walls, heading uniform in
    [-pi, pi); target centre uniform with the target disc inside the arena; a draw with the
    robot centre already inside the target is drawn again (docs/assumptions.md, "starts").
    Drawn from ``np_random``.  ``options={"start": (x, y, th, target_x, target_y)}``
    (m, m, rad, m, m) sets it exactly, e.g. from :func:`anticipate.kernel.lives.start_state`
    to start where the kernel started a given (life, epoch).

    Other tasks: the task's own start (the kernel's compiled one, :mod:`anticipate.tasks`),
    drawn from a start key: ``np_random``'s, or ``options={"start_key": key, "epoch": e}``
    to start exactly where the kernel started epoch e of a life with that start key.  No
    target (``info["target"]`` is NaN) for ``area``; for ``tracking`` the cylinder starts its
    path and ``info["target"]`` follows its centre.

    ## Episode End

    Tests after each move, in the kernel's order: the robot disc touches a wall -> *crash*,
    ``terminated``; else the robot centre is strictly inside the target -> *target*,
    ``terminated``; else step ``epoch_steps`` (500) is reached -> *timeout*, ``truncated``
    (both by the environment itself and by ``max_episode_steps=500`` of the registration).
    Under ``tracking``, touching the cylinder is a *crash* as a wall is.

    ## Arguments

    ```python
    import gymnasium as gym
    import anticipate.envs
    env = gym.make("anticipate/KheperaArena-v0", render_mode="rgb_array",
                   observation="pairs", wall_colour="dark", noise_sigma=None, config=None)
    obs, info = env.reset(seed=1, options={"wall_colour": "white"})
    ```

    * ``render_mode``: ``None``, ``"rgb_array"`` (an H x W x 3 uint8 frame, 1 px a mm) or
      ``"human"`` (a matplotlib window, updated at every step).
    * ``observation``: ``"pairs"`` (4 pair means, default) or ``"raw"`` (the 8 sensors).
    * ``wall_colour``: ``"dark"`` (default) or ``"white"``; ``reset(options={"wall_colour":
      ...})`` overrides it for that episode only.
    * ``noise_sigma``: std of the sensor noise (sensor units); ``None`` takes the config's
      (0.03); 0 turns the noise off.
    * ``config``: an :class:`anticipate.config.Config` or a preset name (default
      ``"paper"``): its ``world`` and ``sensors`` sections give every physical value (arena,
      robot, time step 0.1 s, max speed, target, epoch length, sensor model, dark factor,
      curve parameters, table file).  With an ``epoch_steps`` other than 500 also pass
      ``max_episode_steps=epoch_steps`` to ``gym.make`` (the registration's limit is 500).

    ## Information

    ``info`` of ``reset`` and ``step``: ``pose`` (x m, y m, th rad) float64, ``target``
    (x m, y m), ``sensors`` (the 8 noisy readings, float64), ``inputs`` (the 4 pair means,
    float64: feed these to a kernel controller, see :class:`anticipate.envs.ControllerAgent`),
    ``step`` (steps taken this episode), ``outcome`` (``"running"``, ``"target"``,
    ``"crash"`` or ``"timeout"``), ``wall_colour`` (``"dark"`` or ``"white"``), ``task``
    (``config.task.kind``), ``score`` (the task's score so far: cells visited, steps near
    the cylinder; 0 for the target task) and ``fitness`` (the epoch fitness so far).  The
    rendering shows the task: the target disc, the visited cells shaded, or the cylinder
    and its path.

    ## Version History

    * v0: initial version: the physics of the compiled lifetime kernel of
      ``anticipate`` 0.1.0.
    """

    metadata = {"render_modes": ["human", "rgb_array"], "render_fps": 10}

    def __init__(
        self,
        render_mode: str | None = None,
        observation: str = "pairs",
        wall_colour: str = "dark",
        noise_sigma: float | None = None,
        config: Config | str | None = None,
    ) -> None:
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode {render_mode!r}; allowed: None, "
                             + ", ".join(map(repr, self.metadata["render_modes"])))
        if observation not in OBSERVATIONS:
            raise ValueError(f"observation {observation!r}; allowed: 'pairs', 'raw'")
        _check_colour(wall_colour)
        cfg = preset(config or "paper") if isinstance(config, (str, type(None))) else config
        if not isinstance(cfg, Config):
            raise TypeError("config must be a Config or a preset name, got "
                            f"{type(config).__name__}")
        w, sc = cfg.world, cfg.sensors
        self.config = cfg
        self.render_mode = render_mode
        self.observation = observation
        self.wall_colour = wall_colour

        # physical constants, from the config (docs/assumptions.md)
        self.width = w.arena_width  # m, along x
        self.height = w.arena_height  # m, along y
        self.robot_radius = w.robot_radius  # m
        self.wheel_base = w.wheel_base  # m
        self.time_step = w.time_step  # s between steps
        self.max_speed = w.max_speed  # m/s at action 1
        self.target_radius = w.target_radius  # m
        self.start_margin = w.start_margin  # m between the robot disc and the walls at start
        self.epoch_steps = w.epoch_steps  # steps: the episode (epoch) length T
        self.noise_sigma = float(sc.noise_sigma if noise_sigma is None else noise_sigma)
        if not (math.isfinite(self.noise_sigma) and self.noise_sigma >= 0.0):
            raise ValueError(f"noise_sigma {noise_sigma!r}; allowed: a number >= 0")
        self.dark_factor = sc.dark_factor  # dark-wall distances are divided by it
        self.sensor_model = sc.model
        self.curve_params = tuple(float(v) for v in (sc.curve_params or sensors.CURVE_PARAMS))
        # the kernel's floating-point type: every physical computation runs in it
        self.real = PRECISIONS[cfg.run.precision]
        self._curve = tuple(self.real(v) for v in self.curve_params)
        self._init_task(cfg)

        n_obs = 4 if observation == "pairs" else 8
        self.observation_space = spaces.Box(0.0, 1.0, (n_obs,), dtype=np.float32)
        self.action_space = spaces.Box(-1.0, 1.0, (2,), dtype=np.float32)

        # the episode's state: one robot on the vector env's buffers and compiled step
        td = self._kp.task_data()
        self._compiled = _lanes.variant(self.task.name, self._kp.model, self._kp.precision, None)
        self._run = _lanes.new_run(1, lanes.W0, max(td.words, 0), self.real, observation == "raw",
                                   self.epoch_steps, bool(cfg.task.crash_scores_zero),
                                   self.width, self.height)
        self._out = _lanes.new_out(1, n_obs)
        self._args = (1, self._run, self._out, self._sc, self._w, self._curve, self._tp,
                      self._tpath, self._table_values, self._ttable, float(td.table_first),
                      float(td.table_step))
        self._max_speed = self.real(self.max_speed)
        self._generator_ahead = False  # the compiled step drew past np_random's state
        self._colour = wall_colour
        self._was_reset = False
        self._trail: list[tuple[float, float]] = []
        self._fig = None
        self._artists: dict[str, Any] = {}

    # ----------------------------------------------------------------------------------------
    # Gymnasium API

    @property
    def np_random(self) -> np.random.Generator:
        """The env's generator (Gymnasium seeding): the compiled step draws from a copy of
        its state, written back before the generator is handed out."""
        gen = gym.Env.np_random.fget(self)
        if self._generator_ahead:
            pcg_set_state(gen.bit_generator, self._run.P[0])
            self._generator_ahead = False
        return gen

    @np_random.setter
    def np_random(self, value: np.random.Generator) -> None:
        gym.Env.np_random.fset(self, value)
        self._generator_ahead = False

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        if seed is not None:
            self._generator_ahead = False
        options = dict(options or {})
        unknown = set(options) - {"wall_colour", "start", "start_key", "epoch"}
        if unknown:
            raise ValueError(f"unknown reset options {sorted(unknown)}; allowed: 'wall_colour', "
                             "'start', 'start_key', 'epoch'")
        colour = options.get("wall_colour", self.wall_colour)
        _check_colour(colour)
        r = self._run
        epoch = options.get("epoch", 0)
        if not (isinstance(epoch, (int, np.integer)) and epoch >= 0):
            raise ValueError(f"options['epoch'] = {epoch!r}; allowed: an integer >= 0")
        given = options.get("start") is not None
        if self.task.name != "target":
            if given:
                raise ValueError(f"options['start'] is for the target task; the "
                                 f"{self.task.name!r} task starts from options['start_key'] "
                                 "(and 'epoch'), the kernel's start draw")
        elif options.get("start_key") is not None:
            raise ValueError("options['start_key'] is for the area and tracking tasks; for the "
                             "target task give 'start'")
        if given:
            r.start[0] = self._checked_start(options["start"])
        key = options.get("start_key")
        if key is not None:
            try:
                r.sk[0] = np.uint64(key)
            except (TypeError, ValueError, OverflowError):
                raise ValueError(f"options['start_key'] = {key!r}; allowed: an integer in "
                                 "[0, 2**64)") from None
        r.ks[0] = _lanes.START_DRAWN if key is None else _lanes.START_KEYED
        r.epoch[0] = epoch
        r.given[0] = given
        r.colour[0] = codes.COLOURS.index(colour)
        self._colour = colour
        r.begin[0], r.keep[0] = True, False
        self._call(self._compiled.reset_units)
        r.given[0] = False
        self._was_reset = True
        if self.render_mode is not None:
            self._trail = [self._xy()]
        if self.render_mode == "human":
            self.render()
        return self._out.obs[0].copy(), self._info()

    def step(self, action):
        if not self._was_reset or self._out.outcome[0] != codes.EV_NONE:
            raise RuntimeError("step() after the episode ended; call reset() first")
        _lanes.set_wheels(action, (2,), self._max_speed, self._run.SS)
        self._run.begin[0] = False
        self._call(self._compiled.step_units)
        o = self._out
        if self.render_mode is not None:
            self._trail.append(self._xy())
        if self.render_mode == "human":
            self.render()
        return (o.obs[0].copy(), float(o.reward[0]), bool(o.terminated[0]),
                bool(o.truncated[0]), self._info())

    def render(self):
        if self.render_mode is None:
            gym.logger.warn("render() without a render_mode; pass render_mode='rgb_array' or "
                            "'human' to the constructor")
            return None
        if self._fig is None:
            self._build_figure()
        self._update_figure()
        if self.render_mode == "rgb_array":
            self._fig.canvas.draw()
            return np.asarray(self._fig.canvas.buffer_rgba())[..., :3].copy()
        import matplotlib.pyplot as plt

        self._fig.canvas.draw_idle()
        plt.pause(1.0 / self.metadata["render_fps"])
        return None

    def close(self):
        if self._fig is not None:
            if self.render_mode == "human":
                import matplotlib.pyplot as plt

                plt.close(self._fig)
            self._fig = None
            self._artists = {}

    # ----------------------------------------------------------------------------------------
    # the world, through the kernel's functions

    def _init_task(self, cfg: Config) -> None:
        """The kernel's parameters of the config: the task's data, the scalars the compiled
        step reads."""
        from anticipate.kernel import KernelParams, SimdScalars

        self.task = tasks.get(cfg.task.kind)
        self.task_config = cfg.task
        params = KernelParams.from_config(cfg)
        td = params.task_data()
        self._kp = params
        self._sc, _, self._table_values = params.scalars()
        self._tp, self._tpath = td.scalars, np.ascontiguousarray(td.path, dtype=np.float64)
        self._ttable = np.ascontiguousarray(td.table, dtype=np.float64)
        R = self.real
        self._w = SimdScalars(R(self.width), R(self.height), R(self.robot_radius),
                              R(self.wheel_base), R(self.time_step), R(self.max_speed),
                              R(self.target_radius), R(self.noise_sigma), R(self.epoch_steps))

    def _call(self, fn) -> None:
        """One compiled call on the robot, its generator's state carried in and out."""
        if not self._generator_ahead:
            self._run.P[0] = pcg_state(gym.Env.np_random.fget(self).bit_generator)
        fn(0, 1, *self._args)
        self._generator_ahead = True

    def _xy(self) -> tuple[float, float]:
        return float(self._out.pose[0, 0]), float(self._out.pose[0, 1])

    def _visited_cells(self) -> np.ndarray:
        """The area task's visited cells as a bool [ny, nx] image."""
        nx, ny = int(self._tp[1]), int(self._tp[2])
        words = self._run.TSS[0].reshape(-1, lanes.LANES)[:, 0].astype(np.uint64)
        bits = np.unpackbits(words.view(np.uint8), bitorder="little")[: nx * ny].astype(bool)
        return bits.reshape(nx, ny).T

    def _checked_start(self, start) -> tuple[float, float, float, float, float]:
        try:
            x, y, th, tx, ty = (float(v) for v in start)
        except (TypeError, ValueError):
            raise ValueError(f"options['start'] = {start!r}; expected (x, y, th, target_x, "
                             "target_y) in m, m, rad, m, m") from None
        if not all(math.isfinite(v) for v in (x, y, th, tx, ty)):
            raise ValueError(f"options['start'] = {start!r} is not finite")
        if world.touches_wall(x, y, self.robot_radius, self.width, self.height):
            raise ValueError(f"options['start']: a robot at ({x}, {y}) touches a wall of the "
                             f"{self.width} x {self.height} m arena")
        return x, y, th, tx, ty

    def _fitness(self) -> float:
        o = self._out
        if self.task.name != "target":
            return float(self._run.fit[0])
        return float(self.epoch_steps - o.step[0]) if o.outcome[0] == codes.EV_TARGET else 0.0

    def _info(self) -> dict[str, Any]:
        o = self._out
        return {
            "pose": o.pose[0].copy(),
            "target": o.target[0].copy(),
            "sensors": o.sensors[0].copy(),
            "inputs": o.inputs[0].copy(),
            "step": int(o.step[0]),
            "outcome": OUTCOMES[o.outcome[0]],
            "wall_colour": self._colour,
            "task": self.task.name,
            "score": float(o.score[0]) if self.task.name != "target" else 0.0,
            "fitness": self._fitness(),
        }

    # ----------------------------------------------------------------------------------------
    # rendering (matplotlib; Agg for rgb_array, the interactive backend for human)

    def _build_figure(self) -> None:
        b = RENDER_BORDER
        size = ((self.width + 2 * b) * RENDER_PX_PER_M / 100.0,
                (self.height + 2 * b) * RENDER_PX_PER_M / 100.0)
        if self.render_mode == "human":
            import matplotlib.pyplot as plt

            fig = plt.figure(figsize=size, dpi=100)
            plt.ion()
            fig.show()
        else:
            from matplotlib.backends.backend_agg import FigureCanvasAgg
            from matplotlib.figure import Figure

            fig = Figure(figsize=size, dpi=100)
            FigureCanvasAgg(fig)
        ax = fig.add_axes((0.0, 0.0, 1.0, 1.0))
        self._fig = fig
        a = self._artists = draw_arena(ax, self.width, self.height, self.robot_radius,
                                       self.target_radius)
        target, cells = a["target"], None
        if self.task.name == "area":  # the visited cells, shaded
            nx, ny = int(self._tp[1]), int(self._tp[2])
            cs = self.task_config.cell_size
            cells = ax.imshow(np.zeros((ny, nx)), extent=(0.0, nx * cs, 0.0, ny * cs),
                              origin="lower", cmap="Greens", vmin=0.0, vmax=2.5, alpha=0.6,
                              interpolation="nearest", zorder=1.5)
            cells.set_clip_path(a["floor"])
        elif self.task.sees_object:  # the cylinder (no colour) and its path, dotted
            target.set_radius(self.task_config.object_radius)
            target.set(facecolor="#8c6d46", edgecolor="#3d2b14", linestyle="-")
            ax.plot(self._tpath[:, 0], self._tpath[:, 1], ":", color="#8c6d46", lw=1.0,
                    zorder=1.6)
        a["cells"] = cells
        target.set_visible(self.task.name == "target" or self.task.sees_object)

    def _update_figure(self) -> None:
        a = self._artists
        if a["cells"] is not None:
            a["cells"].set_data(self._visited_cells().astype(float))
        o = self._out
        reach = self.curve_params[1] * (self.dark_factor if self._colour == "dark" else 1.0)
        xs, ys = zip(*(self._trail or [self._xy()]), strict=True)
        score = "" if self.task.name == "target" else f"  {self.task.name} {self._fitness():g}"
        (x, y, th), (tx, ty) = o.pose[0], o.target[0]
        update_arena(a, x, y, th, tx, ty, o.sensors[0], self._colour, xs, ys, reach,
                     f"t={int(o.step[0]):3d}  {self._colour} walls  "
                     f"{OUTCOMES[o.outcome[0]]}{score}")


def _check_colour(colour: str) -> None:
    if colour not in codes.COLOURS:
        raise ValueError(f"wall_colour {colour!r}; allowed: 'dark', 'white'")
