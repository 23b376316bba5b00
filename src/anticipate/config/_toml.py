"""TOML in and out for :mod:`anticipate.config`: writing sections with their documentation,
reading text and files with the line of a syntax error, checking a parsed table's section and
key names, and parsing ``--set section.key=value`` items.

Nothing here knows which sections exist; the caller passes its ``SECTIONS``.  What is
written is exactly what :func:`anticipate.config.config_hash` hashes, so every byte of
:func:`render` is part of a stored run's identity.
"""

from __future__ import annotations

import dataclasses
import re
import tomllib
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from anticipate import files
from anticipate.config._settings import (
    ConfigError,
    _allowed,
    _field_names,
    _suggest,
    _unknown_key,
    type_hints,
)

# ---------------------------------------------------------------------------------------------
# writing


def _toml_string(s: str) -> str:
    out = ['"']
    for ch in s:
        if ch == '"':
            out.append('\\"')
        elif ch == "\\":
            out.append("\\\\")
        elif ch in "\b\t\n\f\r":
            out.append({"\b": "\\b", "\t": "\\t", "\n": "\\n", "\f": "\\f", "\r": "\\r"}[ch])
        elif ord(ch) < 0x20 or ord(ch) == 0x7F:
            out.append(f"\\u{ord(ch):04x}")
        else:
            out.append(ch)
    out.append('"')
    return "".join(out)


def _toml_value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        return repr(v)  # shortest round-trip repr; always valid TOML for finite floats
    if isinstance(v, str):
        return _toml_string(v)
    if isinstance(v, tuple):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    raise TypeError(f"cannot write {v!r} as TOML")


def render(sections: Mapping[str, Any], comments: bool) -> list[str]:
    """The lines of ``[name]`` tables for section objects, in the mapping's order; with
    comments, each section has its docstring's first line above it and each key a
    ``# doc [unit]`` and an ``#   allowed: ...`` line.

    Without comments (the canonical form that ``config_hash`` hashes) a setting declared with
    ``since`` is left out while it holds its default, and so is a section left empty."""
    lines: list[str] = []
    for name, section in sections.items():
        fields = [f for f in dataclasses.fields(section)
                  if comments or not _late_default(section, f)]
        if not fields:
            continue
        if comments:
            lines.append(f"# {type(section).__doc__.strip().splitlines()[0]}")
        lines.append(f"[{name}]")
        for f in fields:
            if comments:
                unit = f.metadata["unit"]
                allowed = _allowed(type_hints(type(section))[f.name], f.metadata)
                allowed = allowed.replace("an array of finite numbers", "array of numbers")
                lines.append(f"# {f.metadata['doc']}" + (f" [{unit}]" if unit else ""))
                lines.append(f"#   allowed: {allowed}")
            lines.append(f"{f.name} = {_toml_value(getattr(section, f.name))}")
        lines.append("")
    return lines


def _late_default(section: Any, f: dataclasses.Field) -> bool:
    """A setting added after runs were stored (``since``) that holds its default."""
    return bool(f.metadata.get("since")) and getattr(section, f.name) == f.default


# ---------------------------------------------------------------------------------------------
# reading


_TOML_POS = re.compile(r"\s*\(at line (\d+), column (\d+)\)\s*$")


def parse(text: str, source: str) -> dict[str, Any]:
    """``tomllib.loads``, with a syntax error as a ConfigError naming ``source`` and the line."""
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        msg = str(err)
        m = _TOML_POS.search(msg)
        line = int(m.group(1)) if m else getattr(err, "lineno", None)
        if m:
            msg = f"{msg[: m.start()]} (column {m.group(2)})"
        raise ConfigError("malformed TOML", msg, source=source, line=line) from None


def read_text(path: Path, what: str = "config file",
              allowed: str = "the path of a readable TOML file") -> str:
    """The text of a ``what`` (TOML is UTF-8), or a ConfigError saying why it cannot be read:
    what the path is when it is no regular file of a TOML file's size
    (:func:`anticipate.files.read_input`), the OS's reason, or the line of the first byte that
    is not UTF-8."""
    try:
        data = files.read_input(path, what)
    except files.InputFileError as err:
        raise ConfigError(f"cannot read {what} ({err.reason})", f"allowed: {allowed}",
                          source=str(path)) from None
    except OSError as err:
        raise ConfigError(f"cannot read {what} ({err.strerror or err})", f"allowed: {allowed}",
                          source=str(path)) from None
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as err:
        bad = data[err.start:err.end].hex(" ")
        raise ConfigError(f"cannot read {what} (byte {bad} is not UTF-8)",
                          "allowed: a TOML file, which is UTF-8 text", source=str(path),
                          line=data.count(b"\n", 0, err.start) + 1) from None


def section_changes(
    d: Mapping[str, Any], sections: Mapping[str, type], source: str | None
) -> dict[str, dict[str, Any]]:
    """``{section: {key: value}}`` of a parsed table (its top-level ``preset`` key left out),
    every section and key name checked, with a close-match suggestion for a misspelt one.
    The values are checked later, by the sections they go into."""
    changes: dict[str, dict[str, Any]] = {}
    for name, table in d.items():
        if name == "preset":
            continue
        if name not in sections:
            if isinstance(table, Mapping) or "." in name:
                raise ConfigError(f"unknown section {name!r}", _suggest(name, list(sections)),
                                  key=name, source=source)
            raise _unknown_key(name, source, sections)
        if not isinstance(table, Mapping):
            raise ConfigError(f"invalid value for '{name}': {table!r}",
                              f"allowed: a [{name}] table", key=name, source=source)
        names = _field_names(sections[name])
        for key, value in table.items():
            if key not in names:
                raise _unknown_key(f"{name}.{key}", source, sections)
            changes.setdefault(name, {})[key] = value
    return changes


def parse_override(item: str, sections: Mapping[str, type]) -> tuple[str, Any]:
    """``"section.key=value"`` -> (key, value); value is a TOML value or else a bare string."""
    key, sep, raw = item.partition("=")
    key, raw = key.strip(), raw.strip()
    if not sep or not key:
        raise ConfigError(
            f"malformed override {item!r}", "allowed: section.key=value", source="--set"
        )
    try:
        parsed = tomllib.loads(f"v = {raw}")
        # one value: `5\n[run]\nseed = 3` is not the TOML value 5 (the rest silently lost)
        value = parsed["v"] if len(parsed) == 1 else raw
    except tomllib.TOMLDecodeError:
        value = raw
    section, _, name = key.partition(".")
    cls = sections.get(section)
    is_str_field = cls is not None and type_hints(cls).get(name) is str
    if is_str_field and not isinstance(value, str):
        value = raw  # a string field: `sensors.table_file=2024` means the text "2024"
    return key, value
