"""`anticipate evolve`: run directories, determinism, resume, final re-evaluation (the kills at
any moment: tests/test_interrupts.py)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from anticipate import config as config_mod
from anticipate import files
from anticipate.cli import main
from anticipate.protocol import experiments, runs

QUICK = ["--preset", "quick", "--set", "evolution.generations=8", "--quiet"]
FILES = ("config.toml", "generations.csv", "checkpoint.npz", "reevaluation.csv", "champion.npz")


def _evolve(out: Path, *extra: str) -> int:
    return main(["evolve", "--arch", "aaa", "--seed", "3", "--out", str(out), *QUICK, *extra])


def _bytes(d: Path) -> dict[str, bytes]:
    return {f: (d / f).read_bytes() for f in FILES}


def test_same_seed_gives_byte_identical_files(tmp_path):
    """Two runs with the same seed write byte-identical generations.csv and champion.npz."""
    assert _evolve(tmp_path / "a") == 0
    assert _evolve(tmp_path / "b") == 0
    assert _bytes(tmp_path / "a") == _bytes(tmp_path / "b")
    rows = files.read_csv(tmp_path / "a" / "generations.csv")
    assert list(rows["generation"]) == list(range(8))
    assert list(rows["colour"]) == ["dark", "white"] * 4
    assert np.all(rows["evaluations"] == 12 + 4)


def test_other_seed_differs(tmp_path):
    """A different seed gives a different run."""
    assert _evolve(tmp_path / "a") == 0
    assert main(["evolve", "--arch", "aaa", "--seed", "4", "--out", str(tmp_path / "b"),
                 *QUICK]) == 0
    a, b = tmp_path / "a/generations.csv", tmp_path / "b/generations.csv"
    assert a.read_bytes() != b.read_bytes()


def test_stopped_and_resumed_run_is_byte_identical(tmp_path):
    """A run stopped after 3 generations and resumed equals an uninterrupted run."""
    cfg = config_mod.load_config("quick", overrides=["evolution.generations=8", "run.seed=3"])
    experiments.evolve(cfg, tmp_path / "full", progress=False)
    assert experiments.evolve(cfg, tmp_path / "cut", progress=False, stop_after=3) is None
    assert not (tmp_path / "cut" / "champion.npz").exists()
    assert len(files.read_csv(tmp_path / "cut" / "generations.csv")["generation"]) == 3
    experiments.evolve(cfg, tmp_path / "cut", resume=True, progress=False)
    assert _bytes(tmp_path / "full") == _bytes(tmp_path / "cut")


def test_champion_is_the_best_mean_of_the_reevaluation(tmp_path):
    """champion.npz holds the individual with the best mean fitness over its re-evaluation
    lives, its architecture, config and hash; loading checks all of them."""
    assert _evolve(tmp_path / "a") == 0
    champ = runs.load_champion(tmp_path / "a")
    table = files.read_csv(tmp_path / "a" / "reevaluation.csv")
    assert champ.score == pytest.approx(table["mean"].max())
    assert champ.arch == "aaa" and champ.genome.shape == (101,)
    assert champ.config_hash == config_mod.config_hash(champ.config)
    assert np.all(np.abs(champ.genome) <= 10.0)
    with pytest.raises(files.RunError, match="is an 'aaa' controller, not 'reactive'"):
        runs.load_champion(tmp_path / "a", arch="reactive")


def test_evolution_improves_fitness(tmp_path):
    """Over 30 generations the best fitness of an adaptive architecture rises well above
    generation 0's (a short version of the paper's Fig. 1-left / 4-left)."""
    cfg = config_mod.load_config("paper", overrides=["evolution.generations=30", "run.seed=2",
                                                     "controller.arch=autoteaching"])
    res = experiments.evolve(cfg, tmp_path / "r", progress=False)
    best = res.rows[:, 2]
    assert best[-10:].mean() > best[:2].mean() + 500


def test_refuses_to_mix_runs(tmp_path, capsys):
    """An output directory holding another run is refused unless --force; the same run needs
    --resume."""
    assert _evolve(tmp_path / "a") == 0
    capsys.readouterr()
    assert main(["evolve", "--arch", "aaa", "--seed", "5", "--out", str(tmp_path / "a"),
                 *QUICK]) == 2
    assert "holds a different run" in capsys.readouterr().err
    assert _evolve(tmp_path / "a") == 2
    assert "pass --resume" in capsys.readouterr().err
    assert _evolve(tmp_path / "a", "--force") == 0


@pytest.mark.parametrize("precision", ["float32", "float64"])
def test_bench_smoke_prints_one_json_line(capsys, precision):
    """`anticipate bench --json` on a tiny budget: its last line is the JSON the issue names."""
    import json

    assert main(["bench", "--arch", "reactive", "--robots", "8", "--steps", "20", "--repeats", "1",
                 "--precision", precision, "--json"]) == 0
    r = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert {"arch", "robots", "steps", "robot_steps_per_s", "compile_s"} <= set(r)
    assert (r["arch"], r["robots"], r["steps"], r["precision"]) == ("reactive", 8, 20, precision)
    assert r["robot_steps_per_s"] > 0 and r["compile_s"] >= 0
