"""Every example in a docstring of the package runs and gives what it says: each module of
src/ with a ``>>>`` is run through :mod:`doctest` (none is skipped)."""

from __future__ import annotations

import doctest
import importlib
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[1] / "src"


def _modules_with_examples() -> list[str]:
    out = []
    for p in sorted((SRC / "anticipate").rglob("*.py")):
        if ">>>" in p.read_text():
            parts = p.relative_to(SRC).with_suffix("").parts
            out.append(".".join(parts[:-1] if parts[-1] == "__init__" else parts))
    return out


MODULES = _modules_with_examples()


def test_the_package_has_examples():
    assert {"anticipate.config", "anticipate.evolution.es", "anticipate.envs.agents"} <= set(
        MODULES)


@pytest.mark.parametrize("name", MODULES)
def test_docstring_examples_run(name):
    if name.startswith("anticipate.envs"):
        pytest.importorskip("gymnasium")
    module = importlib.import_module(name)
    finder = doctest.DocTestFinder()
    tests = [t for t in finder.find(module) if t.examples]
    skipped = [t.name for t in tests for e in t.examples if e.options.get(doctest.SKIP)]
    assert not skipped, f"skipped examples in {skipped}: make them run"
    result = doctest.testmod(module, optionflags=doctest.ELLIPSIS)
    assert result.attempted > 0 and result.failed == 0
