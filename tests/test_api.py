"""The package from Python (issue 15): ``import anticipate`` is cheap (no numba, nothing
compiled), every public name resolves on first use, and the README's "From Python" example runs
as written."""

from __future__ import annotations

import importlib.metadata
import re
import subprocess
import sys
import tempfile
from pathlib import Path

import pytest

import anticipate

README = Path(__file__).resolve().parents[1] / "README.md"


def test_import_loads_no_numba():
    code = ("import sys, anticipate; "
            "print(sorted(m for m in ('numba', 'numpy') if m in sys.modules))")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip() == "[]"


def test_version_is_the_installed_one():
    assert anticipate.__version__ == importlib.metadata.version("anticipate-khepera")


@pytest.mark.parametrize("name", [n for n in anticipate.__all__ if n != "__version__"])
def test_every_public_name_resolves(name):
    """__all__ lists only names that exist, and dir() shows them."""
    assert getattr(anticipate, name) is not None
    assert name in dir(anticipate)


def test_an_unknown_name_is_an_attribute_error():
    with pytest.raises(AttributeError, match="no attribute 'evolution_strategy'"):
        anticipate.evolution_strategy  # noqa: B018


def test_the_lazy_names_are_the_modules_own():
    from anticipate import config
    from anticipate.protocol import experiments, longlife, reproduce, runs

    assert anticipate.load_config is config.load_config and anticipate.Config is config.Config
    assert anticipate.evolve is experiments.evolve
    assert anticipate.load_champion is runs.load_champion
    assert anticipate.longrun is longlife.longrun and anticipate.reproduce is reproduce.reproduce


def test_make_env_is_the_registered_arena():
    pytest.importorskip("gymnasium")
    env = anticipate.make_env()
    try:
        assert env.spec.id == "anticipate/KheperaArena-v0"
    finally:
        env.close()


def readme_python_example() -> str:
    """The python code block under the README's "From Python" heading."""
    text = README.read_text()
    section = re.search(r"^## From Python\n(.*?)(?=^## )", text, re.M | re.S)
    assert section, "README.md has no '## From Python' section"
    block = re.search(r"^```python\n(.*?)^```", section.group(1), re.M | re.S)
    assert block, "the 'From Python' section has no ```python block"
    return block.group(1)


def test_readme_from_python_example_runs(tmp_path, monkeypatch, capsys):
    """Exactly the README's code, its tiny budget included; its temp dir goes under tmp_path."""
    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path))
    code = compile(readme_python_example(), "README.md (From Python)", "exec")
    exec(code, {"__name__": "readme"})
    out = capsys.readouterr().out.splitlines()
    assert re.fullmatch(r"aaa champion, re-evaluation score -?\d+\.\d", out[0]), out
    assert re.fullmatch(r"\d+ crashes in 20 epochs", out[1]), out
    run = next(tmp_path.glob("anticipate-*")) / "run"
    assert (run / "champion.npz").exists() and (run.parent / "life" / "life.npz").exists()
