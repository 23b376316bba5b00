"""The Khepera arena as a native Gymnasium vector env: N robots in one compiled call.

``gym.make_vec("anticipate/KheperaArena-v0", num_envs=N,
vectorization_mode="vector_entry_point")`` returns :class:`KheperaArenaVectorEnv`.  It steps
N robots on the lifetime kernel's lane buffers with the kernel's own loop code (sensing,
move, task; :mod:`anticipate.envs._lanes`), no Python per robot, and equals
``gym.make_vec(..., vectorization_mode="sync")`` over :class:`~anticipate.envs.KheperaArenaEnv`
observation for observation, reward for reward, across autoresets (tests/test_vector_env.py).
With a controller and a genome per robot, the kernel's controller acts and learns inside the
same call, and a life equals :func:`anticipate.kernel.run_lives` with the same genomes and keys.
"""

from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor
from typing import Any

import numpy as np
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from anticipate import controllers
from anticipate.config import Config, ControllerConfig
from anticipate.envs import _lanes
from anticipate.envs.khepera import KheperaArenaEnv, _check_colour
from anticipate.kernel import default_threads
from anticipate.sim import codes
from anticipate.sim.lanes import LANES, R_LR, R_LR2, R_OUT0, R_OUT1, W0
from anticipate.sim.rng import pcg_state
from anticipate.sim.schedule import Schedule, parse_schedule

_EVENTS = np.array(codes.EVENTS, dtype=object)
_COLOURS = np.array(codes.COLOURS, dtype=object)
RESET_OPTIONS = ("wall_colour", "start", "start_key", "epoch", "reset_mask", "start_keys",
                 "noise_keys", "schedule", "genomes", "learning_rates")


class KheperaArenaVectorEnv(VectorEnv):
    """N Khepera arenas of :class:`~anticipate.envs.KheperaArenaEnv`, stepped together.

    Robot i is the single env reset with seed ``seed + i`` (the single env is a batch of one
    of this env's compiled step): the same spaces (batched), start draws, sensor noise (each
    robot keeps its own NumPy ``PCG64`` generator, stepped inside the compiled call), action
    rule (clipped to [-1, 1], infinities included; a NaN refused), rewards, episode ends and
    ``info`` keys (arrays, each with its ``_key`` mask, as ``SyncVectorEnv`` gives them).
    Autoreset is Gymnasium 1.x's default, next-step (``metadata["autoreset_mode"]``): the
    step after an episode ends returns the robot's next first observation, reward 0, and
    ignores its action.

    Arguments: those of the single env (``render_mode``, ``observation``, ``wall_colour``,
    ``noise_sigma``, ``config``: walls, sensors, task and ``run.precision`` all come from it),
    and

    * ``num_envs``: N robots; ``max_episode_steps``: the time limit (``make_vec`` passes the
      registration's 500), truncating as ``TimeLimit`` does;
    * ``schedule``: a wall-colour schedule (:mod:`anticipate.sim.schedule`, e.g.
      ``"alternate:10"``): episode e of a robot's life has its e-th colour (a life runs from
      a robot's ``reset`` to its next); ``None``: every episode ``wall_colour``;
    * ``controller``: a registered architecture (``"reactive"``, ``"aaa"``, ...): with
      ``reset(options={"genomes": G})`` the controller acts (``step(None)``) and learns
      inside the compiled call, its weights carrying over from episode to episode of a life
      as in the kernel; ``weights`` holds them;
    * ``threads``: units of 64 robots run on this many threads (the call releases the GIL;
      0: numba's thread count, every core); results do not depend on it.  Default 1: a step
      of 1024 robots is a fraction of a millisecond, and on a shared 2-core machine a second
      thread cost more than it gave (``scripts/bench_env.py``);
    * ``render_envs``: the robot drawn by ``render()`` (an int), or a list of robots drawn
      as a grid.

    ``reset(seed=, options=)``: ``seed`` an int (robot i gets ``seed + i``), a list of N, or
    None (each robot keeps its generator).  Options: the single env's ``wall_colour``
    (this episode), ``start`` ((5,) or (N, 5)), ``start_key`` and ``epoch`` (the task's
    keyed start of this episode); Gymnasium's ``reset_mask`` (reset only these robots);
    and the kernel's: ``start_keys`` and ``noise_keys`` (uint64, one a robot: every episode
    e of the life starts and senses as the kernel's epoch ``epoch + e`` with these keys),
    ``schedule``, ``genomes`` ((N, n_genes)) and ``learning_rates`` ((N,) or (N, 2): agent
    and model; default the config's for the architecture).

    ``info`` in a controller's life adds ``epoch`` (the episode's index in the life) and
    ``error`` (the mean learning error of the episode so far, the kernel's ``error``).
    """

    metadata = {"render_modes": ["human", "rgb_array"], "render_fps": 10,
                "autoreset_mode": AutoresetMode.NEXT_STEP}

    def __init__(
        self,
        num_envs: int = 1,
        render_mode: str | None = None,
        observation: str = "pairs",
        wall_colour: str = "dark",
        noise_sigma: float | None = None,
        config: Config | str | None = None,
        max_episode_steps: int | None = None,
        schedule: str | None = None,
        controller: str | None = None,
        threads: int = 1,
        render_envs: int | list[int] = 0,
    ) -> None:
        super().__init__()
        if not (isinstance(num_envs, (int, np.integer)) and num_envs >= 1):
            raise ValueError(f"num_envs {num_envs!r}; allowed: an integer >= 1")
        if not (isinstance(threads, (int, np.integer)) and threads >= 0):
            raise ValueError(f"threads {threads!r}; allowed: an integer >= 0 (0: every core)")
        # the single env checks the arguments and holds every constant of the world
        one = KheperaArenaEnv(render_mode=None, observation=observation,
                              wall_colour=wall_colour, noise_sigma=noise_sigma, config=config)
        self._one = one
        self.num_envs = n = int(num_envs)
        self.render_mode = render_mode
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode {render_mode!r}; allowed: None, 'human', 'rgb_array'")
        self.config, self.task, self.real = one.config, one.task, one.real
        self.observation, self.wall_colour = observation, wall_colour
        self.epoch_steps = one.epoch_steps
        self.max_episode_steps = int(max_episode_steps or self.epoch_steps)
        if self.max_episode_steps < 1:
            raise ValueError(f"max_episode_steps {max_episode_steps!r}; allowed: >= 1")
        self.threads = int(threads) or default_threads()
        self.single_observation_space = one.observation_space
        self.single_action_space = one.action_space
        self.observation_space = batch_space(one.observation_space, n)
        self.action_space = batch_space(one.action_space, n)
        self._schedule = self._parse_schedule(schedule)
        self.controller = controllers.get(controller) if controller is not None else None
        kp = one._kp
        self._sc, self._table_values = one._sc, one._table_values
        td = kp.task_data()
        self._task_args = (one._tp, one._tpath, self._table_values, one._ttable,
                           float(td.table_first), float(td.table_step))
        self._simd = one._w
        self._curve = one._curve
        self._compiled = _lanes.variant(self.task.name, kp.model, kp.precision,
                                        self.controller.name if self.controller else None)
        genes = self.controller.n_genes if self.controller else 0
        state = self.controller.n_state if self.controller else 0
        self._rows = W0 + genes + state
        self._units = -(-n // LANES)
        self._run = _lanes.new_run(n, self._rows, max(td.words, 0), self.real,
                                   observation == "raw", self.max_episode_steps,
                                   bool(one.task_config.crash_scores_zero), one.width,
                                   one.height)
        self._lanes = self._run.SS.reshape(self._units, self._rows, LANES)
        self._out = _lanes.new_out(n, one.observation_space.shape[0])
        self._seeded = np.zeros(n, dtype=bool)
        self._episode = np.zeros(n, dtype=np.int64)  # episode index within the life
        self._epoch0 = np.zeros(n, dtype=np.int64)
        self._once = np.zeros(n, dtype=bool)  # start_key: the keyed start of one episode
        self._autoreset = np.zeros(n, dtype=bool)
        self._genomes: np.ndarray | None = None
        self._rates = np.zeros((n, 2))
        self._task_names = np.full(n, self.task.name, dtype=object)
        self._running = np.full(n, codes.EVENTS[codes.EV_NONE], dtype=object)
        self._colour_names = np.full(n, wall_colour, dtype=object)
        self._all = np.ones(n, dtype=bool)
        self._was_reset = False
        self._pool: ThreadPoolExecutor | None = None
        self._render_envs = self._check_render_envs(render_envs)
        self._trails: dict[int, list[tuple[float, float]]] = {i: [] for i in self._render_envs}
        self._viewer: KheperaArenaEnv | None = None
        self._window = None

    # ----------------------------------------------------------------------------------------
    # Gymnasium's vector API

    def reset(self, *, seed: int | list[int | None] | None = None,
              options: dict[str, Any] | None = None):
        n = self.num_envs
        options = dict(options or {})
        unknown = set(options) - set(RESET_OPTIONS)
        if unknown:
            raise ValueError(f"unknown reset options {sorted(unknown)}; allowed: "
                             + ", ".join(map(repr, RESET_OPTIONS)))
        mask = self._reset_mask(options.pop("reset_mask", None))
        first_seed = None
        if isinstance(seed, (int, np.integer)) and not isinstance(seed, bool):
            first_seed = int(seed)
            seed = [first_seed + i for i in range(n)]
        elif seed is None:
            seed = [None] * n
        if len(seed) != n:
            raise ValueError(f"reset(seed=...) lists {len(seed)} seeds for {n} robots")
        # every option checked before anything changes
        colour = options.get("wall_colour")
        if colour is not None:
            _check_colour(colour)
        schedule = (self._parse_schedule(options["schedule"]) if "schedule" in options
                    else self._schedule)
        start = self._checked_starts(options, mask)
        if self.controller is None and ("genomes" in options or "learning_rates" in options):
            raise ValueError("options['genomes'] need a controller: make the env with "
                             "controller='reactive' (or another registered architecture)")
        if self.controller is not None:
            self._load_genomes(options, mask)
        self._keys(options, mask)
        r = self._run
        if first_seed is not None:
            super().reset(seed=first_seed)
        for i in np.flatnonzero(mask):
            if seed[i] is not None or not self._seeded[i]:
                gen, _ = seeding.np_random(seed[i])
                r.P[i] = pcg_state(gen.bit_generator)
                self._seeded[i] = True
        self._schedule = schedule
        self._episode[mask] = 0
        r.colour[mask] = self._colours(np.zeros(n, np.int64), colour)[mask]
        self._colour_names[mask] = _COLOURS[r.colour[mask]]
        r.epoch[:] = self._epoch0 + self._episode
        if start is not None:
            r.start[mask] = start[mask]
            r.given[:] = mask
        r.begin[:] = mask
        r.keep[:] = ~mask
        self._call(self._compiled.reset_units)
        r.given[:] = False
        r.ks[self._once & mask] = _lanes.START_DRAWN
        self._once[mask] = False
        self._autoreset[mask] = False
        self._was_reset = True
        self._trace_render(mask)
        infos = self._infos(mask)
        return self._out.obs.copy(), infos

    def step(self, actions=None):
        if not self._was_reset:
            raise RuntimeError("step() before reset(); call reset() first")
        r = self._run
        begin = self._autoreset.copy()
        episode = self._episode + begin
        # the new episodes' colours first: a schedule that ends refuses before anything moves
        colour = self._colours(episode, None)[begin] if begin.any() else None
        if self.controller is not None:
            if actions is not None:
                raise ValueError("this env's controller acts: pass step(None) (made with "
                                 f"controller={self.controller.name!r})")
        else:
            self._motors(actions)
        self._episode = episode
        if colour is not None:
            r.colour[begin] = colour
            self._colour_names[begin] = _COLOURS[colour]
        r.epoch[:] = self._epoch0 + self._episode
        r.begin[:] = begin
        r.keep[:] = False
        self._call(self._compiled.step_units)
        o = self._out
        self._autoreset = o.terminated | o.truncated
        self._trace_render(begin)
        return (o.obs.copy(), o.reward.copy(), o.terminated.copy(), o.truncated.copy(),
                self._infos(self._all))

    def render(self):
        if self.render_mode is None:
            return None
        frames = [self._frame(i) for i in self._render_envs]
        if len(frames) == 1:
            frame = frames[0]
        else:
            cols = int(np.ceil(np.sqrt(len(frames))))
            rows = -(-len(frames) // cols)
            h, w, _ = frames[0].shape
            frame = np.full((rows * h, cols * w, 3), 255, dtype=np.uint8)
            for j, f in enumerate(frames):
                frame[(j // cols) * h:(j // cols + 1) * h, (j % cols) * w:(j % cols + 1) * w] = f
        if self.render_mode == "rgb_array":
            return frame
        import matplotlib.pyplot as plt

        if self._window is None:
            plt.ion()
            fig, ax = plt.subplots()
            ax.set_axis_off()
            self._window = (fig, ax.imshow(frame))
        self._window[1].set_data(frame)
        self._window[0].canvas.draw_idle()
        plt.pause(1.0 / self.metadata["render_fps"])
        return None

    def close_extras(self, **kwargs: Any) -> None:
        if self._viewer is not None:
            self._viewer.close()
            self._viewer = None
        if self._window is not None:
            import matplotlib.pyplot as plt

            plt.close(self._window[0])
            self._window = None
        if self._pool is not None:
            self._pool.shutdown()
            self._pool = None

    # ----------------------------------------------------------------------------------------
    # a controller's life

    @property
    def weights(self) -> np.ndarray:
        """The controller's current weights, robot by robot (float64 [N, n_genes])."""
        if self.controller is None:
            raise AttributeError("weights: this env has no controller")
        g = self.controller.n_genes
        w = self._lanes[:, W0:W0 + g, :].transpose(0, 2, 1).reshape(-1, g)
        return w[: self.num_envs].astype(np.float64)

    @property
    def motors(self) -> np.ndarray:
        """The last motor rows, robot by robot ([N, 2]: a controller's outputs in [0, 1], or
        the given wheel speeds in m/s)."""
        m = self._lanes[:, [R_OUT0, R_OUT1], :].transpose(0, 2, 1).reshape(-1, 2)
        return m[: self.num_envs].astype(np.float64)

    # ----------------------------------------------------------------------------------------
    # helpers

    def _call(self, fn) -> None:
        r, o, (tp, path, values, ttable, tfirst, tstep) = self._run, self._out, self._task_args
        args = (self.num_envs, r, o, self._sc, self._simd, self._curve, tp, path, values, ttable,
                tfirst, tstep)
        threads = min(self.threads, self._units)
        if threads == 1:
            fn(0, self._units, *args)
            return
        if self._pool is None:
            self._pool = ThreadPoolExecutor(max_workers=self.threads,
                                            thread_name_prefix="anticipate-vector")
        cuts = np.linspace(0, self._units, threads + 1).astype(int)
        for f in [self._pool.submit(fn, int(a), int(b), *args)
                  for a, b in zip(cuts[:-1], cuts[1:], strict=True)]:
            f.result()

    def _lane_index(self, robots: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return robots // LANES, robots % LANES

    def _motors(self, actions) -> None:
        """Motor actions -> wheel speeds in the motor rows: the single env's rule and code."""
        n = self.num_envs
        if actions is None:
            raise ValueError(f"step(None) needs a controller; pass actions of shape ({n}, 2)")
        _lanes.set_wheels(actions, (n, 2), self._one._max_speed, self._run.SS)

    def _reset_mask(self, mask) -> np.ndarray:
        n = self.num_envs
        if mask is None:
            return np.ones(n, dtype=bool)
        mask = np.asarray(mask)
        if mask.shape != (n,) or mask.dtype != np.bool_ or not mask.any():
            raise ValueError(f"options['reset_mask'] must be a bool array of shape ({n},) with "
                             f"a True, got {mask.dtype} {mask.shape}")
        if not self._was_reset and not mask.all():
            raise ValueError("the first reset() resets every robot: no reset_mask")
        return mask.copy()

    def _per_robot(self, options: dict, key: str, shape: tuple, dtype) -> np.ndarray:
        n = self.num_envs
        try:
            v = np.asarray(options[key], dtype=dtype)
            return np.broadcast_to(v, (n, *shape)).copy()
        except (TypeError, ValueError, OverflowError):
            raise ValueError(f"options[{key!r}] of shape {np.shape(options[key])}; expected "
                             f"{shape or 'a scalar'} or ({n}, *{shape}) of {np.dtype(dtype).name}"
                             ) from None

    def _keys(self, options: dict, mask: np.ndarray) -> None:
        """The kernel's keys of the lives (start_keys, noise_keys, epoch) or one episode's
        (start_key, epoch)."""
        r = self._run
        if "start_keys" in options and "start_key" in options:
            raise ValueError("options 'start_keys' (the life) and 'start_key' (one episode): "
                             "give one")
        epoch = options.get("epoch", 0)
        if not (isinstance(epoch, (int, np.integer)) and epoch >= 0):
            raise ValueError(f"options['epoch'] = {epoch!r}; allowed: an integer >= 0")
        for key in ("start_keys", "start_key"):
            if key in options:
                if key == "start_key" and self.task.name == "target":
                    raise ValueError("options['start_key'] is the single env's for the area "
                                     "and tracking tasks; for the target task give 'start' or "
                                     "the life's 'start_keys'")
                r.sk[mask] = self._per_robot(options, key, (), np.uint64)[mask]
                r.ks[mask] = _lanes.START_KEYED
                self._once[mask] = key == "start_key"
                break
        else:
            r.ks[mask] = _lanes.START_DRAWN
        self._epoch0[mask] = int(epoch)
        if "noise_keys" in options:
            if not mask.all() and not r.keyed_noise:
                raise ValueError("options['noise_keys'] on a partial reset: the robots' noise "
                                 "is drawn from their generators; give noise keys to a full reset")
            r.nk[mask] = self._per_robot(options, "noise_keys", (), np.uint64)[mask]
            self._run = r = r._replace(keyed_noise=True)
        elif mask.all():
            self._run = r._replace(keyed_noise=False)
        elif r.keyed_noise:
            raise ValueError("a partial reset of lives with the kernel's noise needs their "
                             "options['noise_keys']")

    def _checked_starts(self, options: dict, mask: np.ndarray) -> np.ndarray | None:
        """options['start'] as (N, 5), each masked robot's checked as the single env checks it."""
        if options.get("start") is None:
            return None
        if self.task.name != "target":
            raise ValueError(f"options['start'] is for the target task; the {self.task.name!r} "
                             "task starts from options['start_key'] (and 'epoch')")
        start = np.asarray(options["start"], dtype=np.float64)
        if start.shape not in ((5,), (self.num_envs, 5)):
            raise ValueError(f"options['start'] of shape {start.shape}; expected (5,) or "
                             f"({self.num_envs}, 5): x, y, th, target_x, target_y")
        start = np.broadcast_to(start, (self.num_envs, 5)).copy()
        for i in np.flatnonzero(mask):
            start[i] = self._one._checked_start(start[i])
        return start

    def _load_genomes(self, options: dict, mask: np.ndarray) -> None:
        ctrl, r = self.controller, self._run
        g = ctrl.n_genes
        if "genomes" in options:
            G = np.asarray(options["genomes"], dtype=np.float64)
            if G.shape != (self.num_envs, g):
                raise ValueError(f"options['genomes'] of shape {G.shape}; {ctrl.name} needs "
                                 f"({self.num_envs}, {g})")
            if not np.all(np.isfinite(G[mask])):
                raise ValueError("options['genomes'] has non-finite genes")
            if self._genomes is None:
                self._genomes = np.zeros((self.num_envs, g))
            self._genomes[mask] = G[mask]
        elif self._genomes is None:
            raise ValueError(f"the first reset() of a {ctrl.name} env needs options['genomes'] "
                             f"of shape ({self.num_envs}, {g})")
        if "learning_rates" in options:
            lr = np.asarray(options["learning_rates"], dtype=np.float64)
            lr = np.broadcast_to(lr[..., None] if lr.ndim <= 1 else lr, (self.num_envs, 2))
            self._rates[mask] = lr[mask]
        else:
            self._rates[mask] = self._default_rates()
        u, k = self._lane_index(np.flatnonzero(mask))
        V = self._lanes
        V[u, W0:W0 + g, k] = self._genomes[mask]  # a new life: the genome, zero scratch
        V[u, W0 + g:, k] = 0.0
        V[u, R_LR, k] = self._rates[mask, 0]
        V[u, R_LR2, k] = self._rates[mask, 1]
        r.fit[mask] = 0.0

    def _default_rates(self) -> tuple[float, float]:
        cfg = self.config
        if cfg.controller.arch == self.controller.name:
            return self._one._kp.rates
        return ControllerConfig(arch=self.controller.name).learning_rates

    def _parse_schedule(self, schedule: str | None) -> Schedule | None:
        self._colour_table = np.zeros(0, dtype=np.int8)
        if schedule is None:
            return None
        return parse_schedule(schedule, start=self.wall_colour)

    def _colours(self, episode: np.ndarray, first: str | None) -> np.ndarray:
        """The wall colour of each robot's episode ``episode`` (the first may be overridden)."""
        n = self.num_envs
        if self._schedule is None:
            out = np.full(n, codes.COLOURS.index(self.wall_colour), dtype=np.int8)
        else:  # the schedule's colours, computed ahead in doubling blocks
            top = int(episode.max()) + 1
            if self._colour_table.size < top:
                self._colour_table = self._schedule.colours(
                    max(top, 2 * self._colour_table.size, 64)
                    if self._schedule.open_ended else top)
            out = self._colour_table[episode]
        if first is not None:
            out = np.where(episode == 0, codes.COLOURS.index(first), out).astype(np.int8)
        return out

    def _infos(self, mask: np.ndarray) -> dict[str, Any]:
        """The single env's info keys as ``SyncVectorEnv`` batches them (zeros where a robot
        was not reset)."""
        o, n = self._out, self.num_envs
        target = self.task.name == "target"
        if target:
            fitness = np.where(o.outcome == codes.EV_TARGET,
                               (self.epoch_steps - o.step).astype(np.float64), 0.0)
            score = np.zeros(n)
        else:
            fitness, score = self._run.fit.copy(), o.score.copy()
        outcome = self._running.copy()  # names (object arrays) only where they change
        ended = np.flatnonzero(o.outcome)
        outcome[ended] = _EVENTS[o.outcome[ended]]
        values = {"pose": o.pose.copy(), "target": o.target.copy(), "sensors": o.sensors.copy(),
                  "inputs": o.inputs.copy(), "step": o.step.copy(),
                  "outcome": outcome, "wall_colour": self._colour_names.copy(),
                  "task": self._task_names.copy(),
                  "score": score, "fitness": fitness}
        if self.controller is not None:
            values["epoch"] = self._episode.copy()
            values["error"] = o.error.copy()
        infos: dict[str, Any] = {}
        some = not mask.all()
        for key, v in values.items():
            if some:
                v[~mask] = None if v.dtype == object else 0
            infos[key] = v
            infos[f"_{key}"] = mask.copy()
        return infos

    # ----------------------------------------------------------------------------------------
    # rendering: the single env's drawing, robot by robot

    def _check_render_envs(self, which) -> list[int]:
        robots = [which] if isinstance(which, (int, np.integer)) else list(which)
        if not robots or any(not (0 <= int(i) < self.num_envs) for i in robots):
            raise ValueError(f"render_envs {which!r}; allowed: robots in [0, {self.num_envs})")
        return [int(i) for i in robots]

    def _trace_render(self, began: np.ndarray) -> None:
        if self.render_mode is None:
            return
        for i, trail in self._trails.items():
            if began[i]:
                trail.clear()
            trail.append((float(self._out.pose[i, 0]), float(self._out.pose[i, 1])))

    def _frame(self, i: int) -> np.ndarray:
        """Robot i drawn by a single env holding its state."""
        if self._viewer is None:
            self._viewer = KheperaArenaEnv(render_mode="rgb_array", observation=self.observation,
                                           config=self.config)
        v, o, r = self._viewer, self._out, self._run
        u, k = divmod(i, LANES)
        for field in ("pose", "target", "sensors", "inputs", "step", "outcome", "score"):
            getattr(v._out, field)[0] = getattr(o, field)[i]
        v._run.fit[0] = r.fit[i]
        v._colour = codes.COLOURS[int(r.colour[i])]
        if v._run.TSS.size:
            v._run.TSS[0].reshape(-1, LANES)[:, 0] = r.TSS[u].reshape(-1, LANES)[:, k]
        v._trail = list(self._trails[i])
        return v.render()


def make_vector_env(num_envs: int = 1, **kwargs: Any) -> KheperaArenaVectorEnv:
    """The registration's ``vector_entry_point``: ``gym.make_vec(ENV_ID, num_envs,
    vectorization_mode="vector_entry_point", **kwargs)``."""
    return KheperaArenaVectorEnv(num_envs=num_envs, **kwargs)


__all__ = ["KheperaArenaVectorEnv", "make_vector_env"]
