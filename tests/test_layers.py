"""The package is layered: every import points down the layer table, and no module imports
itself back through others (no import cycle), counting imports inside functions and those
for annotations only.

The layer table is :data:`RANKS` (a package's layer; 0 the lowest) with :data:`WHAT` (what
the package is, one line); the package docstring (``src/anticipate/__init__.py``) and the API
index (``docs/api/index.md``) show it as :func:`layer_text` and :func:`layer_markdown` write
it, and a test holds them to it.  A new package: a line in ``RANKS`` and one in ``WHAT``,
then ``python tests/test_layers.py --write`` rewrites both copies.
"""

from __future__ import annotations

import ast
import textwrap
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[1] / "src"
PKG = SRC / "anticipate"

RANKS = {
    "anticipate.files": 0, "anticipate.faults": 0, "anticipate.data": 0, "anticipate._lazy": 0,
    "anticipate.version": 0,
    "anticipate.fmt": 0, "anticipate.stats": 0, "anticipate.console": 0,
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
#: what each package of RANKS is: one line of the layer table
WHAT = {
    "anticipate.files": "atomic files, CSV and npz, run locks, input checks",
    "anticipate.faults": "fault injection for the tests (crash, kill, full disk at a named point)",
    "anticipate.data": "where the data files (sensor tables) are found",
    "anticipate._lazy": "the lazy public names of ``import anticipate``",
    "anticipate.version": "the installed distribution's version",
    "anticipate.fmt": "how numbers are written in tables and reports",
    "anticipate.stats": "generic statistics: bootstrap, Wilson, Cliff's delta, the paired tests",
    "anticipate.console": "status lines, rate meters and name suggestions of the commands",
    "anticipate.sim": "the world as pure functions: arena, kinematics, IR sensing, noise, "
                      "random streams, schedules, the lane buffer (paper §2.1, §4.1)",
    "anticipate.controllers": "the architectures: reactive, auto-teaching, AAA and its "
                              "variants, recurrent",
    "anticipate.tasks": "what an epoch asks: the target (the paper's), area, tracking",
    "anticipate.config": "typed, frozen configuration: presets, TOML files, --set overrides",
    "anticipate.kernel": "the compiled kernel (numba): many robots live many epochs while "
                         "they learn",
    "anticipate.evolution": "ask/tell optimizers: the paper's ES, CMA-ES, OpenAI-ES",
    "anticipate.viz": "figures and animation, from arrays and stored tables",
    "anticipate.protocol": "one run and the paper's protocol: evolve, long lives, reproduce, "
                           "monitor",
    "anticipate.studies": "many-run studies: study files, jobs, executors (local, Ray), "
                          "summary",
    "anticipate.calibration": "the calibration search over studies (Optuna's TPE), its report",
    "anticipate.envs": "the same world as a Gymnasium environment and a vector env "
                       "(optional extra)",
    "anticipate.report": "the reproduction's report, read from the stored tables",
    "anticipate.cli": "the ``anticipate`` command, one module per command group",
}
MAX_LINES = 600  # code lines of a module: docstrings, comments and blank lines not counted
DOCSTRING = PKG / "__init__.py"
API_INDEX = SRC.parent / "docs" / "api" / "index.md"
_DOC_HEAD = "The packages, by layer (0 the lowest): a module imports only from its own layer"
_MD_BEGIN = "<!-- the layer table: written by python tests/test_layers.py --write -->"
_MD_END = "<!-- end of the layer table -->"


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


def imports(module: str, annotations: bool = False) -> set[str]:
    """The package's modules ``module`` imports, at the top or inside a function, leaving out
    ``if TYPE_CHECKING:`` blocks (annotations only, never run) unless ``annotations``."""
    path = MODULES[module]
    package = module if path.name == "__init__.py" else module.rpartition(".")[0]
    found: set[str] = set()

    def visit(node: ast.AST) -> None:
        if isinstance(node, ast.If) and _is_type_checking(node) and not annotations:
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
    """None at run time, and none through the imports for annotations either (a type that
    two layers share lives in the lower one, or the lower one names a Protocol)."""
    cycle = find_cycle({m: imports(m) for m in MODULES})
    assert cycle is None, "import cycle: " + " -> ".join(cycle or [])
    cycle = find_cycle({m: imports(m, annotations=True) for m in MODULES})
    assert cycle is None, "import cycle through annotations: " + " -> ".join(cycle or [])


def test_the_cycle_check_finds_a_cycle():
    """The check can fail: modules that import each other through a third are reported."""
    a, b, c = "anticipate.sim.a", "anticipate.kernel.b", "anticipate.viz.c"
    cycle = find_cycle({a: {b}, b: {c}, c: {a}})
    assert cycle is not None and cycle[0] == cycle[-1] and set(cycle) == {a, b, c}
    assert find_cycle({a: {b}, b: {c}, c: set()}) is None


def code_lines(text: str) -> int:
    """The lines of a module that hold code: not blank, not only a comment, and not part of
    a docstring (a module's, class's or function's first statement, a string)."""
    tree = ast.parse(text)
    doc: set[int] = set()
    for node in ast.walk(tree):
        if isinstance(node, (ast.Module, ast.ClassDef, ast.FunctionDef, ast.AsyncFunctionDef)):
            body = node.body
            if (body and isinstance(body[0], ast.Expr) and isinstance(body[0].value, ast.Constant)
                    and isinstance(body[0].value.value, str)):
                doc.update(range(body[0].lineno, body[0].end_lineno + 1))
    return sum(1 for i, line in enumerate(text.splitlines(), 1)
               if i not in doc and line.strip() and not line.strip().startswith("#"))


def test_code_lines_leave_out_docstrings_and_comments():
    text = ('"""Module.\n\nMore."""\n\n# a comment\nimport os\n\n\ndef f():\n'
            '    """The doc."""\n    return os.sep  # a comment after code counts\n')
    assert code_lines(text) == 3


@pytest.mark.parametrize("module", sorted(MODULES))
def test_modules_are_small(module):
    """No module over MAX_LINES lines of code: a bigger one is two concepts.  Docstrings do
    not count: the spec sheets the style asks for must not push a module to a cut."""
    n = code_lines(MODULES[module].read_text())
    assert n <= MAX_LINES, f"{MODULES[module]} has {n} lines of code (at most {MAX_LINES})"


def test_protocol_runs_reexports_nothing_of_files():
    """The files layer's helpers are imported from ``anticipate.files``, where a newcomer
    finds them: ``anticipate.protocol.runs`` (run directories) hands out none of them."""
    from anticipate import files
    from anticipate.protocol import runs

    own = {n for n, v in vars(files).items() if not n.startswith("_")
           and getattr(v, "__module__", None) == files.__name__}
    shared = sorted(own & set(vars(runs)))
    assert not shared, f"anticipate.protocol.runs re-exports {shared} of anticipate.files"


# ------------------------------------------------------------------------ the layer table

def _layers() -> list[tuple[int, str, str]]:
    """(rank, package, what) of every package, lowest layer first, in RANKS' order."""
    return [(r, p, WHAT[p]) for p, r in sorted(RANKS.items(), key=lambda kv: kv[1])]


def layer_text() -> str:
    """The table as the package docstring shows it: a literal block."""
    rows = _layers()
    width = max(len(p) - len("anticipate.") for _, p, _ in rows)
    lines = [_DOC_HEAD, "and the layers below it (generated from tests/test_layers.py)::", ""]
    last = None
    indent = " " * (4 + 4 + width + 2)
    for r, p, what in rows:
        head = f"    {'' if r == last else r:<3} {p[len('anticipate.'):]:<{width}}  "
        lines += textwrap.wrap(what, 99, initial_indent=head, subsequent_indent=indent)
        last = r
    lines.append(f"    {max(RANKS.values()) + 1:<3} {'anticipate':<{width}}  the public names, "
                 "imported on first use")
    return "\n".join(lines)


def layer_markdown() -> str:
    """The table as ``docs/api/index.md`` shows it: each package linked to its page."""
    pages = API_INDEX.parent
    out = [_MD_BEGIN, "", "| layer | package | what |", "|---|---|---|"]
    for r, p, what in _layers():
        page = pages / f"{p[len('anticipate.'):].lstrip('_')}.md"
        name = f"[`{p}`]({page.name})" if page.exists() else f"`{p}`"
        out.append(f"| {r} | {name} | {what.replace('``', '`')} |")
    out += ["", _MD_END]
    return "\n".join(out)


def _docstring_block(text: str) -> tuple[int, int]:
    """Where the layer table is in the package's source: from its head line to the blank
    line after the literal block."""
    start = text.index(_DOC_HEAD)
    end = text.index("\n\n", text.index("::\n\n", start) + 4)
    return start, end


def _markdown_block(text: str) -> tuple[int, int]:
    return text.index(_MD_BEGIN), text.index(_MD_END) + len(_MD_END)


def test_every_package_of_the_table_says_what_it_is():
    assert set(WHAT) == set(RANKS), (
        f"RANKS and WHAT differ in {sorted(set(WHAT) ^ set(RANKS))}: give each package of "
        "RANKS one line in WHAT, then run python tests/test_layers.py --write")


@pytest.mark.parametrize("path,block,table", [
    (DOCSTRING, _docstring_block, layer_text),
    (API_INDEX, _markdown_block, layer_markdown),
])
def test_the_layer_table_has_one_source(path, block, table):
    """The package docstring and the API index show this test's layer table, as written."""
    text = path.read_text()
    a, b = block(text)
    assert text[a:b] == table(), (f"{path} shows another layer table than tests/test_layers.py;"
                                  " run python tests/test_layers.py --write")


def write_tables() -> None:
    """Rewrite the layer table in the package docstring and the API index."""
    for path, block, table in ((DOCSTRING, _docstring_block, layer_text),
                               (API_INDEX, _markdown_block, layer_markdown)):
        text = path.read_text()
        a, b = block(text)
        path.write_text(text[:a] + table() + text[b:])


if __name__ == "__main__":
    import sys

    if sys.argv[1:] != ["--write"]:
        sys.exit("usage: python tests/test_layers.py --write  (rewrites the layer tables)")
    write_tables()
