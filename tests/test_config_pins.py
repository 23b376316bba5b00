"""Pinned config hashes and TOML: refactoring the config must not move a stored run.

A run directory is identified by ``config_hash`` (checkpoints, champions and studies check
it on resume), the sha256 of the canonical TOML ``to_toml(cfg, comments=False)``.  The hashes
below were computed on the code before the config was split into a package and driven by the
controller and preset registries (commit fa8003d); they, and the canonical TOML, must never
change for these configurations, whatever else is registered or added.  A setting added
later is declared with ``since`` and stays out of the canonical TOML at its default (its
default being the old behaviour), which is what keeps these pins; the commented TOML of a
run directory does list it, so the golden file below is updated when a setting is added.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass
from pathlib import Path
from typing import ClassVar

import pytest

from anticipate import files
from anticipate.config import Config, _toml, config_hash, load_config, to_toml
from anticipate.config._settings import _Section, _setting

GOLDEN = Path(__file__).parent / "golden"

#: (preset, --set overrides, config_hash,
#:  first 16 hex digits of sha256(to_toml(cfg, comments=False)))
PINNED = [
    ("paper", ("controller.arch=aaa",), "9e9e86c32911", "9e9e86c32911fd99"),
    ("paper", ("controller.arch=autoteaching",), "a9a14f808e1e", "a9a14f808e1ebe95"),
    ("paper", ("controller.arch=reactive",), "b9710779ed78", "b9710779ed78ae1f"),
    ("nolfi1997", ("controller.arch=aaa",), "ccf680de308a", "ccf680de308a7a87"),
    ("nolfi1997", ("controller.arch=autoteaching",), "c3d86f193b67", "c3d86f193b67466f"),
    ("nolfi1997", ("controller.arch=reactive",), "d370a4f7b461", "d370a4f7b4619fa3"),
    ("quick", ("controller.arch=aaa",), "8ef214d41c13", "8ef214d41c136c34"),
    ("quick", ("controller.arch=autoteaching",), "4b9dd8bab8ef", "4b9dd8bab8ef1dd7"),
    ("quick", ("controller.arch=reactive",), "3b3c8a2b4c22", "3b3c8a2b4c22d082"),
    ("paper", ("controller.learning=false",), "a261cf95d706", "a261cf95d70676b2"),
    ("quick", ("controller.arch=autoteaching", "controller.autoteaching_learning_rate=0.05"),
     "0404f71b10c2", "0404f71b10c2dbef"),
    ("quick", ("controller.aaa_learning_rate=0.3", "run.seed=7", "evolution.generations=2"),
     "db602616151d", "db602616151d95c7"),
    ("nolfi1997", ("sensors.model=table", "sensors.table_file=data/khepera-wall.sample",
                   "run.precision=float64"), "972ea2c96491", "972ea2c96491f54e"),
    ("paper", ("sensors.curve_params=[0.01, 0.04, 0.01, 0]", "world.epoch_steps=300",
               "evolution.first_colour=white"), "8eea7bc2d81c", "8eea7bc2d81c2687"),
]


@pytest.mark.parametrize("preset, overrides, expected_hash, expected_toml", PINNED)
def test_pinned_config_hash_and_toml(preset, overrides, expected_hash, expected_toml):
    """config_hash and the canonical TOML of each preset x architecture are as pinned."""
    cfg = load_config(preset, overrides=list(overrides))
    assert config_hash(cfg) == expected_hash
    canonical = to_toml(cfg, comments=False)
    assert hashlib.sha256(canonical.encode()).hexdigest()[:16] == expected_toml


@dataclass(frozen=True)
class _LateSection(_Section):
    """A section with a setting added after runs were stored."""

    SECTION: ClassVar[str] = "late"
    old: int = _setting(1, "a setting runs were stored with")
    new: str = _setting("before", "a setting added later", since="9.9", choices=("before", "x"))


def test_a_late_setting_at_its_default_leaves_the_canonical_toml_alone():
    """``since`` keeps a setting out of the hashed TOML at its default only: changed, it is
    hashed; the commented TOML always lists it; a section left empty is left out."""
    at_default = "\n".join(_toml.render({"late": _LateSection()}, comments=False))
    assert at_default == "[late]\nold = 1\n"
    changed = "\n".join(_toml.render({"late": _LateSection(new="x")}, comments=False))
    assert changed == '[late]\nold = 1\nnew = "x"\n'
    commented = "\n".join(_toml.render({"late": _LateSection()}, comments=True))
    assert 'new = "before"' in commented and "# a setting added later" in commented

    @dataclass(frozen=True)
    class _AllLate(_Section):
        """A section added later."""

        SECTION: ClassVar[str] = "all_late"
        only: float = _setting(0.5, "its one setting", since="9.9")

    assert _toml.render({"late": _LateSection(), "all_late": _AllLate()}, comments=False) \
        == ["[late]", "old = 1", ""]
    assert _toml.render({"all_late": _AllLate(only=0.25)}, comments=False) \
        == ["[all_late]", "only = 0.25", ""]


def test_paper_config_toml_is_byte_identical_to_golden_file():
    """The default config's TOML, as written into run directories, equals the stored file
    (the digest above says *that* it changed; this diff says *where*)."""
    assert to_toml(Config()) == (GOLDEN / "config_paper.toml").read_text(encoding="utf-8")


def test_a_run_whose_comments_were_reworded_resumes(tmp_path):
    """A run directory's config.toml is the commented TOML of its day: a later rewording of a
    setting's description (or a module path in it) leaves the settings, and so the run, the
    same. It resumes, and gets today's comments; a changed setting is still another run."""
    from anticipate.protocol import runs

    cfg = load_config("quick")
    today = to_toml(cfg)
    old = today.replace("anticipate.sim.sensors.CURVE_PARAMS", "anticipate.sensors.CURVE_PARAMS")
    assert old != today
    (tmp_path / "config.toml").write_text(old)
    runs.prepare_run_dir(tmp_path, today, resume=True, force=False)
    assert (tmp_path / "config.toml").read_text() == today
    other = to_toml(load_config("quick", overrides=["evolution.generations=7"]))
    with pytest.raises(files.RunError, match="holds a different run"):
        runs.prepare_run_dir(tmp_path, other, resume=True, force=False)
