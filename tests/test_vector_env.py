"""The native vector env (anticipate.envs.vector): Gymnasium's vector API, the same world as
N single envs under SyncVectorEnv (bit for bit, every task, across autoresets), a controller
on the lanes equal to run_lives, and an outside optimizer driving it."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np
import pytest

gym = pytest.importorskip("gymnasium")

from gymnasium.vector import AutoresetMode  # noqa: E402

import anticipate.envs  # noqa: E402, F401  (registers the environment)
from anticipate import controllers  # noqa: E402
from anticipate.config import preset, replace  # noqa: E402
from anticipate.envs import ENV_ID, KheperaArenaVectorEnv  # noqa: E402
from anticipate.envs._lanes import ACTION_RULE  # noqa: E402
from anticipate.kernel import KernelParams, run_lives  # noqa: E402
from anticipate.sim import codes  # noqa: E402
from anticipate.sim import rng as sim_rng  # noqa: E402
from anticipate.sim.schedule import parse_schedule  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]


def _native(n, **kw):
    return gym.make_vec(ENV_ID, num_envs=n, vectorization_mode="vector_entry_point", **kw)


def _sync(n, **kw):
    return gym.make_vec(ENV_ID, num_envs=n, vectorization_mode="sync", **kw)


def _same(a, b, what):
    """Equal bit for bit (NaN where NaN: the area task has no target)."""
    if isinstance(a, dict):
        assert a.keys() == b.keys(), (what, sorted(set(a) ^ set(b)))
        for k in a:
            _same(a[k], b[k], f"{what}[{k!r}]")
        return
    if isinstance(a, tuple):
        assert isinstance(b, tuple) and len(a) == len(b), what
        for j, (x, y) in enumerate(zip(a, b, strict=True)):
            _same(x, y, f"{what}[{j}]")
        return
    a, b = np.asarray(a), np.asarray(b)
    assert a.dtype == b.dtype and a.shape == b.shape, (what, a.dtype, b.dtype, a.shape, b.shape)
    if a.dtype == object:
        assert list(a) == list(b), what
    else:
        np.testing.assert_array_equal(a, b, err_msg=what)


def _actions(rng, n, bias):
    """Random wheel speeds, forward-biased so that robots reach targets and walls."""
    return (rng.uniform(-1.0, 1.0, (n, 2)) * 0.6 + bias).astype(np.float32)


# ------------------------------------------------------------------------------------------
# NumPy's generator, copied


def test_pcg64_and_its_samplers_are_numpys():
    """A robot's generator draws NumPy's bits: random(), standard_normal() (the ziggurat's
    tails included: 200,000 draws) and integers(0, 2**63), from seeded states."""
    for seed in (0, 7, 2**40 + 3):
        g = np.random.Generator(np.random.PCG64(np.random.SeedSequence(seed)))
        P = np.array([sim_rng.pcg_state(g.bit_generator)], dtype=np.uint64)
        z = np.zeros(200_000)
        sim_rng.pcg_draws(P, 0, z.size, 1, z)
        np.testing.assert_array_equal(z, g.standard_normal(z.size))
        u = np.zeros(1000)
        sim_rng.pcg_draws(P, 0, u.size, 0, u)
        np.testing.assert_array_equal(u, g.random(u.size))
        k = np.zeros(50, dtype=np.uint64)
        sim_rng.pcg_draws(P, 0, k.size, 2, k)
        assert k.tolist() == [int(g.integers(0, 2**63)) for _ in range(50)]
        sim_rng.pcg_set_state(g.bit_generator, P[0])
        sim_rng.pcg_draws(P, 0, 1, 0, u)
        assert g.random() == u[0]


# ------------------------------------------------------------------------------------------
# Gymnasium's vector API


def test_make_vec_gives_the_native_env_with_the_spaces_and_metadata():
    env = _native(3)
    assert isinstance(env.unwrapped, KheperaArenaVectorEnv)
    assert env.metadata["autoreset_mode"] == AutoresetMode.NEXT_STEP
    assert env.single_observation_space == gym.spaces.Box(0.0, 1.0, (4,), np.float32)
    assert env.observation_space.shape == (3, 4) and env.action_space.shape == (3, 2)
    assert env.unwrapped.max_episode_steps == 500 and env.spec.id == ENV_ID
    obs, info = env.reset(seed=0)
    assert obs.dtype == np.float32 and env.observation_space.contains(obs)
    assert list(info["outcome"]) == ["running"] * 3 and info["_outcome"].all()
    assert _native(2, observation="raw").single_observation_space.shape == (8,)
    assert isinstance(gym.make_vec(ENV_ID, num_envs=2).unwrapped, KheperaArenaVectorEnv)
    assert isinstance(_sync(2), gym.vector.SyncVectorEnv)  # sync and async stay Gymnasium's
    env.close()


def test_bad_input_is_one_clear_error():
    env = _native(4)
    with pytest.raises(RuntimeError, match="before reset"):
        env.step(np.zeros((4, 2)))
    env.reset(seed=0)
    for bad, msg in [(np.zeros((3, 2)), r"shape \(3, 2\); expected \(4, 2\)"),
                     (np.full((4, 2), np.nan), r"actions\[0\].*holds a NaN"),
                     (None, "needs a controller")]:
        with pytest.raises(ValueError, match=msg):
            env.step(bad)
    with pytest.raises(ValueError, match="unknown reset options"):
        env.reset(options={"colour": "dark"})
    with pytest.raises(ValueError, match="need a controller"):
        env.reset(options={"genomes": np.zeros((4, 37))})
    with pytest.raises(ValueError, match="reset_mask"):
        env.reset(options={"reset_mask": np.zeros(4, dtype=bool)})
    with pytest.raises(ValueError, match="num_envs"):
        KheperaArenaVectorEnv(num_envs=0)
    with pytest.raises(ValueError, match="wall_colour"):
        env.reset(options={"wall_colour": "grey"})


def test_one_action_rule_for_both_envs():
    """Actions outside [-1, 1], infinities included, are clipped, and an action that holds a
    NaN is refused before anything moves: the vector env, SyncVectorEnv and each robot's
    single env give equal results over a sequence of such actions, and refuse the NaN
    alike, after which each goes on as if it had never seen it."""
    n, inf, nan = 3, np.inf, np.nan
    assert "clipped" in ACTION_RULE and "NaN is refused" in ACTION_RULE
    native, sync = _native(n), _sync(n)
    singles = [gym.make(ENV_ID) for _ in range(n)]
    first = [e.reset(seed=5 + i) for i, e in enumerate(singles)]
    _same(native.reset(seed=5), sync.reset(seed=5), "reset")
    np.testing.assert_array_equal(native.reset(seed=5)[0], np.stack([o for o, _ in first]))
    rng = np.random.default_rng(1)
    ended, ends = np.zeros(n, dtype=bool), 0
    wild = [[inf, 0.5], [-inf, inf], [3.0, -inf], [1e300, -2.5], [inf, inf], [-1.0, 1.0]]
    for t in range(150):
        a = np.asarray(_actions(rng, n, 0.5), dtype=np.float64)
        a[t % n] = wild[t % len(wild)]
        if t % 7 == 3:  # a NaN (robot 0's: SyncVectorEnv steps its envs in turn), refused
            bad = a.copy()
            bad[0, t % 2] = nan
            for env in (native, sync):
                with pytest.raises(ValueError, match="holds a NaN"):
                    env.step(bad)
            if not ended[0]:
                with pytest.raises(ValueError, match="holds a NaN"):
                    singles[0].step(bad[0])
        out, ref = native.step(a), sync.step(a)
        _same(out, ref, f"step {t}")
        for i, env in enumerate(singles):  # next-step autoreset, as the vector envs
            if ended[i]:
                obs, info = env.reset()
            else:
                obs, _, _, _, info = env.step(a[i])
            np.testing.assert_array_equal(obs, out[0][i], err_msg=f"robot {i}, step {t}")
            np.testing.assert_array_equal(info["pose"], out[4]["pose"][i])
        ended = ref[2] | ref[3]
        ends += int(ended.sum())
    assert ends >= 3  # the clipped actions drove robots into walls
    native.close()
    sync.close()


def test_a_refused_reset_changes_nothing():
    """A reset refused for a bad option leaves every robot as it was: the env goes on as its
    twin that never saw the call."""
    a, b = _native(5), _native(5)
    a.reset(seed=2)
    b.reset(seed=2)
    rng = np.random.default_rng(0)
    acts = [_actions(rng, 5, 0.3) for _ in range(40)]
    for act in acts[:10]:
        a.step(act)
        b.step(act)
    for bad in ({"start": np.zeros(4)}, {"start": (0.01, 0.1, 0.0, 0.3, 0.1)},
                {"schedule": "grey:3"}, {"wall_colour": "grey"}, {"start_keys": "x"},
                {"genomes": np.zeros((5, 37))}):
        with pytest.raises(ValueError):
            a.reset(seed=99, options=bad)
    for t, act in enumerate(acts[10:]):
        _same(a.step(act), b.step(act), f"step {t}")


# ------------------------------------------------------------------------------------------
# the same world as N single envs


def _compare_with_sync(n, steps, bias, events=True, **kw):
    """Native and sync side by side: reset, steps of random actions (autoresets), a partial
    reset with a new wall colour, a reset without a seed; everything equal."""
    native, sync = _native(n, **kw), _sync(n, **kw)
    _same(native.reset(seed=3), sync.reset(seed=3), "reset")
    rng = np.random.default_rng(0)
    ends = rewards = 0
    for t in range(steps):
        a = _actions(rng, n, bias)
        out, ref = native.step(a), sync.step(a)
        _same(out, ref, f"step {t}")
        ends += int((ref[2] | ref[3]).sum())
        rewards += int((ref[1] != 0).sum())
        if t == steps // 2:
            mask = rng.random(n) < 0.5
            mask[0] = True
            opts = {"reset_mask": mask, "wall_colour": "white"}
            _same(native.reset(options=dict(opts)), sync.reset(options=dict(opts)), "mask")
    _same(native.reset(), sync.reset(), "reset(seed=None)")
    for t in range(5):
        a = _actions(rng, n, bias)
        _same(native.step(a), sync.step(a), f"after reset {t}")
    if events:
        assert ends >= n and rewards >= 3, (ends, rewards)  # autoresets happened
    native.close()
    sync.close()
    return ends


def test_equals_sync_vector_env_target_task():
    """The paper's task: 70 robots (two units of lanes, the last partly idle), 520 steps:
    crashes, targets and timeouts, each followed by an autoreset."""
    ends = _compare_with_sync(70, 520, 0.35)
    assert ends > 70


@pytest.mark.parametrize("task,extra", [
    ("area", {"run.precision": "float64"}),
    ("tracking", {}),
])
def test_equals_sync_vector_env_other_tasks(task, extra):
    """The area swept (here in float64, raw observations, white walls) and the moving
    cylinder (seen by the sensors), 100-step epochs."""
    cfg = replace(preset("paper"), **{"task.kind": task, "world.epoch_steps": 100, **extra})
    kw = {"observation": "raw", "wall_colour": "white"} if task == "area" else {}
    _compare_with_sync(24, 260, 0.3, config=cfg, **kw)


def test_equals_sync_vector_env_table_sensor_model(data_file):
    """The sampled EvoRobot table as the sensor model (scalar code, not the curve's SIMD)."""
    cfg = replace(preset("paper"), **{"sensors.model": "table", "world.epoch_steps": 100,
                                      "sensors.table_file": str(data_file("khepera-wall.sample"))})
    _compare_with_sync(16, 220, 0.3, config=cfg)


def test_equals_sync_under_gymnasiums_vector_wrappers():
    """RecordEpisodeStatistics and NormalizeObservation over the native env give what they
    give over SyncVectorEnv (episode returns and lengths; normalized observations)."""
    from gymnasium.wrappers.vector import NormalizeObservation, RecordEpisodeStatistics

    n = 16
    envs = [NormalizeObservation(RecordEpisodeStatistics(make(n))) for make in (_native, _sync)]
    outs = [e.reset(seed=11)[0] for e in envs]
    np.testing.assert_array_equal(*outs)
    rng = np.random.default_rng(1)
    episodes = 0
    for _ in range(300):
        a = _actions(rng, n, 0.4)
        (o1, r1, d1, t1, i1), (o2, r2, d2, t2, i2) = (e.step(a) for e in envs)
        np.testing.assert_array_equal(o1, o2)
        np.testing.assert_array_equal(r1, r2)
        assert (d1 == d2).all() and (t1 == t2).all()
        assert ("episode" in i1) == ("episode" in i2)
        if "episode" in i2:
            episodes += int(i2["_episode"].sum())
            np.testing.assert_array_equal(i1["_episode"], i2["_episode"])
            for k in ("r", "l"):
                np.testing.assert_array_equal(i1["episode"][k], i2["episode"][k])
    assert episodes >= n


def test_threads_do_not_change_results():
    """Units of lanes on 2 threads: the same bits as on one."""
    a, b = _native(130, threads=1), _native(130, threads=2)
    _same(a.reset(seed=5), b.reset(seed=5), "reset")
    rng = np.random.default_rng(2)
    for t in range(120):
        act = _actions(rng, 130, 0.3)
        _same(a.step(act), b.step(act), f"step {t}")


def test_a_schedule_colours_each_episode_of_a_life():
    """``schedule``: episode e of a robot's life (from its reset on, autoresets its next
    epochs) has the schedule's e-th wall colour; a schedule of fixed segments refuses an
    episode past its end, naming itself."""
    from anticipate.sim.schedule import ScheduleError

    n, text = 6, "white:1,alternate:2"
    env = _native(n, schedule=text)
    _, info = env.reset(seed=1)
    seen = [[c] for c in info["wall_colour"]]
    rng = np.random.default_rng(3)
    while min(map(len, seen)) < 6:
        _, _, _, _, info = env.step(_actions(rng, n, 0.5))
        for i in np.flatnonzero(info["step"] == 0):  # the first observation of an episode
            seen[i].append(info["wall_colour"][i])
    want = [codes.COLOURS[c] for c in parse_schedule(text).colours(6)]
    assert all(s[:6] == want for s in seen), seen
    short = _native(2, schedule="dark:1")
    short.reset(seed=0)
    with pytest.raises(ScheduleError, match="covers 1 epochs"):
        for _ in range(600):
            short.step(_actions(rng, 2, 0.5))
    obs, info = short.reset(seed=0)  # a new life: the schedule's first colour again
    assert list(info["wall_colour"]) == ["dark", "dark"]


# ------------------------------------------------------------------------------------------
# a controller on the lanes equals the kernel


def test_controller_life_equals_run_lives():
    """AAA learning on the lanes through the env's API (genomes, the kernel's start and noise
    keys, a schedule alternating the walls every epoch, a frozen control among the lives):
    every epoch's outcome, step, fitness and mean error, and the weights at the life's end,
    are run_lives' for the same genomes and keys."""
    arch, n, epochs = "aaa", 70, 3
    ctrl = controllers.get(arch)
    cfg = replace(preset("paper"), **{"controller.arch": arch})
    params = KernelParams.from_config(cfg)
    genomes = np.random.default_rng(4).uniform(-3.0, 3.0, (n, ctrl.n_genes))
    sk = np.arange(n, dtype=np.uint64) + np.uint64(500)
    nk = sk + np.uint64(10**6)
    rates = np.tile(np.array(params.rates), (n, 1))
    rates[::7] = 0.0  # frozen controls
    colours = np.broadcast_to(parse_schedule("alternate:1").colours(epochs), (n, epochs))
    lives = run_lives(ctrl, genomes, colours, sk, nk, params, learning_rates=rates)

    env = _native(n, config=cfg, controller=arch, schedule="alternate:1")
    env.reset(options={"genomes": genomes, "start_keys": sk, "noise_keys": nk,
                       "learning_rates": rates})
    got = {k: np.zeros((n, epochs)) for k in ("outcome", "step", "fitness", "error")}
    weights = np.zeros_like(genomes)
    done_epochs = np.zeros(n, dtype=int)
    ret = np.zeros(n)
    while (done_epochs < epochs).any():
        _, reward, terminated, truncated, info = env.step(None)
        ret += reward
        ended = terminated | truncated
        for i in np.flatnonzero(ended & (done_epochs < epochs)):
            e = done_epochs[i]
            assert info["epoch"][i] == e and ret[i] == info["fitness"][i]
            assert info["wall_colour"][i] == codes.COLOURS[colours[i, e]]
            got["outcome"][i, e] = codes.OUTCOMES.index(info["outcome"][i])
            got["step"][i, e] = info["step"][i]
            got["fitness"][i, e] = info["fitness"][i]
            got["error"][i, e] = info["error"][i]
            if e == epochs - 1:
                weights[i] = env.unwrapped.weights[i]
            done_epochs[i] += 1
        ret[ended] = 0.0
    np.testing.assert_array_equal(got["outcome"], lives.outcome)
    np.testing.assert_array_equal(got["step"], lives.step)
    np.testing.assert_array_equal(got["fitness"], lives.fitness)
    np.testing.assert_array_equal(got["error"], lives.error)
    np.testing.assert_array_equal(weights, lives.final_weights)
    assert (lives.outcome == codes.TARGET).any() and (lives.outcome == codes.CRASH).any()
    assert not np.array_equal(lives.final_weights[1], genomes[1].astype(np.float32))
    np.testing.assert_array_equal(lives.final_weights[0], genomes[0].astype(np.float32))
    with pytest.raises(ValueError, match="controller acts"):
        env.step(np.zeros((n, 2)))


# ------------------------------------------------------------------------------------------
# rendering, the outside client


def test_render_draws_a_robot_or_a_grid(monkeypatch):
    monkeypatch.setenv("MPLBACKEND", "Agg")
    one = _native(4, render_mode="rgb_array", render_envs=2)
    one.reset(seed=0)
    f0 = one.render()
    for _ in range(5):
        one.step(np.ones((4, 2), np.float32))
    f1 = one.render()
    assert f0.shape == (220, 620, 3) and f0.dtype == np.uint8 and not np.array_equal(f0, f1)
    grid = _native(5, render_mode="rgb_array", render_envs=[0, 1, 2, 3, 4])
    grid.reset(seed=0)
    assert grid.render().shape == (2 * 220, 3 * 620, 3)
    one.close()
    grid.close()


@pytest.mark.parametrize("policy", ["linear", "reactive"])
def test_cma_example_runs_at_a_tiny_budget(policy, capsys):
    """examples/cma_vector_env.py: pycma's ask/tell loop on the vector env, 2 generations
    (run in this process, as ``python examples/cma_vector_env.py ...`` runs it: its
    ``main`` with the command line's arguments)."""
    pytest.importorskip("cma")
    spec = importlib.util.spec_from_file_location("cma_vector_env",
                                                  ROOT / "examples" / "cma_vector_env.py")
    example = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(example)
    assert example.main(["--policy", policy, "--generations", "2", "--popsize", "4",
                         "--episodes", "2", "--final-episodes", "4"]) == 0
    out = capsys.readouterr().out
    assert "generation 1:" in out and "final: mean return" in out
