"""The package is layered: every import points down the table below, and no module imports
itself back through others (no import cycle), counting imports inside functions too.

=========  ================================================================================
rank       packages
=========  ================================================================================
0          ``files``, ``faults``, ``data``, ``_lazy``, ``fmt``, ``stats``: leaf helpers every layer may use
1          ``sim``: the world as pure functions
2          ``controllers``, ``tasks``
3          ``config``: it reads the controller registry
4          ``kernel``
5          ``evolution``
6          ``viz``: figures take arrays; they import neither the kernel nor the protocol
7          ``protocol``
8          ``studies``: they import nothing from the command line
9          ``calibration`` (searches over studies), ``envs``, ``report`` (reads stored tables)
10         ``cli``
11         ``anticipate`` itself: the lazy public API
=========  ================================================================================
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[1] / "src"
PKG = SRC / "anticipate"

RANKS = {
    "anticipate.files": 0, "anticipate.faults": 0, "anticipate.data": 0, "anticipate._lazy": 0,
    "anticipate.fmt": 0, "anticipate.stats": 0,
    "anticipate.sim": 1,
    "anticipate.controllers": 2, "anticipate.tasks": 2,
    "anticipate.config": 3,
    "anticipate.kernel": 4,
    "anticipate.evolution": 5,
    "anticipate.viz": 6,
    "anticipate.protocol": 7,
    "anticipate.studies": 8,
    "anticipate.calibration": 9, "anticipate.envs": 9, "anticipate.report": 9,
    "anticipate.cli": 10,
}
MAX_LINES = 600


def _module_name(path: Path) -> str:
    parts = path.relative_to(SRC).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


MODULES = {_module_name(p): p for p in sorted(PKG.rglob("*.py"))}


def _resolve(name: str) -> str | None:
    """The module ``name`` refers to: itself, or the longest module prefix of it (an
    attribute imported from a module)."""
    while name and name not in MODULES:
        name = name.rpartition(".")[0]
    return name or None


def _is_type_checking(node: ast.If) -> bool:
    t = node.test
    return (isinstance(t, ast.Name) and t.id == "TYPE_CHECKING") or (
        isinstance(t, ast.Attribute) and t.attr == "TYPE_CHECKING")


def imports(module: str) -> set[str]:
    """The package's modules ``module`` imports, at the top or inside a function, leaving out
    ``if TYPE_CHECKING:`` blocks (annotations only, never run)."""
    path = MODULES[module]
    package = module if path.name == "__init__.py" else module.rpartition(".")[0]
    found: set[str] = set()

    def visit(node: ast.AST) -> None:
        if isinstance(node, ast.If) and _is_type_checking(node):
            for child in node.orelse:
                visit(child)
            return
        if isinstance(node, ast.Import):
            found.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                up = package.split(".")[: len(package.split(".")) - node.level + 1]
                base = ".".join(up + ([base] if base else []))
            found.update(f"{base}.{a.name}" for a in node.names)
        for child in ast.iter_child_nodes(node):
            visit(child)

    visit(ast.parse(path.read_text()))
    out = {_resolve(n) for n in found if n == "anticipate" or n.startswith("anticipate.")}
    return {m for m in out if m and m != module}


def rank(module: str) -> int:
    for prefix, r in sorted(RANKS.items(), key=lambda kv: -len(kv[0])):
        if module == prefix or module.startswith(prefix + "."):
            return r
    assert module == "anticipate", f"{module} has no layer: add it to RANKS and the table"
    return 11


def test_every_module_has_a_layer():
    for m in MODULES:
        rank(m)


@pytest.mark.parametrize("module", sorted(MODULES))
def test_imports_point_down(module):
    """A module imports only modules of its own layer or a lower one."""
    up = sorted(m for m in imports(module) if rank(m) > rank(module))
    assert not up, f"{module} (layer {rank(module)}) imports higher layers: {up}"


def find_cycle(graph: dict[str, set[str]]) -> list[str] | None:
    """A cycle of ``graph`` (module -> the modules it imports) as a path, or None: a
    depth-first search, where an edge back to a module on the stack closes a cycle.  Edges to
    the lazy facade ``anticipate`` and from a package to its own submodules (which it
    re-exports) are not followed."""
    state: dict[str, int] = {}  # 1 on the stack, 2 done
    stack: list[str] = []

    def dfs(m: str) -> list[str] | None:
        state[m] = 1
        stack.append(m)
        for n in sorted(graph.get(m, ())):
            if n == "anticipate" or n.startswith(m + "."):
                continue
            if state.get(n) == 1:
                return stack[stack.index(n):] + [n]
            if n not in state and (found := dfs(n)):
                return found
        stack.pop()
        state[m] = 2
        return None

    for m in sorted(graph):
        if m not in state and (found := dfs(m)):
            return found
    return None


def test_no_import_cycle():
    cycle = find_cycle({m: imports(m) for m in MODULES})
    assert cycle is None, "import cycle: " + " -> ".join(cycle or [])


def test_the_cycle_check_finds_a_cycle():
    """The check can fail: modules that import each other through a third are reported."""
    a, b, c = "anticipate.sim.a", "anticipate.kernel.b", "anticipate.viz.c"
    cycle = find_cycle({a: {b}, b: {c}, c: {a}})
    assert cycle is not None and cycle[0] == cycle[-1] and set(cycle) == {a, b, c}
    assert find_cycle({a: {b}, b: {c}, c: set()}) is None


@pytest.mark.parametrize("module", sorted(MODULES))
def test_modules_are_small(module):
    """No module over MAX_LINES lines: a bigger one is two concepts."""
    n = len(MODULES[module].read_text().splitlines())
    assert n <= MAX_LINES, f"{MODULES[module]} has {n} lines (at most {MAX_LINES})"
