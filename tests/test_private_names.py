"""No module uses another package's private names: a name that starts with an underscore
(``_x``) is its package's own, so no module of another package imports it
(``from anticipate.studies.runner import _x``) or reads it off a module it imported
(``runner._x``).  What another package needs is public, under a name that says so.

A package is a subpackage of ``anticipate`` (``anticipate.studies``), or a top-level module
(``anticipate.fmt``).  One module is the exception, named below: ``kernel.build`` imports the
two compile-time modules of ``sim``, ``sim._jit`` (the numba flags) and ``sim._math`` (the
float helpers), because it hashes their source into every kernel's name (a changed flag or
helper recompiles).  Every other module takes their names from the public ``sim.jit`` and
``sim.math``.
"""

from __future__ import annotations

import ast
from pathlib import Path

SRC = Path(__file__).resolve().parents[1] / "src"
PKG = SRC / "anticipate"

#: private modules that one module of another package may import: kernel.build hashes their
#: source into every kernel's name (the rest import sim.jit and sim.math)
SHARED_PRIVATE_MODULES = {
    "anticipate.sim._jit": "anticipate.kernel.build",
    "anticipate.sim._math": "anticipate.kernel.build",
}


def _module_name(path: Path) -> str:
    parts = path.relative_to(SRC).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


MODULES = {_module_name(p): p for p in sorted(PKG.rglob("*.py"))}


def _package(module: str) -> str:
    return ".".join(module.split(".")[:2])


def _private(name: str) -> bool:
    return name.startswith("_") and not (name.startswith("__") and name.endswith("__"))


def _shared(private: str, module: str) -> bool:
    """Whether ``module`` may use the private module ``private`` (the one of
    :data:`SHARED_PRIVATE_MODULES`)."""
    return SHARED_PRIVATE_MODULES.get(private) == module


def _private_part(dotted: str, module: str) -> bool:
    """Whether a dotted name below ``anticipate.PACKAGE`` has a private part (not a private
    module ``module`` may use, nor a name inside one)."""
    parts = dotted.split(".")
    for i in range(2, len(parts)):
        if _private(parts[i]) and not _shared(".".join(parts[:i + 1]), module):
            return True
    return False


def crossings(module: str) -> list[str]:
    """The private names of other packages that ``module`` imports or reads off a module."""
    path = MODULES[module]
    here = _package(module)
    package = module if path.name == "__init__.py" else module.rpartition(".")[0]
    tree = ast.parse(path.read_text())
    found, aliases = [], {}
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                up = package.split(".")[: len(package.split(".")) - node.level + 1]
                base = ".".join(up + ([base] if base else []))
            if not base.startswith("anticipate"):
                continue
            for a in node.names:
                full = f"{base}.{a.name}"
                there = _package(full if base == "anticipate" else base)
                if there != here and _private_part(full, module):
                    found.append(f"line {node.lineno}: from {base} import {a.name}")
                if full in MODULES:
                    aliases[a.asname or a.name] = full
        elif isinstance(node, ast.Import):
            for a in node.names:
                if a.name.startswith("anticipate."):
                    if _package(a.name) != here and _private_part(a.name, module):
                        found.append(f"line {node.lineno}: import {a.name}")
                    if a.asname:
                        aliases[a.asname] = a.name
    for node in ast.walk(tree):
        if (isinstance(node, ast.Attribute) and isinstance(node.value, ast.Name)
                and node.value.id in aliases and _private(node.attr)):
            target = aliases[node.value.id]
            if _package(target) != here and not _shared(target, module):
                found.append(f"line {node.lineno}: {node.value.id}.{node.attr} ({target})")
    return found


def test_no_private_name_is_imported_across_packages():
    bad = {m: c for m in MODULES if (c := crossings(m))}
    assert not bad, "private names of other packages used: " + "; ".join(
        f"{m} {', '.join(c)}" for m, c in sorted(bad.items()))


def test_the_check_sees_a_crossing(tmp_path, monkeypatch):
    """The check itself: a module of one package that imports, or reads, another's private
    name is found (sim._jit too, outside kernel.build); its own package's private names are
    not."""
    src = tmp_path / "anticipate"
    (src / "a").mkdir(parents=True)
    (src / "b").mkdir()
    (src / "kernel").mkdir()
    for p in (src / "__init__.py", src / "a" / "__init__.py", src / "b" / "__init__.py",
              src / "kernel" / "__init__.py"):
        p.write_text("")
    (src / "kernel" / "build.py").write_text("from anticipate.sim import _jit, _math\n"
                                             "_jit.kernel\n")
    (src / "a" / "x.py").write_text("def _hidden():\n    pass\n")
    (src / "a" / "y.py").write_text("from anticipate.a.x import _hidden\n")
    (src / "b" / "z.py").write_text("from anticipate.a import x\nfrom anticipate.a.x import "
                                    "_hidden\nx._hidden()\nfrom anticipate.sim._jit import "
                                    "helper\n")
    monkeypatch.setitem(globals(), "SRC", tmp_path)
    monkeypatch.setitem(globals(), "MODULES",
                        {_module_name(p): p for p in sorted(src.rglob("*.py"))})
    assert crossings("anticipate.a.y") == [] and crossings("anticipate.kernel.build") == []
    assert crossings("anticipate.b.z") == ["line 2: from anticipate.a.x import _hidden",
                                           "line 4: from anticipate.sim._jit import helper",
                                           "line 3: x._hidden (anticipate.a.x)"]
