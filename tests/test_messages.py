"""Messages never suggest an option the command lacks.

Every string literal in ``src/anticipate`` that names a ``--flag`` (docstrings and the help
texts of the parser aside) is collected from the source:

- every flag it names is an option of some subcommand of ``anticipate.cli.build_parser()``
  (a flag of another tool, inside backticks such as ```ray start --head```, aside);
- a string in ``studies/`` names only options that both ``study`` and ``calibrate`` have (a
  calibration runs the studies' code), one in ``calibration/`` only options of ``calibrate``;
- a string in a command module (``cli/``) names only options of every command that reaches
  its function (from the command's ``func``, through the module's own calls).

The pieces of ``protocol`` that a study shares with ``evolve`` (:func:`prepare_out`,
:func:`prepare_run_dir`) are checked by running them as a study does, and a study whose job
finds another run in its directory says so without advising ``--force`` or ``--resume``.
"""

from __future__ import annotations

import argparse
import ast
import re
from pathlib import Path

import pytest

from anticipate import config as config_mod
from anticipate import files
from anticipate.cli import build_parser, main
from anticipate.protocol import runs
from anticipate.studies import executors, jobs, runner, spec
from support import tiny_study

PKG = Path(__file__).resolve().parents[1] / "src" / "anticipate"
FLAG = re.compile(r"(?<![\w-])--[a-z][a-z0-9-]*")
#: a command of another tool quoted in a message: its flags are that tool's
FOREIGN = re.compile(r"`(?!anticipate )[a-z][^`]*`")

TINY = tiny_study(archs=["aaa"], runs=1, frozen_control=False)


# ----------------------------------------------------------------------------- the parser

def _subcommands(parser: argparse.ArgumentParser, prefix: str = ""):
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for name, sub in action.choices.items():
                path = f"{prefix} {name}".strip()
                yield path, sub
                yield from _subcommands(sub, path)


def _options(parser: argparse.ArgumentParser) -> set[str]:
    return {o for a in parser._actions for o in a.option_strings if o.startswith("--")}


PARSER = build_parser()
TOP = _options(PARSER)  # --debug, --help: allowed before any command
SUBS = dict(_subcommands(PARSER))
OPTIONS = {path: _options(p) | TOP for path, p in SUBS.items()}
ALL_OPTIONS = set().union(*OPTIONS.values())
#: (module, function name) -> the commands whose ``func`` it is
FUNCS: dict[tuple[str, str], set[str]] = {}
for _path, _p in SUBS.items():
    _f = _p._defaults.get("func")
    if _f is not None:
        FUNCS.setdefault((_f.__module__, _f.__name__), set()).add(_path)


# ----------------------------------------------------------------------------- the source

def _flags(text: str) -> list[str]:
    return FLAG.findall(FOREIGN.sub("", text))


def _module(path: Path) -> str:
    parts = path.relative_to(PKG.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _messages(path: Path) -> list[tuple[int, str | None, str]]:
    """(line, top-level function or None, text) of every string literal in ``path`` that names
    a flag: docstrings, the arguments of ``add_argument``/``add_parser`` and the operands of
    comparisons left out."""
    tree = ast.parse(path.read_text())
    skip: set[int] = set()
    for node in ast.walk(tree):
        if isinstance(node, (ast.Module, ast.ClassDef, ast.FunctionDef, ast.AsyncFunctionDef)):
            body = node.body
            if body and isinstance(body[0], ast.Expr) and isinstance(body[0].value, ast.Constant):
                skip.add(id(body[0].value))
        if (isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute)
                and node.func.attr in ("add_argument", "add_parser")):
            skip.update(id(n) for n in ast.walk(node))
        if isinstance(node, ast.Compare):  # ``flag != "--archs"``: a test, not a message
            skip.update(id(n) for n in (node.left, *node.comparators))
    found = []

    def visit(node: ast.AST, func: str | None) -> None:
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)) and func is None:
            func = node.name
        if (isinstance(node, ast.Constant) and isinstance(node.value, str)
                and id(node) not in skip and _flags(node.value)):
            found.append((node.lineno, func, node.value))
        for child in ast.iter_child_nodes(node):
            visit(child, func)

    visit(tree, None)
    return found


def _reached(path: Path) -> dict[str, set[str]]:
    """For each top-level function of a command module, the commands that reach it: from
    each command's ``func``, through the names of the module's functions its body uses."""
    tree = ast.parse(path.read_text())
    defs = {n.name: n for n in tree.body if isinstance(n, (ast.FunctionDef, ast.AsyncFunctionDef))}
    uses = {name: {n.id for n in ast.walk(d) if isinstance(n, ast.Name) and n.id in defs}
            for name, d in defs.items()}
    module = _module(path)
    reached: dict[str, set[str]] = {name: set() for name in defs}
    for (mod, func), commands in FUNCS.items():
        if mod != module:
            continue
        todo, seen = [func], set()
        while todo:
            f = todo.pop()
            if f in seen or f not in defs:
                continue
            seen.add(f)
            reached[f] |= commands
            todo.extend(uses[f])
    return reached


SOURCES = sorted(PKG.rglob("*.py"))
MESSAGES = [(p, line, func, text) for p in SOURCES for line, func, text in _messages(p)]


def _allowed(path: Path, func: str | None, reached: dict[str, set[str]]) -> tuple[str, set[str]]:
    """What the strings of ``func`` in ``path`` may name, and who says so."""
    rel = path.relative_to(PKG).as_posix()
    if rel.startswith("studies/"):
        return "study and calibrate", OPTIONS["study"] & OPTIONS["calibrate"]
    if rel.startswith("calibration/"):
        return "calibrate", OPTIONS["calibrate"]
    if rel.startswith("cli/") and func is not None and reached.get(func):
        commands = sorted(reached[func])
        return " and ".join(commands), set.intersection(*(OPTIONS[c] for c in commands))
    return "some command", ALL_OPTIONS


def _wrong(path: Path, messages) -> list[str]:
    reached = _reached(path) if path.relative_to(PKG).parts[0] == "cli" else {}
    bad = []
    for line, func, text in messages:
        who, allowed = _allowed(path, func, reached)
        for flag in _flags(text):
            if flag not in allowed:
                bad.append(f"{path.relative_to(PKG)}:{line} ({func}): {flag} is not an option "
                           f"of {who}: {text!r}")
    return bad


def test_messages_are_collected():
    """The collection sees the messages it should: the study's, evolve's, the executors'."""
    texts = [t for _, _, _, t in MESSAGES]
    assert any("choose another --out" in t for t in texts)
    assert any("--executor ray needs Ray" in t for t in texts)
    assert sum(1 for p, *_ in MESSAGES if p.parent.name == "cli") > 30
    assert {"study", "calibrate", "evolve", "reproduce"} <= set(OPTIONS)


@pytest.mark.parametrize("path", SOURCES, ids=lambda p: p.relative_to(PKG).as_posix())
def test_every_flag_a_message_names_is_an_option_of_its_command(path):
    bad = _wrong(path, [(line, func, text) for p, line, func, text in MESSAGES if p == path])
    assert not bad, "\n".join(bad)


def test_the_check_can_fail():
    """A study module advising --force, a command advising another command's flag and a flag
    no command has are each reported; a quoted command of another tool is not."""
    cli = PKG / "cli" / "study.py"
    runner_py = PKG / "studies" / "runner.py"
    assert _wrong(runner_py, [(1, "f", "choose another --out, or pass --force")])
    assert _wrong(cli, [(1, "cmd_study", "pass --resume to continue it")])
    assert not _wrong(cli, [(1, "cmd_study", "pass --runs 3")])
    assert _wrong(PKG / "protocol" / "runs.py", [(1, "f", "pass --frobnicate")])
    assert not _wrong(PKG / "studies" / "executors" / "ray.py",
                      [(1, "f", "`ray start --head` first")])
    assert _reached(PKG / "cli" / "run.py")["_evolve"] == {"evolve"}


# ------------------------------------------------------------- what a study gets from protocol

STUDY_OPTIONS = OPTIONS["study"] & OPTIONS["calibrate"]


def _advice(e: pytest.ExceptionInfo) -> set[str]:
    return set(_flags(str(e.value)))


def test_a_study_s_output_directory_checks_advise_only_its_options(tmp_path):
    """prepare_out as a study calls it (no --force to advise) and prepare_run_dir as a job
    calls it (no --resume, no --force); as evolve calls them they still advise --force."""
    foreign = tmp_path / "foreign"
    foreign.mkdir()
    (foreign / "notes.txt").write_text("mine\n")
    with pytest.raises(files.RunError) as e:
        runs.prepare_out(foreign, runner.OWN_FILES, False, "study", can_force=False)
    assert _advice(e) <= STUDY_OPTIONS, e.value
    with pytest.raises(files.RunError, match="pass --force") as e:
        runs.prepare_out(foreign, runner.OWN_FILES, False, "study")
    cfg = config_mod.load_config("quick")
    other = config_mod.to_toml(config_mod.with_overrides(cfg, {"run.seed": 9}))
    job = tmp_path / "job"
    job.mkdir()
    (job / "config.toml").write_text(other)
    for d in (job, foreign):
        with pytest.raises(files.RunError) as e:
            runs.prepare_run_dir(d, config_mod.to_toml(cfg), resume=True, force=False,
                                 options=False)
        assert _advice(e) <= STUDY_OPTIONS and "delete that directory" in str(e.value), e.value
        with pytest.raises(files.RunError, match="--force"):
            runs.prepare_run_dir(d, config_mod.to_toml(cfg), resume=True, force=False)


def test_a_job_resumes_by_itself(monkeypatch, tmp_path):
    """A study's job evolves with resume=True (whether or not its config.toml is there yet:
    another process may write it between a look and the run) and option-free messages."""
    study = spec.load_study(_tiny(tmp_path))
    _, planned = runner.plan(study, tmp_path / "out")
    job = next(iter(planned.values()))
    seen = {}

    def evolve_batch(cfgs, outs, **kw):
        seen.update(kw)
        raise RuntimeError("stop here")

    monkeypatch.setattr(jobs, "ensure_compiled", lambda *a, **k: False)
    from anticipate.protocol import experiments
    monkeypatch.setattr(experiments, "evolve_batch", evolve_batch)
    with pytest.raises(RuntimeError, match="stop here"):
        jobs.run_job(job)
    assert seen["resume"] is True and seen["options"] is False


def _tiny(d: Path) -> Path:
    p = d / "tiny.toml"
    p.write_text(TINY)
    return p


def test_a_study_whose_job_finds_another_run_names_no_missing_option(tmp_path, capsys):
    """A job directory holding another run's config.toml: the study exits 2 with one line
    that names the job and tells to delete that directory; it advises no --force or
    --resume, which `anticipate study` does not have."""
    f, out = _tiny(tmp_path), tmp_path / "out"
    study = spec.load_study(f)
    runner.StudyRun(study, out, executors.get_executor("local", 1), False).close()
    _, planned = runner.plan(study, out.resolve())
    job = Path(next(iter(planned.values())).run_dir)
    job.mkdir(parents=True)
    cfg = config_mod.load_config("quick")
    (job / "config.toml").write_text(config_mod.to_toml(config_mod.with_overrides(
        cfg, {"run.seed": 9})))
    assert main(["study", str(f), "--out", str(out), "--workers", "1", "--quiet"]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "1 of 1 jobs failed" in err and "holds a different run" in err, err
    assert "delete that directory" in err, err
    assert set(_flags(err)) <= OPTIONS["study"], err
