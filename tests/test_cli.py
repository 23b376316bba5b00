"""The command line as a whole: every subcommand the parser defines is listed by
``anticipate --help`` and answers its own ``--help``; the command modules import one leaf module
(cli.common) and no import is guarded by ``except ImportError``, so a broken import fails loudly
instead of silently dropping commands; ``--help`` loads no numba."""

from __future__ import annotations

import argparse
import ast
import re
import subprocess
import sys
from pathlib import Path

import pytest

from anticipate.cli import build_parser, main
from anticipate.cli import common as cli_common

SRC = Path(__file__).resolve().parents[1] / "src" / "anticipate" / "cli"
GROUPS = ("run.py", "watch.py", "study.py", "calibrate.py", "kernel.py")


def _commands(parser: argparse.ArgumentParser,
              prefix: tuple[str, ...] = ()) -> list[tuple[str, ...]]:
    """Every (sub)command path the parser defines, read from its subparsers actions."""
    found = []
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for name, sub in action.choices.items():
                found.append((*prefix, name))
                found.extend(_commands(sub, (*prefix, name)))
    return found


COMMANDS = _commands(build_parser())


def test_the_parser_defines_the_documented_commands():
    """The command groups together define all thirteen commands."""
    top = {c[0] for c in COMMANDS}
    assert top == {"config", "evolve", "compile", "bench", "longrun", "trajectories", "reproduce",
                   "plot", "study", "calibrate", "report", "monitor", "animate"}
    assert ("config", "show") in COMMANDS


def test_help_lists_every_subcommand(capsys):
    assert main(["--help"]) == 0
    out = capsys.readouterr().out
    for path in COMMANDS:
        if len(path) == 1:
            assert re.search(rf"^ +{path[0]}( |$)", out, re.M), (path, out)


@pytest.mark.parametrize("path", COMMANDS, ids=" ".join)
def test_each_subcommand_help_exits_0(capsys, path):
    assert main([*path, "--help"]) == 0
    out = capsys.readouterr().out
    assert out.startswith(f"usage: anticipate {' '.join(path)}"), out


def test_help_runs_as_a_module_and_loads_no_numba():
    """``python -m anticipate.cli`` works (the tests drive it), and --help imports no kernel."""
    code = ("import sys, runpy\n"
            "sys.argv = ['anticipate', '--help']\n"
            "try:\n    runpy.run_module('anticipate.cli', run_name='__main__')\n"
            "except SystemExit as e:\n    assert e.code == 0, e.code\n"
            "print('numba loaded:', 'numba' in sys.modules)\n")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stderr
    assert "longrun" in r.stdout and "reproduce" in r.stdout
    assert "numba loaded: False" in r.stdout


def _imports(path: Path) -> list[str]:
    mods = []
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            mods += [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom) and node.module:
            mods += [node.module] + [f"{node.module}.{a.name}" for a in node.names]
    return mods


def test_no_import_cycle_between_the_command_modules():
    """cli -> each command group -> cli.common, never back: cli.common is a leaf, and a group
    imports no other group."""
    common = _imports(SRC / "common.py")
    assert not any(m.startswith("anticipate.cli") for m in common)
    for f in GROUPS:
        mods = {m for m in _imports(SRC / f) if m.startswith("anticipate.cli")}
        assert mods <= {"anticipate.cli.common"} | {f"anticipate.cli.common.{n}"
                                                    for n in dir(cli_common)}, (f, mods)
    frame = _imports(SRC / "__init__.py")
    assert {f"anticipate.cli.{g[:-3]}" for g in GROUPS} <= set(frame)


@pytest.mark.parametrize("name", ["__init__.py", "common.py", *GROUPS])
def test_no_guarded_import(name):
    """An import inside try/except silently drops what it imports when it breaks."""
    for node in ast.walk(ast.parse((SRC / name).read_text())):
        if isinstance(node, ast.Try):
            body = [n for stmt in node.body for n in ast.walk(stmt)]
            assert not any(isinstance(n, (ast.Import, ast.ImportFrom)) for n in body), \
                f"{name}:{node.lineno}: an import inside try"


def test_exit_codes_are_defined_once():
    """One source: cli.common; cli uses the same objects."""
    from anticipate import cli

    assert (cli.EXIT_USAGE, cli.EXIT_INTERRUPTED, cli.EXIT_TERMINATED) == (2, 130, 143)
    assert cli.UserError is cli_common.UserError and cli.Terminated is cli_common.Terminated
    for f in ("__init__.py", *GROUPS):
        tree = ast.parse((SRC / f).read_text())
        assigned = {t.id for n in ast.walk(tree) if isinstance(n, ast.Assign)
                    for t in n.targets if isinstance(t, ast.Name)}
        assert not assigned & {"EXIT_USAGE", "EXIT_INTERRUPTED", "EXIT_TERMINATED"}, f


def test_compile_reports_every_variant_as_json(capsys):
    """`anticipate compile --json`: the last line names each variant it compiled or found in
    the cache, both lane modes of each architecture."""
    import json

    assert main(["compile", "--archs", "reactive", "--json"]) == 0
    last = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert last["compile_s"] >= 0
    kinds = {(k["arch"], k["lanes"], k["precision"], k["model"]) for k in last["kernels"]}
    assert kinds == {("reactive", "all", "float32", "curve"),
                     ("reactive", "narrow", "float32", "curve")}
    assert main(["compile", "--archs", "reactive", "--json"]) == 0  # now all cached
    again = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert all(k["cached"] for k in again["kernels"])


@pytest.mark.parametrize("argv, what", [
    (["compile", "--archs", "aaaa"], "did you mean 'aaa'"),
    (["compile", "--precision", "float16"], "--precision"),
    (["compile", "--models", "lidar"], "--models"),
])
def test_compile_refuses_bad_lists_in_one_line(capsys, argv, what):
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert what in err and len(err.splitlines()) == 1
