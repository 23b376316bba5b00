"""One door for each thing: the copies that were folded into one place stay folded.

Each test reads ``src/`` as text and syntax trees (nothing is imported, no kernel is
compiled) and names the one place a thing lives, so a copy that comes back fails here:

- the single env's sensor loop, and NumPy's PCG64 and ziggurat sampler: the vector env's
  compiled step (``envs._lanes``) and ``sim.rng``, no second copy in ``envs/``
- the env's sense adapter (with or without the scratch of normals): gone
- a figure's DPI and its savers: ``viz.style``
- ``studies.scenarios`` reads ``studies.tables`` through its public names
- ``protocol.runs`` hands out nothing of ``anticipate.files``
- results.csv's schema: ``studies.results`` (one list, no slice of it elsewhere)
- the timing of phases (seconds and robot-steps): ``console.PhaseTimer``
- "did you mean": ``console.did_you_mean`` and ``console.closest``
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

PKG = Path(__file__).resolve().parents[1] / "src" / "anticipate"


def _rel(path: Path) -> str:
    return path.relative_to(PKG).as_posix()


SOURCES = {_rel(p): p.read_text() for p in sorted(PKG.rglob("*.py"))}
TREES = {name: ast.parse(text) for name, text in SOURCES.items()}


def _defined(tree: ast.AST) -> set[str]:
    """The names of every function and class defined in ``tree``, at any depth."""
    return {n.name for n in ast.walk(tree)
            if isinstance(n, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef))}


def _assigned(tree: ast.Module) -> set[str]:
    """The names assigned at the top of a module."""
    out = set()
    for node in tree.body:
        targets = (node.targets if isinstance(node, ast.Assign)
                   else [node.target] if isinstance(node, ast.AnnAssign) else [])
        out |= {t.id for t in targets if isinstance(t, ast.Name)}
    return out


def _where_defined(name: str) -> list[str]:
    return [m for m, t in TREES.items() if name in _defined(t)]


def _where_assigned(name: str) -> list[str]:
    return [m for m, t in TREES.items() if name in _assigned(t)]


def _calls(node: ast.AST, name: str) -> bool:
    """Whether ``node`` holds ``name() - x`` (``name`` called bare or as an attribute)."""
    for n in ast.walk(node):
        if isinstance(n, ast.BinOp) and isinstance(n.op, ast.Sub) and isinstance(n.left, ast.Call):
            f = n.left.func
            if (f.attr if isinstance(f, ast.Attribute) else getattr(f, "id", None)) == name:
                return True
    return False


def _strings(tree: ast.AST) -> list[tuple[int, str]]:
    """Every string constant of ``tree`` but its docstrings, with its line."""
    docs = set()
    for n in ast.walk(tree):
        if isinstance(n, (ast.Module, ast.ClassDef, ast.FunctionDef, ast.AsyncFunctionDef)):
            if n.body and isinstance(n.body[0], ast.Expr) \
                    and isinstance(n.body[0].value, ast.Constant):
                docs.add(id(n.body[0].value))
    return [(n.lineno, n.value) for n in ast.walk(tree) if isinstance(n, ast.Constant)
            and isinstance(n.value, str) and id(n) not in docs]


def _imports_from(tree: ast.AST, module: str) -> list[str]:
    """The names ``tree`` imports with ``from module import ...``."""
    return [a.name for n in ast.walk(tree) if isinstance(n, ast.ImportFrom)
            and n.module == module for a in n.names]


# ------------------------------------------------------------------------------- the envs

@pytest.mark.parametrize("name", ["_curve_readings", "_table_readings", "_noisy",
                                  "_move_and_test"])
def test_the_single_env_has_no_sensor_loop_of_its_own(name):
    """The single env is a batch of one on the vector env's compiled step: the kernel's
    sensing and moves, not a copy of them."""
    assert not [m for m in _where_defined(name) if m.startswith("envs/")], name


def test_numpys_pcg64_and_ziggurat_live_in_sim_rng_alone():
    rng = _defined(TREES["sim/rng.py"])
    assert {"pcg_next64", "pcg_double", "pcg_normal", "pcg_draws"} <= rng
    for m, tree in TREES.items():
        if m.startswith("envs/"):
            assert not (_defined(tree) & rng), f"{m} copies {sorted(_defined(tree) & rng)}"
            assert "ziggurat" not in " ".join(s for _, s in _strings(tree)).lower() \
                and "numba.np.random" not in SOURCES[m], f"{m}: the ziggurat's tables"


@pytest.mark.parametrize("name", ["_sense_adapter", "_sense_without_scratch",
                                  "_sense_with_scratch"])
def test_the_sense_adapter_is_gone(name):
    assert not _where_defined(name), name


# ------------------------------------------------------------------------------ the figures

def test_one_dpi_and_one_set_of_savers():
    """DPI and the savers of a figure are viz.style's: plots, study and monitor figures and
    the calibration report save through them."""
    assert _where_assigned("DPI") == ["viz/style.py"]
    for name in ("_save", "save_png", "save_figure"):
        assert [m for m in _where_defined(name) if m != "viz/style.py"] == [], name
    assert {"save_png", "save_figure"} <= _defined(TREES["viz/style.py"])


# ---------------------------------------------------------------- studies, runs, results.csv

def test_scenarios_reads_tables_through_public_names():
    tree = TREES["studies/scenarios.py"]
    private = [n for n in _imports_from(tree, "anticipate.studies.tables") if n.startswith("_")]
    private += [n.attr for n in ast.walk(tree) if isinstance(n, ast.Attribute)
                and isinstance(n.value, ast.Name) and n.value.id == "tables"
                and n.attr.startswith("_")]
    assert not private, f"studies/scenarios.py uses tables' {private}"


def test_protocol_runs_reexports_nothing_of_files():
    """The runtime side (runs' namespace against files'): tests/test_layers.py."""
    runs = TREES["protocol/runs.py"]
    assert not _imports_from(runs, "anticipate.files"), "runs imports names of files"
    files = _defined(TREES["files.py"]) | _assigned(TREES["files.py"])
    exported = set()
    for node in runs.body:
        if isinstance(node, ast.Assign) and any(getattr(t, "id", "") == "__all__"
                                                for t in node.targets):
            exported = set(ast.literal_eval(node.value))
    assert not (exported & files), f"runs.__all__ hands out {sorted(exported & files)}"


def test_results_csv_has_one_schema():
    """RESULT_KEYS, RESULT_COLUMNS and SCENARIO_COLUMNS are written once, in studies.results,
    and no module cuts a schema of its own out of RESULT_KEYS."""
    for name in ("RESULT_KEYS", "RESULT_COLUMNS", "SCENARIO_COLUMNS"):
        assert _where_assigned(name) == ["studies/results.py"], name
    sliced = [m for m, t in TREES.items() for n in ast.walk(t)
              if isinstance(n, ast.Subscript) and isinstance(n.value, ast.Name)
              and n.value.id in ("RESULT_KEYS", "RESULT_COLUMNS")]
    assert not sliced, f"a slice of results.csv's schema in {sliced}"


# ------------------------------------------------------------------------ console's doors

def test_one_phase_timer():
    """Seconds and robot-steps per phase are timed by console.PhaseTimer alone: no module
    reads the clock and the kernel's step count around a phase by hand."""
    assert _where_defined("PhaseTimer") == ["console.py"]
    assert not _where_defined("_meter") and not _where_defined("_PhaseMeter")
    by_hand = [f"{m}:{f.name}" for m, t in TREES.items() for f in ast.walk(t)
               if isinstance(f, (ast.FunctionDef, ast.AsyncFunctionDef))
               and _calls(f, "perf_counter") and _calls(f, "robot_steps_total")]
    assert not by_hand, f"phases timed by hand in {by_hand}"
    timers = [f"{m}:{c.name}" for m, t in TREES.items() for c in ast.walk(t)
              if isinstance(c, ast.ClassDef) and c.name.endswith(("Meter", "Timer"))]
    assert sorted(timers) == ["console.py:Meter", "console.py:PhaseTimer"], timers


#: a module that words its own hint around console.closest (the rest call did_you_mean)
OWN_WORDING = {"calibration/spec.py"}


def test_did_you_mean_is_consoles():
    """No module but console.py asks difflib for a close name or spells "did you mean";
    one of OWN_WORDING may spell it around the name console.closest found."""
    for m, tree in TREES.items():
        if m == "console.py":
            continue
        assert "difflib" not in SOURCES[m], f"{m} asks difflib itself"
        hints = [line for line, s in _strings(tree) if "did you mean" in s]
        if hints:
            assert m in OWN_WORDING and "closest" in _imports_from(tree, "anticipate.console"), \
                f"{m} words 'did you mean' by hand (line {hints[0]}): use console.did_you_mean"
