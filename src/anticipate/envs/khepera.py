"""The Khepera arena of the paper (§2.1) as a Gymnasium environment, on the kernel's physics.

Every physical computation here is a call into :mod:`anticipate.sim.world` and
:mod:`anticipate.sim.sensing`, the very functions the compiled lifetime kernel inlines: there is no
second physics, so a controller tried here behaves as it does in ``anticipate evolve``
(tests/test_env.py replays noise-free kernel traces through this class: every bit agrees, the
same functions compiled with the same flags in the same precision).
"""

from __future__ import annotations

import math
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from anticipate import data, tasks
from anticipate.config import Config, preset
from anticipate.sim import codes, lanes, sensing, sensors, world
from anticipate.sim._jit import kernel
from anticipate.sim._math import PRECISIONS, like
from anticipate.viz.drawing import RENDER_BORDER, draw_arena, update_arena

#: outcome names in ``info["outcome"]``: the kernel's step events (codes.EVENTS; "running"
#: before an episode ends).  The functions below are compiled as the kernel is (multiply-adds
#: may fuse), so that the arithmetic, and with it every bit of a noise-free trace, is the kernel's.
OUTCOMES = codes.EVENTS
OBSERVATIONS = ("pairs", "raw")
RENDER_PX_PER_M = 1000.0  # rendering scale: 1 pixel a millimetre




@kernel
def _move_and_test(x, y, th, c, s, v_left, v_right, dt, wheel_base, radius, width, height,
                   tx, ty, target_radius):
    """``world.move``, then the crash and target tests, as the kernel's ``_act``."""
    x, y, th, c, s = world.move(x, y, th, c, s, v_left, v_right, dt, wheel_base)
    return (x, y, th, c, s, world.touches_wall(x, y, radius, width, height),
            world.in_target(x, y, tx, ty, target_radius))


@kernel
def _curve_readings(x, y, c, s, inv_rho, width, height, radius, p, sense, sees, ox, oy, tp,
                    out):
    """The 8 readings of the curve model (before noise), the task's object (``sense``) added
    and clipped when the sensors see it (``sees``): the body of the kernel's ``_sense`` loop,
    sensor indices constant and walls and object in one function as there (separately, or
    with the index a loop variable, multiply-adds fuse otherwise and a reading could differ
    from the kernel's in its last bits)."""
    r0 = sensing.curve_sensor(0, x, y, c, s, inv_rho, width, height, radius, p)
    r1 = sensing.curve_sensor(1, x, y, c, s, inv_rho, width, height, radius, p)
    r2 = sensing.curve_sensor(2, x, y, c, s, inv_rho, width, height, radius, p)
    r3 = sensing.curve_sensor(3, x, y, c, s, inv_rho, width, height, radius, p)
    r4 = sensing.curve_sensor(4, x, y, c, s, inv_rho, width, height, radius, p)
    r5 = sensing.curve_sensor(5, x, y, c, s, inv_rho, width, height, radius, p)
    r6 = sensing.curve_sensor(6, x, y, c, s, inv_rho, width, height, radius, p)
    r7 = sensing.curve_sensor(7, x, y, c, s, inv_rho, width, height, radius, p)
    if sees:
        one = like(x, 1.0)
        r0 = min(r0 + sense(0, x, y, c, s, ox, oy, radius, tp), one)
        r1 = min(r1 + sense(1, x, y, c, s, ox, oy, radius, tp), one)
        r2 = min(r2 + sense(2, x, y, c, s, ox, oy, radius, tp), one)
        r3 = min(r3 + sense(3, x, y, c, s, ox, oy, radius, tp), one)
        r4 = min(r4 + sense(4, x, y, c, s, ox, oy, radius, tp), one)
        r5 = min(r5 + sense(5, x, y, c, s, ox, oy, radius, tp), one)
        r6 = min(r6 + sense(6, x, y, c, s, ox, oy, radius, tp), one)
        r7 = min(r7 + sense(7, x, y, c, s, ox, oy, radius, tp), one)
    out[0], out[1], out[2], out[3] = r0, r1, r2, r3
    out[4], out[5], out[6], out[7] = r4, r5, r6, r7


@kernel
def _table_readings(x, y, th, inv_rho, width, height, radius, values, first, step, out):
    """The 8 readings of the sampled-table model (before noise): ``sensing.table_sensor``."""
    for i in range(8):
        out[i] = sensing.table_sensor(i, x, y, th, inv_rho, width, height, radius,
                                      values, first, step)


@kernel
def _noisy(r, z, sigma, out_raw, out_pairs):
    """Noise on each reading (``sensing.add_noise``), then the 4 pair means."""
    for i in range(8):
        out_raw[i] = sensing.add_noise(r[i], z[i], sigma)
    a, b, c, d = sensing.pair_means(out_raw[0], out_raw[1], out_raw[2], out_raw[3],
                                    out_raw[4], out_raw[5], out_raw[6], out_raw[7])
    out_pairs[0] = a
    out_pairs[1] = b
    out_pairs[2] = c
    out_pairs[3] = d


class KheperaArenaEnv(gym.Env):
    """A simulated Khepera I looking for an invisible target in a 60 x 20 cm arena.

    ## Description

    The arena of "Robustness in the long run: Auto-teaching vs Anticipation in Evolutionary
    Robotics" (PPSN 2004, §2.1), with the assumptions of SPEC §1 where the paper is silent.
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
    ``a = 2 o - 1`` (``world.wheel_speeds``).  Actions outside [-1, 1] are clipped.  Any float
    dtype is accepted; the physics runs in the kernel's precision (``run.precision`` of the
    config, float32 by default), so actions are rounded to it.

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
    robot centre already inside the target is drawn again (SPEC §1 "starts").  Drawn from
    ``np_random``.  ``options={"start": (x, y, th, target_x, target_y)}`` (m, m, rad, m, m)
    sets it exactly, e.g. from :func:`anticipate.kernel.lives.start_state` to start where the
    kernel started a given (life, epoch).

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

        # physical constants, from the config (SPEC §1)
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
        # a file name alone is looked up as a run's is (ANTICIPATE_DATA, ...)
        self._table = (sensors.load_sample(data.resolve(sc.table_file)) if sc.model == "table"
                       else None)
        self._init_task(cfg)

        n_obs = 4 if observation == "pairs" else 8
        self.observation_space = spaces.Box(0.0, 1.0, (n_obs,), dtype=np.float32)
        self.action_space = spaces.Box(-1.0, 1.0, (2,), dtype=np.float32)

        # state of the episode: pose with its carried (cos, sin), target, time
        self._x = self._y = self._th = 0.0
        self._c, self._s = 1.0, 0.0
        self._tx = self._ty = 0.0
        self._t = 0
        self._colour = wall_colour
        self._outcome = "running"
        self._r = np.zeros(8, self.real)  # readings before noise
        self._raw = np.zeros(8, self.real)  # readings after noise (what the robot senses)
        self._pairs = np.zeros(4, self.real)
        self._z = np.zeros(8, self.real)
        self._trail: list[tuple[float, float]] = []
        self._fig = None
        self._artists: dict[str, Any] = {}

    # ----------------------------------------------------------------------------------------
    # Gymnasium API

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        options = dict(options or {})
        unknown = set(options) - {"wall_colour", "start", "start_key", "epoch"}
        if unknown:
            raise ValueError(f"unknown reset options {sorted(unknown)}; allowed: 'wall_colour', "
                             "'start', 'start_key', 'epoch'")
        colour = options.get("wall_colour", self.wall_colour)
        _check_colour(colour)
        self._colour = colour
        if self.task.name != "target":
            if options.get("start") is not None:
                raise ValueError(f"options['start'] is for the target task; the "
                                 f"{self.task.name!r} task starts from options['start_key'] "
                                 "(and 'epoch'), the kernel's start draw")
            x, y, th, tx, ty = self._task_start(options)
        elif options.get("start") is not None:
            x, y, th, tx, ty = self._checked_start(options["start"])
        else:
            x, y, th, tx, ty = self._draw_start()
        R = self.real
        self._x, self._y, self._th = R(x), R(y), R(th)
        # as the kernel at an epoch's start: cos and sin of the stored heading, in float64
        self._c, self._s = R(math.cos(float(self._th))), R(math.sin(float(self._th)))
        self._tx, self._ty = R(tx), R(ty)
        self._t = 0
        self._outcome = "running"
        self._fitness = 0.0
        self._trail = [(float(self._x), float(self._y))]
        self._sense()
        if self.render_mode == "human":
            self.render()
        return self._obs(), self._info()

    def step(self, action):
        if self._outcome != "running":
            raise RuntimeError("step() after the episode ended; call reset() first")
        a = np.asarray(action)
        if a.shape != (2,):
            raise ValueError(f"action of shape {a.shape}; expected (2,)")
        a = np.clip(a.astype(np.float64), -1.0, 1.0)
        if not np.all(np.isfinite(a)):
            raise ValueError(f"action {action!r} is not finite")
        # motor output o -> (2 o - 1) max_speed in the kernel; here a = 2 o - 1 directly
        R = self.real
        v_left = R(a[0]) * R(self.max_speed)
        v_right = R(a[1]) * R(self.max_speed)
        *pose, crash, target = _move_and_test(
            self._x, self._y, self._th, self._c, self._s, v_left, v_right, R(self.time_step),
            R(self.wheel_base), R(self.robot_radius), R(self.width), R(self.height),
            self._tx, self._ty, R(self.target_radius))
        self._x, self._y, self._th, self._c, self._s = (R(v) for v in pose)
        self._t += 1
        self._trail.append((float(self._x), float(self._y)))
        terminated = truncated = False
        reward = 0.0
        if self.task.name != "target":
            crash, reward = self._task_update(crash)
            target = False
        if crash:
            self._outcome, terminated = "crash", True
        elif target:
            self._outcome, terminated = "target", True
            reward = float(self.epoch_steps - self._t)
        elif self._t >= self.epoch_steps:
            self._outcome, truncated = "timeout", True
        self._sense()
        if self.render_mode == "human":
            self.render()
        return self._obs(), reward, terminated, truncated, self._info()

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

    def _draw_start(self) -> tuple[float, float, float, float, float]:
        """SPEC §1 starts, from ``np_random`` (``world.start_pose``, ``world.target_position``)."""
        for _ in range(world.MAX_START_ATTEMPTS):
            u = self.np_random.random(5)
            x, y, th = world.start_pose(u[0], u[1], u[2], self.width, self.height,
                                        self.robot_radius, self.start_margin)
            tx, ty = world.target_position(u[3], u[4], self.width, self.height,
                                           self.target_radius)
            if not world.in_target(x, y, tx, ty, self.target_radius):
                break
        return float(x), float(y), float(th), float(tx), float(ty)

    # the task (anticipate.tasks): its compiled start and update on a one-robot lane buffer,
    # the kernel's own functions

    def _init_task(self, cfg: Config) -> None:
        from anticipate.kernel import SimdScalars
        from anticipate.protocol.experiments import kernel_params

        self.task = tasks.get(cfg.task.kind)
        self.task_config = cfg.task
        params = kernel_params(cfg)
        td = params.task_data()
        self._kp = params
        self._tp, self._tpath = td.scalars, np.ascontiguousarray(td.path, dtype=np.float64)
        self._ttable = np.ascontiguousarray(td.table, dtype=np.float64)
        self._ttable_first, self._ttable_step = td.table_first, td.table_step
        self._TS = np.zeros(td.words * lanes.LANES, dtype=np.int64)
        self._S = np.zeros(lanes.W0 * lanes.LANES, dtype=self.real)
        R = self.real
        self._w = SimdScalars(R(self.width), R(self.height), R(self.robot_radius),
                              R(self.wheel_base), R(self.time_step), R(self.max_speed),
                              R(self.target_radius), R(self.noise_sigma), R(self.epoch_steps))
        self._fitness = 0.0

    def _row(self, r: int) -> float:
        return self._S[lanes.at(r, 0)]

    def _task_start(self, options: dict[str, Any]) -> tuple[float, float, float, float, float]:
        """The task's start draw, as the kernel's (``start_key``, ``epoch``)."""
        key = options.get("start_key")
        if key is None:
            key = int(self.np_random.integers(0, 2**63))
        epoch = options.get("epoch", 0)
        if not (isinstance(epoch, (int, np.integer)) and epoch >= 0):
            raise ValueError(f"options['epoch'] = {epoch!r}; allowed: an integer >= 0")
        sc, _, _ = self._kp.scalars()
        self._S[:] = 0.0
        self._S[lanes.at(lanes.R_LANES, 0)] = 1
        self.task.start(self._S, self._TS, 0, np.uint64(key), np.int64(epoch), sc, self._tp,
                        self._tpath)
        return tuple(float(self._row(r)) for r in (lanes.R_X, lanes.R_Y, lanes.R_TH, lanes.R_TX,
                                                   lanes.R_TY))

    def _task_update(self, crash: bool) -> tuple[bool, float]:
        """After the move: the task's update (its object, its score, its crash); returns
        (crash, reward)."""
        S, at = self._S, lanes.at
        S[at(lanes.R_X, 0)], S[at(lanes.R_Y, 0)] = self._x, self._y
        S[at(lanes.R_T, 0)] = self._t
        S[at(lanes.R_EVENT, 0)] = (codes.EV_CRASH if crash else codes.EV_TIMEOUT
                                   if self._t >= self.epoch_steps else codes.EV_NONE)
        self.task.update(S, self._TS, 1, self._w, self._tp, self._tpath)
        crash = int(self._row(lanes.R_EVENT)) == codes.EV_CRASH
        self._tx, self._ty = self._row(lanes.R_TX), self._row(lanes.R_TY)
        zero = crash and self.task_config.crash_scores_zero
        fitness = 0.0 if zero else float(self._row(lanes.R_SCORE))
        reward, self._fitness = fitness - self._fitness, fitness
        return crash, reward

    def _object_readings(self) -> None:
        """The task's object, added to the walls' table readings and clipped (the kernel's
        order; the curve model adds it in ``_curve_readings``)."""
        R = self.real
        for i in range(8):
            v = self._r[i]
            if self._table is not None:
                v = min(v + R(self.task.table_sense(
                    i, self._x, self._y, self._th, self._tx, self._ty, R(self.robot_radius),
                    self._tp, self._ttable, self._ttable_first, self._ttable_step)), R(1.0))
            v = min(v + self.task.sense(i, self._x, self._y, self._c, self._s, self._tx,
                                        self._ty, R(self.robot_radius), self._tp), R(1.0))
            self._r[i] = v

    def _visited_cells(self) -> np.ndarray:
        """The area task's visited cells as a bool [ny, nx] image."""
        nx, ny = int(self._tp[1]), int(self._tp[2])
        words = self._TS.reshape(-1, lanes.LANES)[:, 0].astype(np.uint64)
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

    def _sense(self) -> None:
        """Readings at the current pose, noise, pair means: the kernel's ``_sense``."""
        R = self.real
        inv_rho = R(1.0 / self.dark_factor if self._colour == "dark" else 1.0)
        if self._table is None:
            _curve_readings(self._x, self._y, self._c, self._s, inv_rho, R(self.width),
                            R(self.height), R(self.robot_radius), self._curve, self.task.sense,
                            self.task.sees_object, self._tx, self._ty, self._tp, self._r)
        else:
            tb = self._table
            _table_readings(self._x, self._y, self._th, inv_rho, R(self.width), R(self.height),
                            R(self.robot_radius), np.ascontiguousarray(tb.values),
                            tb.first_distance, tb.distance_step, self._r)
            if self.task.sees_object:
                self._object_readings()
        self._z[:] = self.np_random.standard_normal(8)
        _noisy(self._r, self._z, R(self.noise_sigma), self._raw, self._pairs)

    def _obs(self) -> np.ndarray:
        src = self._pairs if self.observation == "pairs" else self._raw
        return src.astype(np.float32)

    def _info(self) -> dict[str, Any]:
        return {
            "pose": np.array([self._x, self._y, self._th], dtype=np.float64),
            "target": np.array([self._tx, self._ty], dtype=np.float64),
            "sensors": self._raw.astype(np.float64),
            "inputs": self._pairs.astype(np.float64),
            "step": self._t,
            "outcome": self._outcome,
            "wall_colour": self._colour,
            "task": self.task.name,
            "score": float(self._row(lanes.R_SCORE)) if self.task.name != "target" else 0.0,
            "fitness": (self._fitness if self.task.name != "target" else
                        float(self.epoch_steps - self._t) if self._outcome == "target" else 0.0),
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
        reach = self.curve_params[1] * (self.dark_factor if self._colour == "dark" else 1.0)
        xs, ys = zip(*self._trail, strict=True)
        score = "" if self.task.name == "target" else f"  {self.task.name} {self._fitness:g}"
        update_arena(a, self._x, self._y, self._th, self._tx, self._ty, self._raw,
                     self._colour, xs, ys, reach,
                     f"t={self._t:3d}  {self._colour} walls  {self._outcome}{score}")


def _check_colour(colour: str) -> None:
    if colour not in codes.COLOURS:
        raise ValueError(f"wall_colour {colour!r}; allowed: 'dark', 'white'")
