"""Batching independent work into shared kernel calls changes no bit (issue 10).

A life's result depends on its genome, keys and learning rate only, so evolution runs
stepped in lockstep (``experiments.evolve_batch``) and long-life tables lived in shared calls
(``longlife.long_lives_batch``) must write the same bytes as each alone.  The long lives are the
shared AAA ``champion``'s (tests/conftest.py).
"""

from __future__ import annotations

import numpy as np
import pytest

from anticipate import config as config_mod
from anticipate import controllers, files
from anticipate.protocol import experiments, longlife, runs


def _files(d):
    """Every file of a run directory but timing.csv (wall-clock seconds)."""
    return {p.name: p.read_bytes() for p in sorted(d.iterdir())
            if p.is_file() and p.name != "timing.csv"}


def _cfg(arch: str, seed: int, *extra: str) -> config_mod.Config:
    return config_mod.load_config("quick", overrides=[f"controller.arch={arch}", f"run.seed={seed}",
                                                      "evolution.generations=4", *extra])


@pytest.mark.parametrize("arch", controllers.ARCHITECTURES)
def test_runs_evolved_in_lockstep_are_byte_identical_to_each_alone(tmp_path, arch):
    """Three seeds evolved by evolve_batch (one kernel call a generation), one of them resumed
    from generation 2 while the others start at 0, write exactly the files of the same runs
    evolved one by one."""
    cfgs = [_cfg(arch, s) for s in (1, 2, 3)]
    alone = [tmp_path / f"alone{s}" for s in (1, 2, 3)]
    for c, d in zip(cfgs, alone, strict=True):
        experiments.evolve(c, d, progress=False)
    batch = [tmp_path / f"batch{s}" for s in (1, 2, 3)]
    assert experiments.evolve(cfgs[1], batch[1], progress=False, stop_after=2) is None
    res = experiments.evolve_batch(cfgs, batch, resume=[False, True, False], progress=False)
    for r, a, b in zip(res, alone, batch, strict=True):
        assert _files(a) == _files(b)
        assert r.champion.seed == runs.load_champion(a).seed
    steps = files.read_csv(batch[0] / "timing.csv")["robot_steps"]
    assert np.array_equal(steps, files.read_csv(alone[0] / "timing.csv")["robot_steps"])


def test_lockstep_refuses_runs_that_cannot_share_a_kernel_call(tmp_path):
    """Runs of different architectures (or world settings) cannot share a call."""
    with pytest.raises(ValueError, match="differ"):
        experiments.evolve_batch([_cfg("aaa", 1), _cfg("autoteaching", 1)],
                                 [tmp_path / "a", tmp_path / "b"], progress=False)


def test_long_lives_in_shared_calls_equal_each_alone(champion, tmp_path):
    """A learning long life, its frozen control and a scenario of another length, lived in
    shared kernel calls (segments of 30 epochs), store the tables each would alone."""
    champ = runs.load_champion(champion)
    champs = [champ, champ]
    jobs = [longlife.LongLife(champs, 70, "alternate:10", tmp_path / "b" / "learn.npz"),
            longlife.LongLife(champs, 70, "alternate:10", tmp_path / "b" / "frozen.npz",
                           learning=False),
            longlife.LongLife(champs, 40, "white:20,dark:20", tmp_path / "b" / "scen.npz", seed=3)]
    tables = longlife.long_lives_batch(jobs, segment=30, progress=False)
    for j, t in zip(jobs, tables, strict=True):
        alone = longlife.long_lives(j.champions, j.epochs, j.schedule,
                                    tmp_path / "a" / j.out_npz.name,
                                    seed=j.seed, learning=j.learning, progress=False)
        for k in ("outcome", "step", "fitness", "error", "weight_norm", "final_weights", "colour"):
            assert np.array_equal(t[k], alone[k]), (j.out_npz.name, k)
        assert (tmp_path / "a" / j.out_npz.name).read_bytes() == j.out_npz.read_bytes()
    assert not (tables[0]["weight_norm"] == tables[1]["weight_norm"]).all()  # frozen differs


def test_per_life_learning_rates_equal_separate_calls():
    """run_lives with learning_rates [0.1, 0, 0.1, 0] gives each life what a call with that
    rate for every life gives (the frozen control can share a call with the learning life),
    and the work meter counts every robot-step."""
    from anticipate import controllers, kernel
    from anticipate.sim import rng

    ctrl = controllers.get("aaa")
    g = np.random.default_rng(3).uniform(-2, 2, (4, ctrl.n_genes))
    colours = np.zeros((1, 3), np.int8)
    sk, nk = rng.life_keys(1, 4), rng.life_keys(2, 4)
    before = kernel.robot_steps_total()
    mixed = kernel.run_lives(ctrl, g, colours, sk, nk, kernel.KernelParams(epoch_steps=200),
                               learning_rates=np.array([0.1, 0.0, 0.1, 0.0]))
    assert kernel.robot_steps_total() - before == mixed.robot_steps
    for lr, rows in ((0.1, [0, 2]), (0.0, [1, 3])):
        alone = kernel.run_lives(ctrl, g, colours, sk, nk,
                                   kernel.KernelParams(epoch_steps=200, learning_rate=lr))
        for k in ("outcome", "step", "error", "weight_norm", "final_weights"):
            assert np.array_equal(getattr(mixed, k)[rows], getattr(alone, k)[rows]), (lr, k)
    assert np.array_equal(mixed.final_weights[1], np.float32(g[1]).astype(np.float64))
