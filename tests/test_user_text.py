"""What a user reads names what a user has: the install lines install this project, and no
text points at files outside the repository.

The distribution on the package index is ``anticipate-khepera`` (``anticipate`` there is an
unrelated project); the import name and the command stay ``anticipate``.  Every ``pip
install`` line of the README, the docs, the examples and the package's own messages either
installs that distribution (``"anticipate-khepera[gym]"``), installs the checkout (``-e
".[docs]"``, ``.``), or names a third-party tool that is not this project.  And no
user-facing text (the package's docstrings, help and messages, the docs, the README, the
shipped study files that figure labels come from) cites the design notes (``SPEC``) or the
development machines' ``../shared`` folder.
"""

from __future__ import annotations

import argparse
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DISTRIBUTION = "anticipate-khepera"

#: user-facing text: every file under these (and the README)
TEXT_SUFFIXES = {".py", ".md", ".toml", ".txt", ".css", ".yml", ".cff"}


def _files(*roots: str) -> list[Path]:
    out: list[Path] = []
    for r in roots:
        p = ROOT / r
        if p.is_file():
            out.append(p)
        else:
            out += sorted(f for f in p.rglob("*") if f.is_file() and f.suffix in TEXT_SUFFIXES
                          and "egg-info" not in str(f) and "__pycache__" not in f.parts)
    return out


def _pip_lines(path: Path) -> list[tuple[int, str]]:
    """``(line number, what follows "pip install" on the line)`` for every such line."""
    found = []
    for n, line in enumerate(path.read_text(encoding="utf-8").splitlines(), 1):
        for m in re.finditer(r"pip install (.*)", line):
            # the command ends with its code span, its string or its sentence
            found.append((n, re.split(r"`|\)|;|, | then | and | or ", m.group(1))[0]))
    return found


#: a word that names a distribution beginning with "anticipate", with its extras
_OURS = re.compile(r"(?<![\w./-])(anticipate[\w.-]*)(\[[^\]]*\])?")


def _install_files() -> list[Path]:
    return _files("README.md", "docs", "examples", "src")


def test_the_distribution_name_is_the_one_in_pyproject():
    text = (ROOT / "pyproject.toml").read_text()
    assert re.search(rf'^name = "{DISTRIBUTION}"$', text, re.M)


@pytest.mark.parametrize("path", _install_files(), ids=lambda p: str(p.relative_to(ROOT)))
def test_every_pip_install_line_names_this_distribution(path):
    """A ``pip install`` that installs this project names ``anticipate-khepera[...]`` (or the
    checkout, ``-e ".[docs]"``, or a built wheel), never the index's unrelated ``anticipate``;
    a line that installs a third-party tool (``optuna-dashboard``) names no anticipate."""
    for n, args in _pip_lines(path):
        for m in _OURS.finditer(args):
            name = m.group(1).rstrip(".")
            assert name == DISTRIBUTION or name.startswith("anticipate_khepera-"), \
                f"{path.relative_to(ROOT)}:{n}: pip install {args.strip()!r} names {name!r}"


def test_the_pages_that_install_extras_name_the_distribution():
    """The install lines the README and the env and study pages give are the chosen name's."""
    for page in ("README.md", "docs/python.md", "docs/studies.md", "docs/env.md"):
        assert f'pip install "{DISTRIBUTION}[' in (ROOT / page).read_text(), page


#: what a user-facing text must not say: the design notes, the development machines' folder
FORBIDDEN = re.compile(r"\bSPEC\b|\.\./shared|\bshared/(bench|notes|data)\b")


@pytest.mark.parametrize("path", _files("README.md", "docs", "src", "mkdocs.yml"),
                         ids=lambda p: str(p.relative_to(ROOT)))
def test_no_user_facing_text_points_outside_the_repository(path):
    """Docstrings, help, messages, pages, and the study files figure labels are made from."""
    for n, line in enumerate(path.read_text(encoding="utf-8").splitlines(), 1):
        assert not FORBIDDEN.search(line), f"{path.relative_to(ROOT)}:{n}: {line.strip()}"


def test_the_command_line_help_points_nowhere_outside(capsys):
    """``anticipate --help`` and each command's ``--help`` in plain text: no SPEC, no reST
    double backticks."""
    from anticipate.cli import build_parser

    def helps(parser) -> list[str]:  # the parser's help and every subcommand's, nested
        out = [parser.format_help()]
        for action in parser._actions:
            if isinstance(action, argparse._SubParsersAction):
                for sub in action.choices.values():
                    out += helps(sub)
        return out

    for text in helps(build_parser()):
        assert not FORBIDDEN.search(text), text[:200]
        assert "``" not in text, text[:200]


def test_version(capsys):
    """``anticipate --version`` prints the installed version and exits 0."""
    from anticipate import __version__
    from anticipate.cli import main

    assert main(["--version"]) == 0
    assert capsys.readouterr().out.strip() == f"anticipate {__version__}"


def test_the_project_cites_the_paper():
    """CITATION.cff parses and cites the paper (its DOI); the README and the docs home carry
    the reference and its BibTeX; the LICENSE is the MIT text pyproject declares."""
    yaml = pytest.importorskip("yaml")
    doi = "10.1007/978-3-540-30217-9_94"
    cff = yaml.safe_load((ROOT / "CITATION.cff").read_text(encoding="utf-8"))
    assert cff["cff-version"] == "1.2.0"
    assert [r["doi"] for r in cff["references"]] == [doi]
    assert cff["preferred-citation"]["doi"] == doi
    for page in ("README.md", "docs/index.md"):
        text = (ROOT / page).read_text(encoding="utf-8")
        assert doi in text and "@inproceedings{" in text and "Sebag" in text, page
    assert (ROOT / "LICENSE").read_text().startswith("MIT License")
    assert 'license = "MIT"' in (ROOT / "pyproject.toml").read_text()


def test_ci_installs_the_wheel_as_the_install_page_says():
    """The install page's wheel lines are the ones .ci/wheel runs (build with ``pip wheel
    --no-deps``, install with ``[gym]`` outside the checkout, then the first commands)."""
    ci = (ROOT / ".ci" / "wheel").read_text()
    page = (ROOT / "docs" / "getting-started.md").read_text()
    assert "pip wheel --no-deps --wheel-dir dist ." in page and "pip wheel" in ci
    assert "--no-deps" in ci and '"$WHEEL[gym]"' in ci and "mktemp -d" in ci
    for command in ("--version", "study --list", "reproduce --scale quick"):
        assert f'"$BIN/anticipate" {command}' in ci, command
    assert ".ci/wheel" in (ROOT / ".ci" / "run").read_text()
