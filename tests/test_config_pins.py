"""Pinned config hashes and TOML: refactoring the config must not move a stored run.

A run directory is identified by ``config_hash`` (checkpoints, champions and studies check
it on resume) and holds ``to_toml(cfg)`` as its ``config.toml``.  The values below were
computed on the code before the config was split into a package and driven by the
controller and preset registries (commit fa8003d); they must never change for these
configurations, whatever else is registered.
"""

from __future__ import annotations

import hashlib
from pathlib import Path

import pytest

from anticipate.config import Config, config_hash, load_config, to_toml

GOLDEN = Path(__file__).parent / "golden"

#: (preset, --set overrides, config_hash, first 16 hex digits of sha256(to_toml(cfg)))
PINNED = [
    ("paper", ("controller.arch=aaa",), "9e9e86c32911", "e81c4fae0de197d7"),
    ("paper", ("controller.arch=autoteaching",), "a9a14f808e1e", "6d6247a471e4e126"),
    ("paper", ("controller.arch=reactive",), "b9710779ed78", "59b266ddbbc26917"),
    ("nolfi1997", ("controller.arch=aaa",), "ccf680de308a", "0c8385d229efb175"),
    ("nolfi1997", ("controller.arch=autoteaching",), "c3d86f193b67", "38370453908801db"),
    ("nolfi1997", ("controller.arch=reactive",), "d370a4f7b461", "696c6b9601eec5f2"),
    ("quick", ("controller.arch=aaa",), "8ef214d41c13", "a768ea8dcb8e33bb"),
    ("quick", ("controller.arch=autoteaching",), "4b9dd8bab8ef", "3e5cc65f29a66750"),
    ("quick", ("controller.arch=reactive",), "3b3c8a2b4c22", "e36cf65410a40d20"),
    ("paper", ("controller.learning=false",), "a261cf95d706", "e179555d82d4c489"),
    ("quick", ("controller.arch=autoteaching", "controller.autoteaching_learning_rate=0.05"),
     "0404f71b10c2", "85f29e6e4d030556"),
    ("quick", ("controller.aaa_learning_rate=0.3", "run.seed=7", "evolution.generations=2"),
     "db602616151d", "5ffc19e31ce727d1"),
    ("nolfi1997", ("sensors.model=table", "sensors.table_file=data/khepera-wall.sample",
                   "run.precision=float64"), "972ea2c96491", "b06de13120529f89"),
    ("paper", ("sensors.curve_params=[0.01, 0.04, 0.01, 0]", "world.epoch_steps=300",
               "evolution.first_colour=white"), "8eea7bc2d81c", "5fa099d77d3bbefa"),
]


@pytest.mark.parametrize("preset, overrides, expected_hash, expected_toml", PINNED)
def test_pinned_config_hash_and_toml(preset, overrides, expected_hash, expected_toml):
    """config_hash and the commented TOML of each preset x architecture are as pinned."""
    cfg = load_config(preset, overrides=list(overrides))
    assert config_hash(cfg) == expected_hash
    assert hashlib.sha256(to_toml(cfg).encode()).hexdigest()[:16] == expected_toml


def test_paper_config_toml_is_byte_identical_to_golden_file():
    """The default config's TOML, as written into run directories, equals the stored file
    (the digest above says *that* it changed; this diff says *where*)."""
    assert to_toml(Config()) == (GOLDEN / "config_paper.toml").read_text(encoding="utf-8")
