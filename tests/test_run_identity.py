"""A run's identity holds what changes its results, and a setting that selects a kernel is
read in one place.

- ``run.threads`` changes no bit: it is outside the config hash, the config.toml a run
  directory holds and the champion, so a run resumed on other threads is the same run, and
  an older run directory that holds ``run.threads`` in its config.toml still resumes;
- a kernel-selecting setting added to :func:`anticipate.kernel.settings.variant` alone is
  picked up by a study's plan, the compile step and the batches.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from anticipate import config as config_mod
from anticipate import files, kernel
from anticipate.cli import main
from anticipate.kernel import settings
from anticipate.protocol import experiments, runs
from anticipate.studies import runner
from anticipate.studies.spec import load_study

QUICK = ["--preset", "quick", "--set", "evolution.generations=6", "--quiet"]
RESULT_FILES = ("config.toml", "generations.csv", "checkpoint.npz", "reevaluation.csv",
                "champion.npz")


def _files(d: Path) -> dict[str, bytes]:
    return {f: (d / f).read_bytes() for f in RESULT_FILES}


def _config(threads: int) -> config_mod.Config:
    return config_mod.load_config("quick", overrides=["evolution.generations=6", "run.seed=3",
                                                      f"run.threads={threads}"])


def test_threads_are_not_part_of_the_config_hash():
    """Configs that differ in ``run.threads`` only have one hash, the hash of the default
    (so every stored hash of a default run is what it was)."""
    hashes = {config_mod.config_hash(_config(t)) for t in (0, 1, 2, 7)}
    assert len(hashes) == 1
    assert config_mod.config_hash(_config(0)) == config_mod.hashes(_config(0))[0]
    assert config_mod.identity(_config(2)) == _config(0)


def test_threads_2_over_a_threads_1_run_resumes_with_every_result_file_identical(tmp_path):
    """``evolve --resume DIR --threads 2`` over a run begun with ``--threads 1`` goes on, and
    every result file equals the uninterrupted ``--threads 1`` run's (timing.csv aside)."""
    full, cut = tmp_path / "full", tmp_path / "cut"
    assert main(["evolve", "--arch", "aaa", "--seed", "3", "--out", str(full), *QUICK,
                 "--threads", "1"]) == 0
    assert experiments.evolve(_config(1), cut, progress=False, stop_after=3) is None
    assert main(["evolve", "--resume", str(cut), "--threads", "2", "--quiet"]) == 0
    assert _files(full) == _files(cut)
    assert "threads = 0" in (cut / "config.toml").read_text()


def test_an_older_run_dir_with_run_threads_in_its_config_toml_resumes(tmp_path):
    """A run directory written while ``run.threads`` was part of the identity (its
    config.toml holds ``threads = 1``, its checkpoint the hash of that whole config) resumes
    without ``--threads``, and ends with the files of an uninterrupted run."""
    full, old = tmp_path / "full", tmp_path / "old"
    experiments.evolve(_config(1), full, progress=False)
    assert experiments.evolve(_config(1), old, progress=False, stop_after=3) is None
    legacy = config_mod.hashes(_config(1))[-1]  # the whole config's hash, threads = 1
    assert legacy != config_mod.config_hash(_config(1))
    (old / "config.toml").write_text(config_mod.to_toml(_config(1)))
    ckpt = dict(np.load(old / "checkpoint.npz"))
    ckpt["config_hash"] = np.array(legacy)
    files.save_npz(old / "checkpoint.npz", ckpt)
    assert "threads = 1" in (old / "config.toml").read_text()
    assert main(["evolve", "--resume", str(old), "--quiet"]) == 0
    assert _files(full) == _files(old)


def test_an_older_champion_with_run_threads_loads(tmp_path):
    """A champion whose config holds ``run.threads = 1`` and the hash of that whole config
    (written before threads left the identity) loads, also against the config it came from."""
    experiments.evolve(_config(0), tmp_path / "run", progress=False)
    champ = runs.load_champion(tmp_path / "run")
    old = dataclasses.replace(champ, config=_config(1),
                              config_hash=config_mod.hashes(_config(1))[-1])
    runs.save_champion(tmp_path / "old.npz", old)
    got = runs.load_champion(tmp_path / "old.npz", config=_config(2))
    assert got.config.run.threads == 1 and np.array_equal(got.genome, champ.genome)


# ------------------------------------------------------------ a kernel-selecting setting

TOY_STUDY = """\
name = "toy"
base = "quick"
archs = ["reactive"]
runs = 2
long_epochs = 20
extended_epochs = 0
[set]
"world.epoch_steps" = 50
[grid]
"evolution.generations" = [2, 3]
"""


@dataclasses.dataclass(frozen=True)
class ToyVariant(kernel.Variant):
    """A kernel variant with one more compile-time setting (the worked example of
    docs/extending/kernels.md): here ``evolution.generations``, which selects no kernel."""

    generations: int = 0


class _Recorder:
    """An executor that records what it is asked to compile, and runs nothing."""

    name, workers, slots, running, compiles_up_front = "recorder", 1, 1, 0, True

    def __init__(self) -> None:
        self.prepared: list = []

    def prepare(self, variants) -> None:
        self.prepared = list(variants)
        raise _Stop

    def close(self) -> None:
        pass


class _Stop(Exception):
    pass


def _plan_and_compile(tmp_path: Path, name: str) -> tuple[dict, list]:
    study = load_study(_write(tmp_path / f"{name}.toml", TOY_STUDY))
    ex = _Recorder()
    with runner.StudyEngine(tmp_path / name, ex, "study") as engine:
        _, jobs = engine.plan(study)
        with pytest.raises(_Stop):
            engine.run_jobs(jobs, {})
    return jobs, ex.prepared


def _write(path: Path, text: str) -> Path:
    path.write_text(text)
    return path


def test_a_kernel_selecting_setting_added_in_one_place_reaches_plan_compile_and_batch(
        tmp_path, monkeypatch):
    """Without it, the two cells share their kernels and their kernel calls; with the toy
    setting read in :func:`anticipate.kernel.settings.variant` alone, the plan's jobs select
    two kernels, the compile step is asked for both (both lane modes each), and jobs of
    the two cells no longer share a batch key (kernel calls)."""
    jobs, prepared = _plan_and_compile(tmp_path, "before")
    assert len(prepared) == 2  # one variant, both lane modes
    by_cell = {j.config.evolution.generations: j for j in jobs.values()}
    assert kernel.batch_key(by_cell[2].config) == kernel.batch_key(by_cell[3].config)

    plain = settings.variant
    monkeypatch.setattr(settings, "variant", lambda cfg, full=True: ToyVariant(
        **dataclasses.asdict(plain(cfg, full)), generations=cfg.evolution.generations))

    jobs, prepared = _plan_and_compile(tmp_path, "after")
    by_cell = {j.config.evolution.generations: j for j in jobs.values()}
    assert {v.generations for v in kernel.config_variants(j.config for j in jobs.values())} \
        == {2, 3}
    assert sorted((v.generations, v.full) for v in prepared) == [
        (2, False), (2, True), (3, False), (3, True)]
    assert kernel.batch_key(by_cell[2].config) != kernel.batch_key(by_cell[3].config)
    with pytest.raises(ValueError, match="differ in more than seed"):
        experiments.evolve_batch([by_cell[2].config, by_cell[3].config],
                                 [tmp_path / "x", tmp_path / "y"], progress=False)
