"""The paper's further work (issue 12): AAA's two learning rates, the AAA variants
``aaa_errin`` (prediction errors as inputs, paper §6 / Fig. 3 arrow 6) and ``aaa_hidden``
(the model predicts the agent's hidden layer, §5), and the recurrent baseline (§4.3).

Learning rules against central finite differences in float64 (relative error < 1e-4 on
every weight), forward passes against plain-numpy references, and the kernel's
determinism and per-epoch resets."""

from __future__ import annotations

import numpy as np
import pytest

from anticipate import config as config_mod
from anticipate import controllers, files, kernel
from anticipate.controllers import aaa, aaa_errin, aaa_hidden, recurrent
from anticipate.sim.codes import DARK, WHITE
from anticipate.sim.lanes import (
    LANES,
    R_ERR,
    R_FIRST,
    R_IN0,
    R_LR,
    R_LR2,
    R_OUT0,
    R_OUT1,
    W0,
    new_buffer,
)
from anticipate.sim.rng import life_keys

NEW = ("aaa_errin", "aaa_hidden", "recurrent")
MODEL_BLOCKS = ("W3", "W5")  # the model's weights, at rate R_LR2; W1, W2 (agent) at R_LR


def _set_inputs(S, k, s):
    for i in range(4):
        S[(R_IN0 + i) * LANES + k] = s[i]


def _genes(ctrl, S, k):
    return S[(W0 + np.arange(ctrl.n_genes)) * LANES + k].copy()


def _rates(ctrl, lr_agent, lr_model):
    """Per gene, the rate it learns at: the model's on W3, W5, the agent's elsewhere."""
    eta = np.full(ctrl.n_genes, lr_agent)
    for b in ctrl.blocks:
        if b.name in MODEL_BLOCKS:
            eta[b.start:b.stop] = lr_model
    return eta


def _fd_gradient(loss, genome, h=1e-5):
    grad = np.empty(genome.size)
    for g in range(genome.size):
        up, down = genome.copy(), genome.copy()
        up[g] += h
        down[g] -= h
        grad[g] = (loss(up) - loss(down)) / (2 * h)
    return grad


def _assert_descends(moved, expected):
    """``moved`` equals ``expected`` within 1e-4 relative on every weight (plus 1e-11 absolute:
    the finite differences' own rounding, for the few weights of a saturated unit)."""
    assert np.max(np.abs(expected)) > 1e-8
    np.testing.assert_array_less(np.abs(moved - expected), 1e-4 * np.abs(expected) + 1e-11)


def _prime(ctrl, genomes, lr_agent, lr_model):
    S = new_buffer(ctrl, genomes)
    for k in range(len(genomes)):
        S[R_LR * LANES + k] = lr_agent
        S[R_LR2 * LANES + k] = lr_model
    return S


# ------------------------------------------------------------------------------------------
# learning rules against finite differences


@pytest.mark.parametrize("seed", [0, 1])
def test_aaa_with_two_rates_moves_agent_and_model_by_their_own_rate(seed):
    """AAA with agent rate 0.05 and model rate 0.3: W3, W5 move by -0.3 dE/dw, W1, W2 by
    -0.05 dE/dw, for all 101 weights (E = 1/2 ||s - s^(x)||^2)."""
    rng = np.random.default_rng(seed)
    ctrl = controllers.get("aaa")
    genomes = rng.uniform(-3, 3, (3, ctrl.n_genes))
    xs, ss = rng.uniform(0, 1, (3, 4)), rng.uniform(0, 1, (3, 4))
    S = _prime(ctrl, genomes, 0.05, 0.3)
    for k in range(3):
        _set_inputs(S, k, xs[k])
    aaa.forward(S, LANES)
    for k in range(3):
        _set_inputs(S, k, ss[k])
    aaa.learn(S, LANES)
    eta = _rates(ctrl, 0.05, 0.3)
    for k in range(3):
        def loss(g, k=k):
            return 0.5 * float(np.sum((ss[k] - aaa.predict_reference(g, xs[k])[1]) ** 2))
        _assert_descends(_genes(ctrl, S, k) - genomes[k], -eta * _fd_gradient(loss, genomes[k]))


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_aaa_errin_update_is_minus_lr_times_the_gradient(seed):
    """After acting on [x, e] (e: the error inputs, constants), learning from the new inputs
    s moves every one of the 121 weights by -eta dE/dw, E = 1/2 ||s - s^(x, e)||^2 (agent
    rate 0.1, model rate 0.2), and the next error inputs are s - s^."""
    rng = np.random.default_rng(seed)
    ctrl = controllers.get("aaa_errin")
    genomes = rng.uniform(-3, 3, (3, ctrl.n_genes))
    xs, ss = rng.uniform(0, 1, (3, 4)), rng.uniform(0, 1, (3, 4))
    es = rng.uniform(-1, 1, (3, 4))
    S = _prime(ctrl, genomes, 0.1, 0.2)
    for k in range(3):
        _set_inputs(S, k, xs[k])
        for i in range(4):
            S[(aaa_errin.SB + aaa_errin.EIN + i) * LANES + k] = es[k, i]
    aaa_errin.forward(S, LANES)
    for k in range(3):
        a, _ = aaa_errin.predict_reference(genomes[k], xs[k], es[k])
        assert [S[R_OUT0 * LANES + k], S[R_OUT1 * LANES + k]] == pytest.approx(a, abs=1e-12)
        _set_inputs(S, k, ss[k])
    aaa_errin.learn(S, LANES)
    eta = _rates(ctrl, 0.1, 0.2)
    for k in range(3):
        def loss(g, k=k):
            return 0.5 * float(np.sum((ss[k] - aaa_errin.predict_reference(g, xs[k], es[k])[1])
                                      ** 2))
        _assert_descends(_genes(ctrl, S, k) - genomes[k], -eta * _fd_gradient(loss, genomes[k]))
        _, p = aaa_errin.predict_reference(genomes[k], xs[k], es[k])
        ein = S[(aaa_errin.SB + aaa_errin.EIN + np.arange(4)) * LANES + k]
        assert ein == pytest.approx(ss[k] - p, abs=1e-12)
        assert S[R_ERR * LANES + k] == pytest.approx(0.5 * np.sum((ss[k] - p) ** 2), abs=1e-12)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_aaa_hidden_update_is_minus_lr_times_the_gradient(seed):
    """After acting on x, learning from the new inputs s moves every one of the 107 weights
    by -eta dE/dw, E = 1/2 ||h(s) - h^(x)||^2, the target h(s) = sig(W1 [s, 1]) of the
    weights before the update held constant (agent rate 0.1, model rate 0.2)."""
    rng = np.random.default_rng(seed)
    ctrl = controllers.get("aaa_hidden")
    genomes = rng.uniform(-3, 3, (3, ctrl.n_genes))
    xs, ss = rng.uniform(0, 1, (3, 4)), rng.uniform(0, 1, (3, 4))
    S = _prime(ctrl, genomes, 0.1, 0.2)
    for k in range(3):
        _set_inputs(S, k, xs[k])
    aaa_hidden.forward(S, LANES)
    for k in range(3):
        _set_inputs(S, k, ss[k])
    aaa_hidden.learn(S, LANES)
    eta = _rates(ctrl, 0.1, 0.2)
    for k in range(3):
        target = aaa_hidden.predict_reference(genomes[k], ss[k])[0]

        def loss(g, k=k, target=target):
            return 0.5 * float(np.sum((target - aaa_hidden.predict_reference(g, xs[k])[2]) ** 2))
        _assert_descends(_genes(ctrl, S, k) - genomes[k], -eta * _fd_gradient(loss, genomes[k]))
        p = aaa_hidden.predict_reference(genomes[k], xs[k])[2]
        assert S[R_ERR * LANES + k] == pytest.approx(0.5 * np.sum((target - p) ** 2), abs=1e-12)


@pytest.mark.parametrize("arch", ["aaa", "aaa_errin", "aaa_hidden"])
def test_an_agent_rate_of_zero_is_only_the_model_learning(arch):
    """Agent rate 0, model rate 0.5: W1 and W2 keep their values, W3 and W5 move."""
    ctrl = controllers.get(arch)
    mod = {"aaa": aaa, "aaa_errin": aaa_errin, "aaa_hidden": aaa_hidden}[arch]
    g = np.random.default_rng(8).uniform(-2, 2, ctrl.n_genes)
    S = _prime(ctrl, [g], 0.0, 0.5)
    _set_inputs(S, 0, [0.3, 0.1, 0.7, 0.0])
    S[R_FIRST * LANES] = 1.0
    mod.step(S, LANES)
    _set_inputs(S, 0, [0.6, 0.2, 0.1, 0.5])
    S[R_FIRST * LANES] = 0.0
    mod.step(S, LANES)
    m0, m1 = ctrl.matrices(g), ctrl.matrices(_genes(ctrl, S, 0))
    for name in ("W1", "W2"):
        assert np.array_equal(m0[name], m1[name])
    for name in MODEL_BLOCKS:
        assert not np.array_equal(m0[name], m1[name])


@pytest.mark.parametrize("arch", ["aaa_errin", "aaa_hidden"])
def test_variants_do_not_learn_on_an_epoch_first_step(arch):
    """On an epoch's first step the stale prediction is ignored: no weight moves, the error
    is 0, and aaa_errin's error inputs are 0."""
    ctrl = controllers.get(arch)
    mod = {"aaa_errin": aaa_errin, "aaa_hidden": aaa_hidden}[arch]
    g = np.random.default_rng(5).uniform(-2, 2, ctrl.n_genes)
    S = _prime(ctrl, [g], 0.5, 0.5)
    _set_inputs(S, 0, [0.2, 0.9, 0.1, 0.4])
    S[R_FIRST * LANES] = 1.0
    mod.step(S, LANES)  # a first step: it predicts ...
    _set_inputs(S, 0, [0.7, 0.3, 0.0, 0.1])
    S[R_FIRST * LANES] = 0.0
    mod.step(S, LANES)  # ... and the next step learns from the prediction ...
    learned = _genes(ctrl, S, 0)
    assert not np.array_equal(learned, g) and S[R_ERR * LANES] > 0
    _set_inputs(S, 0, [0.5, 0.1, 0.8, 0.3])
    S[R_FIRST * LANES] = 1.0
    mod.step(S, LANES)  # ... then an epoch's first step, which does not
    assert np.array_equal(_genes(ctrl, S, 0), learned)
    assert S[R_ERR * LANES] == 0.0
    if arch == "aaa_errin":
        ein = S[(aaa_errin.SB + aaa_errin.EIN + np.arange(4)) * LANES]
        assert np.all(ein == 0.0)
        a, _ = aaa_errin.predict_reference(learned, np.array([0.5, 0.1, 0.8, 0.3]), np.zeros(4))
        assert [S[R_OUT0 * LANES], S[R_OUT1 * LANES]] == pytest.approx(a, abs=1e-12)


# ------------------------------------------------------------------------------------------
# forward passes against plain numpy


def test_variant_steps_act_as_the_numpy_reference_with_the_updated_weights():
    """aaa_errin and aaa_hidden learn, then act with the new weights: the motors equal the
    plain-numpy forward pass of the weights after the step (aaa_errin on [s, s - s^])."""
    rng = np.random.default_rng(11)
    xs = rng.uniform(0, 1, (4, 4))
    for arch, mod in (("aaa_errin", aaa_errin), ("aaa_hidden", aaa_hidden)):
        ctrl = controllers.get(arch)
        g = rng.uniform(-2, 2, ctrl.n_genes)
        S = _prime(ctrl, [g], 0.2, 0.1)
        e = np.zeros(4)
        pred = None
        for t, x in enumerate(xs):
            _set_inputs(S, 0, x)
            S[R_FIRST * LANES] = 1.0 if t == 0 else 0.0
            mod.step(S, LANES)
            w = _genes(ctrl, S, 0)
            if arch == "aaa_errin":
                e = np.zeros(4) if t == 0 else x - pred
                a, pred = aaa_errin.predict_reference(w, x, e)
            else:
                _, a, _ = aaa_hidden.predict_reference(w, x)
            assert [S[R_OUT0 * LANES], S[R_OUT1 * LANES]] == pytest.approx(a, abs=1e-12)


def test_recurrent_is_the_elman_forward_pass_reset_every_epoch():
    """The recurrent control computes h_t = sig(W1 [s_t, h_{t-1}, 1]), a_t = sig(W2 [h_t, 1])
    with h_{t-1} = 0 on an epoch's first step, and never learns (rate 1 in both rows)."""
    rng = np.random.default_rng(4)
    ctrl = controllers.get("recurrent")
    g = rng.uniform(-3, 3, (2, ctrl.n_genes))
    xs = rng.uniform(0, 1, (9, 4))
    first = np.array([1, 0, 0, 0, 1, 0, 0, 1, 0], bool)
    S = _prime(ctrl, g, 1.0, 1.0)
    got = np.empty((2, len(xs), 2))
    for t, x in enumerate(xs):
        for k in range(2):
            _set_inputs(S, k, x if k == 0 else x[::-1])
            S[R_FIRST * LANES + k] = float(first[t])
        recurrent.step(S, LANES)
        for k in range(2):
            got[k, t] = S[R_OUT0 * LANES + k], S[R_OUT1 * LANES + k]
    for k in range(2):
        assert np.array_equal(_genes(ctrl, S, k), g[k])
        ref = recurrent.act_reference(g[k], xs if k == 0 else xs[:, ::-1], first)
        np.testing.assert_allclose(got[k], ref, rtol=0, atol=1e-12)
    # the reset matters: without it epoch 2 would differ
    ref_no_reset = recurrent.act_reference(g[0], xs, np.r_[True, np.zeros(8, bool)])
    assert not np.allclose(ref_no_reset[4:], got[0, 4:])


def test_new_layouts_tile_their_genomes_and_document_every_gene():
    """121, 107 and 62 genes, blocks one after the other; the layout table names them."""
    sizes = {"aaa_errin": 121, "aaa_hidden": 107, "recurrent": 62}
    for arch, n in sizes.items():
        ctrl = controllers.get(arch)
        assert ctrl.n_genes == n
        assert [b.stop for b in ctrl.blocks] == [b.start for b in ctrl.blocks[1:]] + [n]
    assert "genes   0- 44  W1  5x9" in controllers.get("aaa_errin").layout_table()
    assert "genes  77-106  W5  5x6" in controllers.get("aaa_hidden").layout_table()
    assert "genes   0- 49  W1  5x10" in controllers.get("recurrent").layout_table()


# ------------------------------------------------------------------------------------------
# the two rates in the config


def test_two_rates_follow_aaa_learning_rate_by_default_and_stay_out_of_the_hash():
    """At their default (-1) both rates are controller.aaa_learning_rate (for the variants
    too), and the config hash is the one without them; set, each is its own rate."""
    cfg = config_mod.load_config("paper")
    assert cfg.controller.learning_rates == (0.1, 0.1)
    moved = config_mod.with_overrides(cfg, {"controller.aaa_learning_rate": 0.3})
    assert moved.controller.learning_rates == (0.3, 0.3)
    split = config_mod.with_overrides(cfg, {"controller.aaa_agent_learning_rate": 0.0,
                                            "controller.aaa_model_learning_rate": 0.2,
                                            "controller.arch": "aaa_hidden"})
    assert split.controller.learning_rates == (0.0, 0.2)
    assert "aaa_agent_learning_rate" not in config_mod.to_toml(cfg, comments=False)
    assert config_mod.config_hash(split) != config_mod.config_hash(
        config_mod.with_overrides(cfg, {"controller.arch": "aaa_hidden"}))
    at = config_mod.with_overrides(cfg, {"controller.arch": "autoteaching",
                                         "controller.aaa_model_learning_rate": 0.5})
    assert at.controller.learning_rates == (0.2, 0.2)  # a one-rate rule ignores them
    for arch in ("reactive", "recurrent"):
        assert config_mod.with_overrides(cfg, {"controller.arch": arch}) \
            .controller.learning_rates == (0.0, 0.0)


def test_a_bad_second_rate_is_refused_with_its_key():
    with pytest.raises(config_mod.ConfigError, match="controller.aaa_model_learning_rate"):
        config_mod.load_config("paper", overrides=["controller.aaa_model_learning_rate=-0.5"])
    with pytest.raises(config_mod.ConfigError, match="controller.aaa_agent_learning_rate"):
        config_mod.load_config("paper", overrides=["controller.aaa_agent_learning_rate=-2"])


def test_kernel_params_carry_the_model_rate():
    """KernelParams.from_config: (agent, model) rates from the config; learning off freezes
    both."""
    from anticipate.kernel import KernelParams

    kernel_params = KernelParams.from_config

    cfg = config_mod.load_config("quick", overrides=["controller.aaa_model_learning_rate=0.4"])
    assert kernel_params(cfg).rates == (0.1, 0.4)
    assert kernel_params(cfg, learning=False).rates == (0.0, 0.0)
    assert kernel_params(config_mod.load_config("quick")).model_learning_rate is None


# ------------------------------------------------------------------------------------------
# in the kernel


def _lives(arch, n, seed, epochs=3, **kw):
    ctrl = controllers.get(arch)
    g = np.random.default_rng(seed).uniform(-3, 3, (n, ctrl.n_genes))
    colours = np.array([DARK, WHITE, DARK, WHITE][:epochs], np.int8)
    return ctrl, g, colours, life_keys((seed, 1), n), life_keys((seed, 2), n)


@pytest.mark.parametrize("arch", NEW)
def test_new_archs_are_deterministic_for_any_batch_size_and_threads(arch):
    """A life's outcomes, errors and final weights are bit-identical alone, in a batch of 300
    on 2 threads, on 1 thread with another chunking, and in the narrow kernel."""
    ctrl, g, colours, sk, nk = _lives(arch, 300, seed=2)
    p = kernel.KernelParams(epoch_steps=200, learning_rate=0.1, model_learning_rate=0.05)
    big = kernel.run_lives(ctrl, g, colours, sk, nk, p, threads=2)
    other = kernel.run_lives(ctrl, g, colours, sk, nk, p, threads=1, unit=37)
    lanes = kernel.run_lives(ctrl, g[:20], colours, sk[:20], nk[:20], p, unit=7, full=False)
    for k in ("outcome", "step", "error", "weight_norm", "final_weights"):
        assert np.array_equal(getattr(big, k), getattr(other, k)), k
        assert np.array_equal(getattr(big, k)[:20], getattr(lanes, k)), k
    for i in (0, 151, 299):
        alone = kernel.run_lives(ctrl, g[i:i + 1], colours, sk[i:i + 1], nk[i:i + 1], p)
        assert np.array_equal(alone.final_weights[0], big.final_weights[i])
        assert np.array_equal(alone.step[0], big.step[i])
    moved = not np.array_equal(big.final_weights, g.astype(np.float32).astype(np.float64))
    assert moved == ctrl.learns


def test_recurrent_epochs_do_not_depend_on_the_epoch_before():
    """The hidden state is reset at each epoch's start and nothing learns: epochs 2-3 of a
    4-epoch life equal the same epochs lived as a life of their own (epoch0 = 2)."""
    ctrl, g, colours, sk, nk = _lives("recurrent", 40, seed=5, epochs=4)
    p = kernel.KernelParams(epoch_steps=200)
    whole = kernel.run_lives(ctrl, g, colours, sk, nk, p)
    tail = kernel.run_lives(ctrl, g, colours[2:], sk, nk, p, epoch0=2)
    assert np.array_equal(whole.outcome[:, 2:], tail.outcome)
    assert np.array_equal(whole.step[:, 2:], tail.step)
    assert (whole.outcome == kernel.TIMEOUT).mean() < 1  # the robots do something


def test_aaa_rates_in_the_kernel_equal_rates_and_freeze_together():
    """AAA in the kernel: an explicit model rate equal to the agent's gives today's bits; an
    agent rate of 0 keeps W1, W2 at the genome; a per-life rate 0 ([life]) freezes every
    weight (the frozen control) while the pairs [life, 2] give each life its two rates."""
    ctrl, g, colours, sk, nk = _lives("aaa", 8, seed=7)
    p = kernel.KernelParams(epoch_steps=200, learning_rate=0.1)
    base = kernel.run_lives(ctrl, g, colours, sk, nk, p)
    same = kernel.run_lives(ctrl, g, colours, sk, nk,
                              kernel.KernelParams(epoch_steps=200, learning_rate=0.1,
                                                    model_learning_rate=0.1))
    assert np.array_equal(base.final_weights, same.final_weights)
    g32 = g.astype(np.float32).astype(np.float64)
    pairs = np.array([[0.0, 0.2], [0.1, 0.1], [0.0, 0.0], [0.1, 0.1]] * 2)
    mixed = kernel.run_lives(ctrl, g, colours, sk, nk, p, learning_rates=pairs)
    agent = slice(0, ctrl.block("W2").stop)
    assert np.array_equal(mixed.final_weights[0, agent], g32[0, agent])
    assert not np.array_equal(mixed.final_weights[0], g32[0])
    assert np.array_equal(mixed.final_weights[2], g32[2])
    assert np.array_equal(mixed.final_weights[[1, 3]], base.final_weights[[1, 3]])
    frozen = kernel.run_lives(ctrl, g, colours, sk, nk,
                                kernel.KernelParams(epoch_steps=200, learning_rate=0.1,
                                                      model_learning_rate=0.3),
                                learning_rates=np.zeros(8))
    assert np.array_equal(frozen.final_weights, g32)


@pytest.mark.parametrize("arch", NEW)
def test_gymnasium_agent_retraces_the_kernel_with_two_rates(arch):
    """Noise off, the kernel's starts, agent rate 0.1 and model rate 0.03: a genome of each new
    architecture driven through the Gymnasium arena by ControllerAgent retraces the kernel's
    life of 3 epochs exactly (pose at every step, outcome), the weights carrying over."""
    pytest.importorskip("gymnasium")
    from anticipate.envs import ControllerAgent, KheperaArenaEnv
    from anticipate.sim import codes

    ctrl = controllers.get(arch)
    n, epochs = 16, 3
    genomes = np.random.default_rng(9).uniform(-3, 3, (n, ctrl.n_genes))
    keys = np.arange(n, dtype=np.uint64) + np.uint64(500)
    p = kernel.KernelParams(noise_sigma=0.0, learning_rate=0.1, model_learning_rate=0.03)
    trace = [(i, e) for i in range(n) for e in range(epochs)]
    lives = kernel.run_lives(ctrl, genomes, np.full((n, epochs), DARK, np.int8), keys,
                               keys + np.uint64(9), p, trace=trace)
    traces = lives.traces.reshape(n, epochs, p.epoch_steps, -1)
    i = max(range(n), key=lambda j: int(lives.step[j].sum()))
    env = KheperaArenaEnv(noise_sigma=0.0, wall_colour="dark")
    agent = ControllerAgent(ctrl, genomes[i], learning_rate=0.1, model_learning_rate=0.03)
    x, y = kernel.TRACE_FIELDS.index("x"), kernel.TRACE_FIELDS.index("y")
    for e in range(epochs):
        start = kernel.start_state(ctrl, p, int(keys[i]), e, DARK)
        obs, info = env.reset(seed=e, options={"start": start})
        poses = []
        for _ in range(p.epoch_steps):
            obs, _, terminated, truncated, info = env.step(agent.policy(obs, info))
            poses.append(info["pose"][:2])
            if terminated or truncated:
                break
        poses = np.array(poses)
        assert len(poses) == lives.step[i, e]
        assert info["outcome"] == codes.OUTCOMES[lives.outcome[i, e]]
        assert np.array_equal(poses, traces[i, e, :len(poses)][:, [x, y]])
    if ctrl.learns:
        assert np.array_equal(agent.weights, lives.final_weights[i])


@pytest.mark.parametrize("arch", NEW)
def test_evolve_longrun_and_trajectories_run_for_the_new_archs(arch, tmp_path):
    """`anticipate evolve --arch A --preset quick`, then `longrun` and `trajectories` of its
    champion (a tiny budget): each exits 0 and writes its files; the long life's summary
    counts the crashes of its table."""
    import json

    from anticipate.cli import main
    from anticipate.protocol import runs

    run = tmp_path / "run"
    assert main(["evolve", "--arch", arch, "--seed", "3", "--preset", "quick", "--out", str(run),
                 "--set", "evolution.generations=2", "--set", "world.epoch_steps=60",
                 "--set", "controller.aaa_agent_learning_rate=0.05"]) == 0
    champ = runs.load_champion(run)
    assert champ.arch == arch and champ.genome.shape == (controllers.get(arch).n_genes,)
    assert main(["longrun", str(run / "champion.npz"), "--epochs", "40", "--schedule",
                 "alternate:10", "--out", str(tmp_path / "l"), "--quiet"]) == 0
    t = files.read_csv(tmp_path / "l" / "life.csv")
    s = json.loads((tmp_path / "l" / "summary.json").read_text())
    assert len(t["epoch"]) == 40 and s["crashes"] == int(np.sum(t["outcome"] == "crash"))
    assert main(["trajectories", str(run / "champion.npz"), "--starts", "2", "--adapt",
                 "white:5", "--out", str(tmp_path / "t")]) == 0
    assert (tmp_path / "t" / "trajectories.png").stat().st_size > 0


def test_a_study_grid_over_the_model_rate_varies_only_the_archs_that_read_it(tmp_path):
    """A study file over controller.aaa_model_learning_rate with archs aaa_hidden, recurrent
    and autoteaching: aaa_hidden's job configs differ from cell to cell (and learn at the
    cell's model rate), those of the two that do not read the key are one config a seed."""
    from anticipate.studies import spec

    f = tmp_path / "s.toml"
    f.write_text('name = "rates"\nbase = "quick"\narchs = ["aaa_hidden", "recurrent", '
                 '"autoteaching"]\nruns = 1\nlong_epochs = 20\nswitch = 10\n'
                 '[grid]\n"controller.aaa_model_learning_rate" = [-1.0, 0.0, 0.3]\n')
    study = spec.load_study(f)
    assert len(study.cells) == 3
    for arch, distinct in (("aaa_hidden", 3), ("recurrent", 1), ("autoteaching", 1)):
        cfgs = [study.job_config(c, arch, 1) for c in study.cells]
        assert len({config_mod.config_hash(c) for c in cfgs}) == distinct, arch
    rates = [study.job_config(c, "aaa_hidden", 1).controller.learning_rates
             for c in study.cells]
    assert rates == [(0.1, 0.1), (0.1, 0.0), (0.1, 0.3)]
