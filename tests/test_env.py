"""The Gymnasium arena (issue 6): Gymnasium's API, seeded determinism, and the kernel's physics.

The reference for "same physics" is the compiled lifetime kernel: with sensor noise off and
the kernel's start, a genome driven through the environment by :class:`ControllerAgent` must
retrace the kernel's trace of the same life.
"""

from __future__ import annotations

import os
import subprocess
import sys
import warnings
from pathlib import Path

import numpy as np
import pytest

gym = pytest.importorskip("gymnasium")

from gymnasium.utils.env_checker import check_env  # noqa: E402

import anticipate.envs  # noqa: E402, F401  (registers the environment)
from anticipate import controllers  # noqa: E402
from anticipate.config import preset, replace, to_toml  # noqa: E402
from anticipate.envs import ENV_ID, ControllerAgent, KheperaArenaEnv, load_champion  # noqa: E402
from anticipate.kernel import TRACE_FIELDS, KernelParams, run_lives, start_state  # noqa: E402
from anticipate.sim import codes  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
X, Y, TH, R0 = (TRACE_FIELDS.index(f) for f in ("x", "y", "th", "r0"))
N_LIVES = 64


def _subprocess_env() -> dict[str, str]:
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join(p for p in (str(ROOT / "src"), env.get("PYTHONPATH"))
                                        if p)
    env["MPLBACKEND"] = "Agg"
    return env


# ------------------------------------------------------------------------------------------
# Gymnasium's API


@pytest.mark.parametrize("kwargs", [
    {},
    {"render_mode": "rgb_array"},
    {"observation": "raw", "wall_colour": "white"},
    {"noise_sigma": 0.0, "config": "quick"},
])
def test_check_env_passes_without_warnings(kwargs, monkeypatch):
    """Gymnasium's env_checker accepts the registered env (every render mode included, as the
    spec lets it make them) and emits not a single warning."""
    monkeypatch.setenv("MPLBACKEND", "Agg")
    env = gym.make(ENV_ID, **kwargs)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(env.unwrapped)
    env.close()


def test_make_registers_the_spaces_and_the_time_limit():
    """``gymnasium.make`` works after ``import anticipate.envs``; 4 (or 8) float32 inputs in
    [0, 1], 2 float32 actions in [-1, 1]; 500 steps at most."""
    env = gym.make(ENV_ID)
    assert env.spec.max_episode_steps == 500
    assert env.observation_space == gym.spaces.Box(0.0, 1.0, (4,), np.float32)
    assert env.action_space == gym.spaces.Box(-1.0, 1.0, (2,), np.float32)
    assert gym.make(ENV_ID, observation="raw").observation_space.shape == (8,)
    obs, info = env.reset(seed=3)
    assert obs.dtype == np.float32 and obs.shape == (4,)
    assert set(info) >= {"pose", "sensors", "outcome", "wall_colour"}
    assert info["outcome"] == "running" and info["wall_colour"] == "dark"
    np.testing.assert_allclose(obs, info["inputs"].astype(np.float32))
    np.testing.assert_allclose(info["inputs"], info["sensors"].reshape(4, 2).mean(axis=1))


def test_standing_still_times_out_at_epoch_steps():
    """With both wheels still nothing can happen but a timeout: truncated, not terminated,
    exactly at the config's epoch length (100 in the quick preset), reward 0 throughout."""
    env = KheperaArenaEnv(config="quick")
    env.reset(seed=0)
    for t in range(1, 101):
        obs, reward, terminated, truncated, info = env.step(np.zeros(2, dtype=np.float32))
        assert reward == 0.0 and not terminated
        assert truncated == (t == 100)
    assert info["outcome"] == "timeout" and info["step"] == 100
    with pytest.raises(RuntimeError, match="reset"):
        env.step(np.zeros(2))


def test_target_reward_is_the_papers_fitness():
    """Driving straight into the target at step t terminates with reward 500 - t; driving into
    a wall terminates with reward 0 (crash)."""
    env = KheperaArenaEnv(noise_sigma=0.0)
    # heading +x at full speed: 8 mm a step; the target centre 0.105 m ahead
    env.reset(options={"start": (0.1, 0.1, 0.0, 0.205, 0.1)})
    rewards = []
    while True:
        _, reward, terminated, truncated, info = env.step(np.ones(2))
        rewards.append(reward)
        if terminated or truncated:
            break
    # 0.105 m - 0.02 m = 0.085 m to the target's rim at 0.008 m a step: inside from step 11
    assert info["outcome"] == "target" and info["step"] == 11
    assert rewards == [0.0] * 10 + [489.0]
    env.reset(options={"start": (0.1, 0.1, np.pi, 0.5, 0.1)})
    for _ in range(100):
        _, reward, terminated, _, info = env.step(np.ones(2))
        if terminated:
            break
    assert info["outcome"] == "crash" and reward == 0.0
    assert info["pose"][0] - env.robot_radius <= 0.0


def test_reset_options():
    """``start`` sets pose and target exactly (in the kernel's float32); ``wall_colour`` holds
    for that episode only; white walls read at least as high as dark ones from the same pose."""
    env = KheperaArenaEnv(noise_sigma=0.0)
    start = (0.05, 0.04, 2.5, 0.4, 0.1)
    _, dark = env.reset(options={"start": start})
    _, white = env.reset(options={"start": start, "wall_colour": "white"})
    exact = np.array(start, dtype=np.float32).astype(np.float64)
    np.testing.assert_array_equal(white["pose"], exact[:3])
    np.testing.assert_array_equal(white["target"], exact[3:])
    assert (dark["wall_colour"], white["wall_colour"]) == ("dark", "white")
    assert np.all(white["sensors"] >= dark["sensors"])
    assert white["sensors"].sum() > dark["sensors"].sum() > 0
    assert env.reset()[1]["wall_colour"] == "dark"
    with pytest.raises(ValueError, match="wall_colour"):
        env.reset(options={"wall_colour": "grey"})
    with pytest.raises(ValueError, match="touches a wall"):
        env.reset(options={"start": (0.01, 0.1, 0.0, 0.3, 0.1)})
    with pytest.raises(ValueError, match="unknown reset options"):
        env.reset(options={"colour": "dark"})


def test_default_starts_follow_the_spec():
    """SPEC §1 starts: robot disc >= 1 mm inside the walls, target disc inside the arena,
    robot centre never inside the target."""
    env = KheperaArenaEnv()
    env.reset(seed=11)
    lo = env.robot_radius + env.start_margin
    for _ in range(300):
        _, info = env.reset()
        x, y, th = info["pose"]
        tx, ty = info["target"]
        assert lo <= x <= env.width - lo and lo <= y <= env.height - lo
        assert -np.pi <= th < np.pi
        assert env.target_radius <= tx <= env.width - env.target_radius
        assert env.target_radius <= ty <= env.height - env.target_radius
        assert np.hypot(x - tx, y - ty) >= env.target_radius


def test_a_seeded_start_and_noise_are_numpys_draws():
    """The start of ``reset(seed=s)`` is SPEC §1's start from 5 uniforms of the seed's NumPy
    generator (``np_random.random(5)``, drawn again while the robot is inside the target),
    its sensor noise the next 8 standard normals, and ``env.np_random`` goes on from there:
    the compiled step draws NumPy's own bits."""
    from gymnasium.utils import seeding

    from anticipate.sim import world

    env = KheperaArenaEnv(noise_sigma=0.0)
    for seed in (0, 1, 12345):
        _, info = env.reset(seed=seed)
        g, _ = seeding.np_random(seed)
        while True:
            u = g.random(5)
            x, y, th = world.start_pose(u[0], u[1], u[2], env.width, env.height,
                                        env.robot_radius, env.start_margin)
            tx, ty = world.target_position(u[3], u[4], env.width, env.height,
                                           env.target_radius)
            if not world.in_target(x, y, tx, ty, env.target_radius):
                break
        exact = np.array([x, y, th, tx, ty], dtype=np.float32).astype(np.float64)
        np.testing.assert_array_equal(np.r_[info["pose"], info["target"]], exact)
        g.standard_normal(8)
        assert env.np_random.random() == g.random()
        env.step(np.zeros(2))  # 8 more normals, then the generator is handed out again
        g.standard_normal(8)
        assert env.np_random.integers(0, 2**63) == g.integers(0, 2**63)


# ------------------------------------------------------------------------------------------
# determinism


def _rollout(env, seed, n_steps):
    env.action_space.seed(seed)
    out = []
    obs, info = env.reset(seed=seed)
    for _ in range(n_steps):
        out.append((obs, 0.0, False, False, info["pose"], info["sensors"]))
        obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
        out[-1] = (obs, reward, terminated, truncated, info["pose"], info["sensors"])
        if terminated or truncated:
            obs, info = env.reset()
    return out


def test_seeded_rollouts_are_identical():
    """Two environments reset with the same seed (noise on, several episodes) give identical
    rollouts bit for bit; another seed gives another rollout."""
    a = _rollout(gym.make(ENV_ID), 7, 1200)
    b = _rollout(gym.make(ENV_ID), 7, 1200)
    c = _rollout(gym.make(ENV_ID), 8, 1200)
    assert sum(r[2] or r[3] for r in a) >= 2  # the rollout spans several episodes
    for ra, rb in zip(a, b, strict=True):
        for va, vb in zip(ra, rb, strict=True):
            np.testing.assert_array_equal(va, vb)
    assert not np.array_equal(a[0][4], c[0][4])


# ------------------------------------------------------------------------------------------
# same physics as the compiled kernel


def _kernel_lives(arch, lr, colour, n_epochs=1, seed=2024):
    """64 random "champions" (genes uniform in [-3, 3]) live one life each in the kernel,
    sensor noise off, every (life, epoch) traced."""
    ctrl = controllers.get(arch)
    genomes = np.random.default_rng(seed).uniform(-3.0, 3.0, (N_LIVES, ctrl.n_genes))
    colours = np.full((N_LIVES, n_epochs), codes.COLOURS.index(colour), dtype=np.int8)
    start_keys = np.arange(N_LIVES, dtype=np.uint64) + np.uint64(10_000 + seed)
    noise_keys = start_keys + np.uint64(1_000_000)
    params = KernelParams(noise_sigma=0.0, learning_rate=lr)
    trace = [(i, e) for i in range(N_LIVES) for e in range(n_epochs)]
    lives = run_lives(ctrl, genomes, colours, start_keys, noise_keys, params, trace=trace)
    traces = lives.traces.reshape(N_LIVES, n_epochs, params.epoch_steps, -1)
    return ctrl, genomes, start_keys, params, lives, traces


def _path_length(tr):
    ok = ~np.isnan(tr[:, X])
    return float(np.sum(np.hypot(np.diff(tr[ok, X]), np.diff(tr[ok, Y]))))


def _replay(ctrl, genome, lr, colour, params, start_key, epochs, n_steps):
    """The same life in the environment: poses and sensors after each step, per epoch."""
    env = KheperaArenaEnv(noise_sigma=0.0, wall_colour=colour)
    agent = ControllerAgent(ctrl, genome, learning_rate=lr, learning=True)
    c = codes.COLOURS.index(colour)
    out = []
    for e in range(epochs):
        start = start_state(ctrl, params, start_key, e, c)
        obs, info = env.reset(seed=e, options={"start": start})
        poses, readings, ret = [], [], 0.0
        for _ in range(n_steps):
            readings.append(info["sensors"])
            obs, reward, terminated, truncated, info = env.step(agent.policy(obs, info))
            poses.append(info["pose"])
            ret += reward
            if terminated or truncated:
                break
        out.append((np.array(poses), np.array(readings), info["outcome"], ret))
    return out


def _max_deviation(trace, poses):
    n = len(poses)
    return float(np.max(np.hypot(trace[:n, X] - poses[:, 0], trace[:n, Y] - poses[:, 1])))


def test_reactive_champion_retraces_the_kernel_over_a_whole_epoch():
    """Noise off, the kernel's start: a reactive genome that lives the whole 500-step epoch
    (timeout) follows the kernel's trace exactly (every bit of pose and readings: the same
    functions, compiled the same way, in the same float32), and the episode ends as the
    kernel's epoch did."""
    ctrl, genomes, keys, params, lives, traces = _kernel_lives("reactive", 0.0, "dark")
    full = [i for i in range(N_LIVES) if lives.step[i, 0] == params.epoch_steps]
    assert full, "no reactive life lasted a whole epoch"
    i = max(full, key=lambda j: _path_length(traces[j, 0]))  # the one that moves the most
    tr = traces[i, 0]
    assert _path_length(tr) > 0.5  # m: a real trajectory, not a robot turning on the spot
    [(poses, readings, outcome, ret)] = _replay(ctrl, genomes[i], 0.0, "dark", params,
                                                int(keys[i]), 1, params.epoch_steps)
    assert len(poses) == params.epoch_steps and outcome == "timeout" and ret == 0.0
    dev = _max_deviation(tr, poses)
    print(f"reactive life {i}: max deviation {dev:.3g} m over {len(poses)} steps")
    assert dev == 0.0
    np.testing.assert_array_equal(poses[:, 2], tr[:, TH])
    np.testing.assert_array_equal(readings, tr[:, R0:R0 + 8])


def test_aaa_champion_learning_retraces_the_kernel_for_100_steps():
    """Noise off, learning on (lr 0.1), white walls: an AAA genome that lives >= 100 steps
    follows the kernel's trace exactly over its first 100 steps."""
    ctrl, genomes, keys, params, lives, traces = _kernel_lives("aaa", 0.1, "white")
    long = [i for i in range(N_LIVES) if lives.step[i, 0] >= 100]
    assert long, "no AAA life lasted 100 steps"
    i = max(long, key=lambda j: _path_length(traces[j, 0, :100]))
    tr = traces[i, 0]
    [(poses, _, _, _)] = _replay(ctrl, genomes[i], 0.1, "white", params, int(keys[i]), 1, 100)
    assert len(poses) == 100
    dev = _max_deviation(tr, poses)
    print(f"aaa life {i}: max deviation {dev:.3g} m over 100 steps")
    assert dev == 0.0


def test_aaa_learning_carries_over_epochs_as_in_the_kernel():
    """A life of 3 epochs, learning on: the agent keeps its learned weights from episode to
    episode as the kernel does from epoch to epoch, so every epoch retraces the kernel
    (exactly, at every step), with the kernel's outcome, step and fitness."""
    ctrl, genomes, keys, params, lives, traces = _kernel_lives("aaa", 0.1, "dark", n_epochs=3,
                                                               seed=7)
    i = max(range(N_LIVES), key=lambda j: int(lives.step[j].sum()))
    out = _replay(ctrl, genomes[i], 0.1, "dark", params, int(keys[i]), 3, params.epoch_steps)
    names = ("timeout", "target", "crash")
    for e, (poses, _, outcome, ret) in enumerate(out):
        assert len(poses) == lives.step[i, e]
        assert outcome == names[lives.outcome[i, e]]
        assert ret == lives.fitness[i, e]
        assert _max_deviation(traces[i, e], poses) == 0.0


def test_table_sensor_model_retraces_the_kernel(data_file):
    """``sensors.model = "table"`` (the sampled EvoRobot table): reactive lives retrace the
    kernel's table-model traces to 1e-6 m until their epochs end."""
    from anticipate.sim.sensors import load_sample

    sample = data_file("khepera-wall.sample")

    ctrl = controllers.get("reactive")
    n = 8
    genomes = np.random.default_rng(0).uniform(-3.0, 3.0, (n, ctrl.n_genes))
    keys = np.arange(n, dtype=np.uint64) + np.uint64(77)
    params = KernelParams(noise_sigma=0.0, sensor_model="table", table=load_sample(sample))
    lives = run_lives(ctrl, genomes, np.zeros((n, 1), np.int8), keys, keys + np.uint64(9),
                      params, trace=[(i, 0) for i in range(n)])
    cfg = replace(preset("paper"), **{"sensors.model": "table", "sensors.table_file": str(sample)})
    env = KheperaArenaEnv(noise_sigma=0.0, config=cfg)
    assert max(lives.step[:, 0]) == params.epoch_steps
    for i in range(n):
        agent = ControllerAgent(ctrl, genomes[i])
        obs, info = env.reset(options={"start": start_state(ctrl, params, int(keys[i]), 0, 0)})
        poses = []
        for _ in range(params.epoch_steps):
            obs, _, terminated, truncated, info = env.step(agent.policy(obs, info))
            poses.append(info["pose"])
            if terminated or truncated:
                break
        assert len(poses) == lives.step[i, 0]
        assert _max_deviation(lives.traces[i], np.array(poses)) <= 1e-6


# ------------------------------------------------------------------------------------------
# agents, rendering, packaging, examples


def test_controller_agent_matches_the_reference_forward_pass():
    """Frozen weights: the agent's action is 2 o - 1 for the numpy reference's motors o
    (to 1e-12 in float64, to float32 rounding in the default float32)."""
    from anticipate.controllers import reactive

    g = np.random.default_rng(0).uniform(-1, 1, reactive.CONTROLLER.n_genes)
    s = np.array([0.1, 0.7, 0.3, 0.0])
    ref = 2 * reactive.act_reference(g, s) - 1
    double = ControllerAgent("reactive", g, precision="float64").act(s, first=True)
    np.testing.assert_allclose(double, ref, atol=1e-12)
    single = ControllerAgent("reactive", g).act(s, first=True)
    assert single.dtype == np.float32
    np.testing.assert_allclose(single, ref, atol=2e-6)
    with pytest.raises(ValueError, match="37 genes"):
        ControllerAgent("reactive", g[:-1])


def test_render_rgb_array_is_an_image_of_the_arena():
    """rgb_array: an H x W x 3 uint8 frame at 1 px a mm (arena plus a 1 cm border); the
    robot's drawing moves with it."""
    env = KheperaArenaEnv(render_mode="rgb_array", noise_sigma=0.0)
    env.reset(options={"start": (0.1, 0.1, 0.0, 0.5, 0.1)})
    f0 = env.render()
    assert f0.dtype == np.uint8 and f0.shape == (220, 620, 3)
    for _ in range(10):
        env.step(np.ones(2))
    f1 = env.render()
    assert f1.shape == f0.shape and not np.array_equal(f0, f1)
    assert len(np.unique(f0.reshape(-1, 3), axis=0)) > 5
    env.close()


def test_human_mode_constructs():
    env = gym.make(ENV_ID, render_mode="human")
    assert env.render_mode == "human"
    env.close()


def test_import_without_gymnasium_says_how_to_install():
    """Without Gymnasium, ``import anticipate.envs`` fails with the pip command to run."""
    code = ("import sys; sys.modules['gymnasium'] = None\n"
            "try:\n    import anticipate.envs\n"
            "except ImportError as e:\n    print(e)\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         env=_subprocess_env(), check=True, timeout=120)
    assert 'pip install "anticipate-khepera[gym]"' in out.stdout


def test_random_agent_example_runs():
    """Smoke test of examples/random_agent.py on a tiny budget."""
    out = subprocess.run(
        [sys.executable, str(ROOT / "examples" / "random_agent.py"), "--episodes", "2",
         "--max-steps", "20", "--seed", "1"],
        capture_output=True, text=True, env=_subprocess_env(), timeout=300)
    assert out.returncode == 0, out.stderr
    assert "episode 0:" in out.stdout


def test_load_champion_reads_the_keys_evolve_writes(tmp_path):
    """A champion.npz with the keys `anticipate evolve` writes (genome, arch, config as TOML)
    gives the controller, genome and config (the old examples/drive_champion.py is now
    `anticipate animate`, tested in tests/test_animate.py)."""
    cfg = replace(preset("quick"), **{"controller.arch": "aaa"})
    genome = np.random.default_rng(1).uniform(-1, 1, controllers.get("aaa").n_genes)
    champ = tmp_path / "champion.npz"
    np.savez(champ, genome=genome, arch=np.array("aaa"), config=np.array(to_toml(cfg)))
    ctrl, g, c = load_champion(champ)
    assert ctrl.name == "aaa" and np.array_equal(g, genome) and c == cfg
