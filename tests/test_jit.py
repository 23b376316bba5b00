"""One source of compile flags (issue 15): every numba decorator in src/ takes its options
from anticipate.sim._jit, so no module compiles with flags of its own."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[1] / "src" / "anticipate"


def _jit_calls(tree: ast.AST):
    """Calls and decorators naming numba's njit/jit/overload, with their keyword names."""
    for node in ast.walk(tree):
        if isinstance(node, ast.Call):
            f = node.func
            name = f.attr if isinstance(f, ast.Attribute) else getattr(f, "id", "")
            if name in ("njit", "jit", "overload", "generated_jit", "vectorize"):
                yield node, name


@pytest.mark.parametrize("path", sorted(p for p in SRC.rglob("*.py") if p.name != "_jit.py"),
                         ids=lambda p: str(p.relative_to(SRC)))
def test_no_module_spells_its_own_jit_flags(path):
    """Outside _jit.py, numba.njit is never called with literal options, and an @overload
    passes _jit.OVERLOAD (no inline="always": it re-types bodies at every call site)."""
    tree = ast.parse(path.read_text())
    for node, name in _jit_calls(tree):
        lit = [k.arg for k in node.keywords if k.arg is not None]
        where = f"{path.relative_to(SRC)}:{node.lineno}"
        if name == "overload":
            assert lit == ["jit_options"], f"{where}: @overload must pass jit_options=OVERLOAD"
            assert isinstance(node.keywords[0].value, ast.Name), where
        else:
            assert not lit, (f"{where}: {name}({', '.join(lit)}=...) spells its own flags; "
                             "use anticipate.sim._jit")
    assert 'inline="always"' not in path.read_text(), f"{path}: numba IR inlining"


def test_no_undefined_name_waivers():
    """Names bound at compile time are declared at module top: no '# noqa: F821' in src/."""
    hits = [f"{p.relative_to(SRC)}" for p in SRC.rglob("*.py") if "noqa: F821" in p.read_text()]
    assert not hits, hits


def test_every_flag_set_spells_fastmath_and_error_model():
    """Inherited flags would make a helper's rounding depend on its first caller."""
    from anticipate.sim import _jit

    for flags in (_jit.HELPER, _jit.KERNEL, _jit.PLAIN, _jit.OVERLOAD):
        assert flags["fastmath"] == {"contract"} and flags["error_model"] == "numpy"
