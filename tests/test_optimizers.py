"""Other optimizers through the ask/tell seam (issue 14): CMA-ES (pycma) and OpenAI-ES.

Reference behaviour (CMA-ES on the sphere and Rosenbrock in 10-D within the evaluations
pycma's documentation gives; OpenAI-ES's gradient estimate on a linear function, Adam's first
step by hand), plain-data state (CMA-ES rebuilt by replaying the stored fitness equals the
original; OpenAI-ES's arrays round-trip), and the protocol: byte-identical run directories for
the same seed, stop-and-resume, lockstep batches, numpy's global RNG untouched, the same
budget as the ES, the final re-evaluation of the mean plus the last population."""

from __future__ import annotations

import dataclasses
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from anticipate import config as config_mod
from anticipate import controllers, files
from anticipate.cli import main
from anticipate.config import ConfigError, EvolutionConfig
from anticipate.evolution import (
    CMAES,
    ESState,
    OpenAIES,
    OpenAIESState,
    make_optimizer,
    optimizer_from_arrays,
)
from anticipate.evolution.openai_es import centred_ranks, gradient
from anticipate.protocol import experiments, runs
from anticipate.studies import runner, spec

pytest.importorskip("cma")

ALGORITHMS = ["es", "cmaes", "openai_es"]
NEW = ["cmaes", "openai_es"]


def _files(d):
    """Every file of a run directory but timing.csv (wall-clock seconds)."""
    return {p.name: p.read_bytes() for p in sorted(d.iterdir())
            if p.is_file() and p.name != "timing.csv"}


def _cfg(algorithm: str, seed: int = 3, *extra: str, arch: str = "aaa") -> config_mod.Config:
    return config_mod.load_config("quick", overrides=[
        f"controller.arch={arch}", f"run.seed={seed}", "evolution.generations=6",
        f"evolution.algorithm={algorithm}", *extra])


# ------------------------------------------------------------------------------- settings

def test_default_is_the_es_and_the_hash_is_unchanged():
    """evolution.algorithm defaults to 'es' and every new key is 'since 0.2': at their
    defaults they stay out of the hashed TOML (stored runs keep their identity)."""
    cfg = config_mod.Config()
    assert cfg.evolution.algorithm == "es"
    canonical = config_mod.to_toml(cfg, comments=False)
    assert "algorithm" not in canonical and "cmaes" not in canonical
    assert "openai_es" not in canonical
    other = config_mod.replace(cfg, **{"evolution.algorithm": "cmaes"})
    assert 'algorithm = "cmaes"' in config_mod.to_toml(other, comments=False)
    assert config_mod.config_hash(other) != config_mod.config_hash(cfg)


def test_every_algorithm_gets_the_es_budget_in_the_paper_preset():
    """120 lives per generation (mu + lam with parent re-evaluation) for each algorithm, the
    same 200 generations; an explicit popsize wins; the ES without re-evaluation asks lam."""
    paper = config_mod.preset("paper")
    for a in ALGORITHMS:
        ev = config_mod.replace(paper, **{"evolution.algorithm": a}).evolution
        assert (ev.popsize(), ev.generations) == (120, 200)
    assert EvolutionConfig(algorithm="cmaes", cmaes_popsize=10).popsize() == 10
    assert EvolutionConfig(reevaluate_parents=False).lives_per_generation() == 100
    assert EvolutionConfig(selection="comma", algorithm="openai_es").popsize() == 100


@pytest.mark.parametrize("override, key", [
    ("evolution.openai_es_popsize=7", "evolution.openai_es_popsize"),
    ("evolution.cmaes_sigma0=0", "evolution.cmaes_sigma0"),
    ("evolution.algorithm=cma", "evolution.algorithm"),
])
def test_bad_optimizer_settings_are_one_line_errors(override, key):
    algo = "openai_es" if "openai" in override else "cmaes"
    with pytest.raises(ConfigError) as e:
        config_mod.load_config("paper", overrides=[f"evolution.algorithm={algo}", override])
    assert key in str(e.value) and "allowed" in str(e.value) and "\n" not in str(e.value)


def test_cmaes_popsize_one_is_refused():
    with pytest.raises(ConfigError, match="cmaes_popsize.*>= 2"):
        EvolutionConfig(algorithm="cmaes", cmaes_popsize=1)


# -------------------------------------------------------------------- CMA-ES: reference

def _cma_minimise(f, n: int, sigma0: float, init_range: float, popsize: int, target: float,
                  budget: int, seed: int) -> int:
    """Evaluations our CMA-ES wrapper needs to bring the best f below ``target``."""
    cfg = EvolutionConfig(algorithm="cmaes", cmaes_popsize=popsize, cmaes_sigma0=sigma0)
    opt = CMAES(cfg, n, 10.0, init_range, seed)
    evals = 0
    while evals < budget:
        X = opt.ask()
        fx = np.array([f(x) for x in X])
        opt.tell(X, -fx)
        evals += len(X)
        if fx.min() <= target:
            return evals
    return evals + 1


def _sphere(x):
    return float(np.sum(x * x))


def _rosen(x):
    return float(np.sum(100.0 * (x[:-1] ** 2 - x[1:]) ** 2 + (1.0 - x[:-1]) ** 2))


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_cmaes_sphere_10d_within_the_documented_evaluations(seed):
    """Sphere, 10-D, pycma's default popsize 10 (4 + 3 ln 10), sigma0 0.5 from around 1:
    f <= 1e-10 in well under 2500 evaluations (Hansen's tutorial shows about 1500)."""
    evals = _cma_minimise(_sphere, 10, 0.5, 1.0, 10, 1e-10, 2500, seed)
    assert evals <= 2500
    assert evals >= 600  # CMA-ES, not luck: it cannot be much faster than ~1000 here


@pytest.mark.parametrize("seed", [1, 2])
def test_cmaes_rosenbrock_10d_within_the_documented_evaluations(seed):
    """Rosenbrock, 10-D, from around 0.1 with sigma0 0.3: pycma's ``fmin2`` docstring asserts
    fewer than 8000 evaluations (f < 1e-12 there; 1e-10 here)."""
    assert _cma_minimise(_rosen, 10, 0.3, 0.1, 10, 1e-10, 8000, seed) <= 8000


def test_cmaes_replay_rebuilds_pycma_state_exactly():
    """The checkpoint holds only the fitness told; replaying it (asks from the same
    Generators) rebuilds pycma's mean, step size, covariance, paths and counters bit for bit,
    and the next ask is the same; a tampered mean is refused."""
    cfg = EvolutionConfig(algorithm="cmaes", cmaes_popsize=12, cmaes_sigma0=1.0)
    opt = CMAES(cfg, 7, 10.0, 1.0, seed=11)
    rng = np.random.default_rng(0)
    for _ in range(25):
        X = opt.ask()
        opt.tell(X, -np.sum((X - 2.0) ** 2, axis=1) + rng.normal(size=len(X)))
    state = opt.state
    arrays = state.as_arrays()
    assert set(arrays) == {"algorithm", "fitness", "mean", "sigma", "generation", "seed"}
    assert all(a.dtype != object for a in arrays.values())
    again = CMAES.from_state(cfg, type(state).from_arrays(arrays), 7, 10.0, 1.0)
    fa, fb = opt.fingerprint(), again.fingerprint()
    assert fa.keys() == fb.keys() and all(np.array_equal(fa[k], fb[k]) for k in fa)
    assert again.state == state and again.generation == 25
    assert np.array_equal(again.ask(), opt.ask())
    assert np.array_equal(again.final_population(), opt.final_population())
    bad = dataclasses.replace(state, mean=state.mean + 1e-12)
    with pytest.raises(ValueError, match="does not give the stored CMA-ES mean"):
        CMAES.from_state(cfg, bad, 7, 10.0, 1.0)


def test_cmaes_asks_inside_the_bounds_and_refuses_other_genomes():
    cfg = EvolutionConfig(algorithm="cmaes", cmaes_popsize=20, cmaes_sigma0=30.0)
    opt = CMAES(cfg, 5, 10.0, 1.0, seed=1)
    X = opt.ask()
    assert X.shape == (20, 5) and np.all(np.abs(X) <= 10.0)
    assert np.array_equal(opt.ask(), X)  # idempotent until tell
    with pytest.raises(ValueError, match="genomes of this generation's ask"):
        opt.tell(X + 1.0, np.zeros(20))
    with pytest.raises(ValueError, match="fitness contains NaN"):
        opt.tell(X, np.full(20, np.nan))


# ------------------------------------------------------------------ OpenAI-ES: reference

def test_centred_ranks_by_hand():
    assert np.array_equal(centred_ranks(np.array([3.0, 1.0, 2.0])), [0.5, -0.5, 0.0])
    # ties: the earlier sample ranks lower (stable), as evorobotpy2's ascending sort
    assert np.array_equal(centred_ranks(np.array([5.0, 5.0, 0.0, 9.0])),
                          np.array([1, 2, 0, 3]) / 3 - 0.5)


@pytest.mark.parametrize("antithetic", [True, False])
def test_openai_es_gradient_of_a_linear_function(antithetic):
    """On f(x) = a.x with raw fitness, E[g] = sigma a (the references' estimate is sigma
    times the smoothed gradient): direction within a few degrees, scale within 5 %."""
    n, G, sigma = 40_000, 8, 0.02
    a = np.linspace(-2.0, 3.0, G)
    cfg = EvolutionConfig(algorithm="openai_es", openai_es_popsize=n, openai_es_sigma=sigma,
                          openai_es_centred_ranks=False, openai_es_antithetic=antithetic)
    opt = OpenAIES(cfg, G, 1e6, 1.0, seed=5)
    eps = opt.noise()
    X = opt.ask()
    assert np.allclose(X, opt.state.centre + sigma * eps)
    if antithetic:
        assert np.array_equal(eps[1::2], -eps[0::2])
    g = gradient(eps, X @ a)
    cos = g @ a / (np.linalg.norm(g) * np.linalg.norm(a))
    # without mirrored samples the baseline a.c stays in the estimate as noise
    tol = 0.05 if antithetic else 0.1
    assert cos > (0.995 if antithetic else 0.98)
    assert np.linalg.norm(g) / (sigma * np.linalg.norm(a)) == pytest.approx(1.0, abs=tol)
    if antithetic:  # a constant added to the fitness cancels within each pair
        assert np.allclose(gradient(eps, X @ a + 1000.0), g, rtol=0, atol=1e-9)
    # centred ranks keep the direction (the scale is the ranks')
    gr = gradient(eps, centred_ranks(X @ a))
    assert gr @ a / (np.linalg.norm(gr) * np.linalg.norm(a)) > 0.95


def test_openai_es_first_adam_step_by_hand():
    """Adam's first step, bias-corrected, moves each gene by the learning rate against the
    descent direction d = -g + wd c: c1 = c0 - lr d / (|d| + eps / sqrt(1 - b2)), about
    c0 - lr sign(d); plain gradient ascent moves by -lr d exactly."""
    G = 6
    a = np.array([1.0, -2.0, 1.5, 3.0, -1.0, 2.0])
    for adam in (True, False):
        cfg = EvolutionConfig(algorithm="openai_es", openai_es_popsize=2000,
                              openai_es_adam=adam, openai_es_weight_decay=0.005)
        opt = OpenAIES(cfg, G, 10.0, 1.0, seed=2)
        c0 = opt.state.centre.copy()
        X = opt.ask()
        d = -gradient(opt.noise(), centred_ranks(X @ a)) + 0.005 * c0
        opt.tell(X, X @ a)
        step = opt.state.centre - c0
        if adam:
            assert np.allclose(step, -0.01 * d / (np.abs(d) + 1e-8 / np.sqrt(1 - 0.999)),
                               rtol=1e-10, atol=0)
            assert np.allclose(np.abs(step), 0.01, rtol=1e-5)
            assert np.all(np.sign(step) == np.sign(a))  # uphill on a.x
        else:
            assert np.allclose(step, -0.01 * d, rtol=1e-9, atol=0)


def test_openai_es_climbs_a_smooth_function_and_resumes_bit_identically():
    """200 generations on -|x - 1|^2 bring the centre near 1; a run rebuilt from its arrays
    after 80 generations ends with the same bits."""
    cfg = EvolutionConfig(algorithm="openai_es", openai_es_popsize=40,
                          openai_es_learning_rate=0.05, openai_es_sigma=0.1,
                          openai_es_weight_decay=0.0)

    def run(opt, gens):
        for _ in range(gens):
            X = opt.ask()
            opt.tell(X, -np.sum((X - 1.0) ** 2, axis=1))
        return opt

    full = run(OpenAIES(cfg, 5, 10.0, 1.0, seed=4), 200)
    assert np.max(np.abs(full.state.centre - 1.0)) < 0.1
    half = run(OpenAIES(cfg, 5, 10.0, 1.0, seed=4), 80)
    arrays = half.state.as_arrays()
    assert all(a.dtype != object for a in arrays.values())
    resumed = run(OpenAIES.from_state(cfg, OpenAIESState.from_arrays(arrays), 10.0), 120)
    assert resumed.state == full.state
    pop = full.final_population()
    assert pop.shape == (41, 5) and np.array_equal(pop[0], full.state.centre)


def test_a_checkpoint_of_another_algorithm_is_refused():
    cfg = _cfg("openai_es")
    es_arrays = ESState(np.zeros((4, 3)), np.zeros(4), 1, 3).as_arrays()
    with pytest.raises(ValueError, match="algorithm 'es'.*'openai_es'"):
        optimizer_from_arrays(cfg, es_arrays, 3)


# ------------------------------------------------------------------------ the protocol

@pytest.mark.parametrize("algorithm", NEW)
def test_same_seed_same_bytes(tmp_path, algorithm):
    """evolve twice with the same seed: byte-identical run directories; the final
    re-evaluation scores the mean plus the last population (1 + popsize individuals)."""
    cfg = _cfg(algorithm)
    a = experiments.evolve(cfg, tmp_path / "a", progress=False)
    experiments.evolve(cfg, tmp_path / "b", progress=False)
    assert _files(tmp_path / "a") == _files(tmp_path / "b")
    rows = files.read_csv(tmp_path / "a" / "generations.csv")
    assert np.all(rows["evaluations"] == 16) and len(rows["generation"]) == 6
    re = files.read_csv(tmp_path / "a" / "reevaluation.csv")
    assert len(re["individual"]) == 1 + 16
    champ = runs.load_champion(tmp_path / "a" / "champion.npz")
    assert champ.score == a.champion.score == float(np.max(re["mean"]))
    experiments.evolve(_cfg(algorithm, seed=4), tmp_path / "c", progress=False)
    assert _files(tmp_path / "c")["checkpoint.npz"] != _files(tmp_path / "a")["checkpoint.npz"]


@pytest.mark.parametrize("algorithm", ALGORITHMS)
def test_numpy_global_rng_is_untouched(tmp_path, algorithm):
    """No optimizer seeds or draws from numpy's global RNG (pycma would, with its default
    seed option): its state is the same before and after a run."""
    np.random.seed(12345)
    before = np.random.get_state()
    experiments.evolve(_cfg(algorithm), tmp_path / "r", progress=False)
    after = np.random.get_state()
    assert before[0] == after[0] and np.array_equal(before[1], after[1])
    assert before[2:] == after[2:]


_STATE_DIGEST = """
import hashlib, numpy as np
from anticipate import config
from anticipate.evolution import make_optimizer
cfg = config.load_config("paper", overrides=["evolution.algorithm={algorithm}"])
opt = make_optimizer(cfg, 101)
for g in range(30):
    X = opt.ask()
    opt.tell(X, -np.sum((X - 0.3) ** 2, axis=1) + np.random.default_rng(g).normal(size=len(X)))
print(hashlib.sha256(np.ascontiguousarray(opt.final_population()).tobytes()).hexdigest())
"""


@pytest.mark.parametrize("algorithm", NEW)
def test_the_bits_do_not_depend_on_the_number_of_blas_threads(algorithm):
    """pycma's eigendecompositions (and a BLAS product) give other bits on other numbers of
    OpenBLAS threads; under the one-thread limit a 101-gene run (AAA's genome) is the same
    with 1, 2 and 4 threads allowed."""
    digests = set()
    for n in ("1", "2", "4"):
        env = {**os.environ, "OPENBLAS_NUM_THREADS": n, "OMP_NUM_THREADS": n}
        r = subprocess.run([sys.executable, "-c", _STATE_DIGEST.format(algorithm=algorithm)],
                           capture_output=True, text=True, env=env, timeout=300)
        assert r.returncode == 0, r.stderr
        digests.add(r.stdout.strip())
    assert len(digests) == 1


@pytest.mark.parametrize("algorithm", NEW)
def test_stopped_and_resumed_run_is_byte_identical(tmp_path, algorithm):
    cfg = _cfg(algorithm)
    experiments.evolve(cfg, tmp_path / "full", progress=False)
    assert experiments.evolve(cfg, tmp_path / "cut", progress=False, stop_after=2) is None
    d = files.load_npz(tmp_path / "cut" / "checkpoint.npz", ("es_generation", "es_algorithm"), "c")
    assert int(d["es_generation"]) == 2 and str(d["es_algorithm"]) == algorithm
    experiments.evolve(cfg, tmp_path / "cut", resume=True, progress=False)
    assert _files(tmp_path / "full") == _files(tmp_path / "cut")


@pytest.mark.parametrize("arch", controllers.ARCHITECTURES)
def test_every_algorithm_in_one_lockstep_batch_equals_each_alone(tmp_path, arch):
    """Runs of the three algorithms (one resumed from generation 2) evolved by evolve_batch in
    shared kernel calls write exactly the files of each evolved alone."""
    cfgs = [_cfg(a, 2, arch=arch) for a in ALGORITHMS]
    alone = [tmp_path / f"alone-{a}" for a in ALGORITHMS]
    for c, d in zip(cfgs, alone, strict=True):
        experiments.evolve(c, d, progress=False)
    batch = [tmp_path / f"batch-{a}" for a in ALGORITHMS]
    assert experiments.evolve(cfgs[1], batch[1], progress=False, stop_after=2) is None
    experiments.evolve_batch(cfgs, batch, resume=[False, True, False], progress=False)
    for a, b in zip(alone, batch, strict=True):
        assert _files(a) == _files(b)


def test_make_optimizer_follows_the_setting():
    for a, cls in (("cmaes", CMAES), ("openai_es", OpenAIES)):
        assert isinstance(make_optimizer(_cfg(a), 9), cls)


def test_cli_evolve_and_resume_with_set(tmp_path):
    """``evolve --set evolution.algorithm=cmaes`` (the CLI smoke): config.toml records it, and
    ``--resume`` reads it back from there."""
    out = tmp_path / "run"
    argv = ["evolve", "--arch", "autoteaching", "--seed", "2", "--preset", "quick", "--quiet",
            "--set", "evolution.algorithm=cmaes", "--set", "evolution.generations=3",
            "--out", str(out)]
    assert main(argv) == 0
    assert 'algorithm = "cmaes"' in (out / "config.toml").read_text()
    assert main(["evolve", "--resume", str(out), "--quiet"]) == 0


@pytest.mark.parametrize("algorithm", NEW)
def test_reproduce_with_set_algorithm(tmp_path, algorithm):
    """``reproduce --set evolution.algorithm=cmaes`` (or openai_es) runs the whole protocol."""
    out = tmp_path / "q"
    assert main(["reproduce", "--scale", "quick", "--runs", "1", "--archs", "aaa", "--out",
                 str(out), "--set", f"evolution.algorithm={algorithm}", "--set",
                 "evolution.generations=2", "--quiet"]) == 0
    assert (out / "summary.md").exists()
    run = out / "evolve" / "aaa" / "seed01"
    assert f'algorithm = "{algorithm}"' in (run / "config.toml").read_text()
    assert len(files.read_csv(run / "reevaluation.csv")["individual"]) == 1 + 16


def test_the_optimizers_study_file_loads():
    """The packaged study optimizers: the paper base, AAA and auto-teaching, 11 runs, one cell
    per algorithm (66 jobs), no extended lives."""
    s = spec.load_study("optimizers")
    assert (s.base, s.archs, s.runs, s.extended_epochs) == ("paper", ("aaa", "autoteaching"),
                                                             11, 0)
    assert [c.overrides for c in s.cells] == [{"evolution.algorithm": a} for a in ALGORITHMS]
    assert [c.config.evolution.popsize() for c in s.cells] == [120, 120, 120]
    rows, jobs = runner.plan(s, Path("/nowhere"))
    assert len(rows) == len(jobs) == 66
