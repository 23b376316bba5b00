"""Where the data files are: the real-robot tables a config names by file name.

The real Khepera IR tables (``khepera-wall.sample``, ``khepera-scylinder.sample``) come from
evorobotpy2 (folder ``xdiscrim/``) under its own licence: they are never part of this
project, and a setting may name them by file name alone (``sensors.table_file =
"khepera-wall.sample"``).  Such a name is looked up in, in this order:

1. the folders of the environment variable ``ANTICIPATE_DATA`` (one folder, or several
   separated by ``os.pathsep``: ``:`` on Linux and macOS, ``;`` on Windows) -- the rule;
2. ``./data`` in the current directory;
3. the ``data`` folder of a ``shared`` folder beside the source checkout
   (``src/anticipate/`` two levels below it), when the package runs from one.

A path that exists as given is used as given (relative to the current directory); one that
does not, and is not absolute, is looked up in those folders (first the path, then its file
name).  A missing file is a one-line :class:`~anticipate.files.RunError` naming the file,
the folders searched, and where the file comes from.

A leaf module: it imports only the standard library at the top (its error class is imported
when it is raised).
"""

from __future__ import annotations

import os
from pathlib import Path

__all__ = ["ENV_VAR", "SOURCES", "env_dirs", "fallback_dirs", "find", "locate",
           "missing_message", "origin", "resolve", "search_dirs"]

#: the environment variable naming the data folder(s)
ENV_VAR = "ANTICIPATE_DATA"

#: where each known data file comes from (project, folder in it)
SOURCES: dict[str, tuple[str, str]] = {
    "khepera-wall.sample": ("evorobotpy2", "xdiscrim/"),
    "khepera-scylinder.sample": ("evorobotpy2", "xdiscrim/"),
}


def _checkout_root() -> Path | None:
    """The repository root when this module runs from a source checkout (``src/anticipate``
    below a folder holding ``pyproject.toml``), else None (an installed package)."""
    here = Path(__file__).resolve()
    root = here.parents[2]
    if here.parent.name == "anticipate" and here.parents[1].name == "src" \
            and (root / "pyproject.toml").is_file():
        return root
    return None


def env_dirs() -> list[Path]:
    """The folders ``ANTICIPATE_DATA`` names, in order (none when it is unset or empty)."""
    value = os.environ.get(ENV_VAR, "")
    return [Path(p).expanduser() for p in value.split(os.pathsep) if p.strip()]


def fallback_dirs() -> list[Path]:
    """The folders searched after ``ANTICIPATE_DATA``: ``./data``, then the ``data`` folder
    of a ``shared`` folder beside a source checkout."""
    dirs = [Path.cwd() / "data"]
    root = _checkout_root()
    if root is not None:
        dirs.append(root.parent / "shared" / "data")
    return dirs


def search_dirs() -> list[Path]:
    """Every folder a data file is looked up in, in order: ``ANTICIPATE_DATA``'s, then
    :func:`fallback_dirs`' (each once)."""
    out: list[Path] = []
    for d in [*env_dirs(), *fallback_dirs()]:
        if d not in out:
            out.append(d)
    return out


def find(name: str | Path) -> Path | None:
    """The first ``DIR/name`` of :func:`search_dirs` that exists, else the first
    ``DIR/<file name of name>``; None when neither is anywhere."""
    rel = Path(name)
    tries = [rel] if rel.name == str(rel) else [rel, Path(rel.name)]
    for t in tries:
        for d in search_dirs():
            p = d / t
            if p.exists():
                return p
    return None


def locate(path_setting: str | Path) -> Path | None:
    """The file a path setting means: the path itself when it exists as given, else (not
    absolute) :func:`find`'s; None when it is nowhere."""
    if not str(path_setting).strip():
        return None
    p = Path(path_setting).expanduser()
    if p.exists():
        return p
    return None if p.is_absolute() else find(p)


def origin(name: str | Path) -> str | None:
    """Where a known data file comes from (``evorobotpy2, folder xdiscrim/, file
    khepera-wall.sample``), by its file name; None for a file this module does not know."""
    n = Path(name).name
    if n not in SOURCES:
        return None
    project, folder = SOURCES[n]
    return f"{project}, folder {folder}, file {n}"


def missing_message(path_setting: str | Path) -> str:
    """One line: which file is missing, where it was looked for, where it comes from."""
    p = Path(path_setting).expanduser()
    if p.is_absolute():
        where = "the path does not exist"
    else:
        env = ", ".join(str(d) for d in env_dirs()) or f"{ENV_VAR} (not set)"
        looked = [f"{Path.cwd()} (as given)", env, *(str(d) for d in fallback_dirs())]
        where = "looked in " + ", ".join(looked)
    src = origin(p)
    if src:
        fix = f"it comes from {src}; put it in a folder named by {ENV_VAR}"
    elif p.is_absolute():
        fix = "check the path"
    else:
        fix = f"give its path, or put it in a folder named by {ENV_VAR}"
    return f"data file {path_setting} not found ({where}); {fix}"


def resolve(path_setting: str | Path) -> Path:
    """The file a path setting means (:func:`locate`); a one-line
    :class:`~anticipate.files.RunError` (:func:`missing_message`) when it is nowhere."""
    p = locate(path_setting)
    if p is None:
        from anticipate.files import RunError

        raise RunError(missing_message(path_setting))
    return p
