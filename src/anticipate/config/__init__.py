"""Typed, frozen configuration of a study: each assumption (docs/assumptions.md) one value.

A :class:`Config` is a tree of frozen dataclasses, one per TOML section::

    [world]       arena, robot, time step, epoch length, starts      (paper §2.1)
    [sensors]     IR response model, dark-wall factor, noise
    [controller]  architecture, online learning, learning rates, genome range
    [evolution]   (mu + lam) / (mu, lam) ES operators and budget     (paper §2.1),
                  or another optimizer (CMA-ES, OpenAI-ES) on the same budget
    [task]        what an epoch asks and scores: target, area, tracking (§2.1, §5, §6)
    [run]         seed, threads

Every field carries its meaning and unit in ``_setting(default, doc, unit, ...)``;
:func:`to_toml` writes them as comments above each key, so a run directory's
``config.toml`` documents itself. Values are validated when a section is constructed, so a
``Config`` that exists is a valid one; loaders add the file (and, for TOML syntax errors, the
line) to the :class:`ConfigError`.

Two registries feed it.  ``controller.arch`` is one of the architectures registered in
:mod:`anticipate.controllers` (``controllers.register``), read when a value is checked; each
controller names the ``[controller]`` key of its learning rate and declares that key's
default.  Presets are registered here with :func:`register_preset`.

Layering, lowest first: a named preset (:data:`PRESETS`: ``paper``, ``nolfi1997``,
``quick``), then a TOML file (which may name its own ``preset = "..."``), then
``--set section.key=value`` overrides::

    >>> cfg = load_config("quick", overrides=["evolution.generations=3", "sensors.model=curve"])
    >>> cfg.evolution.generations, cfg.world.epoch_steps
    (3, 100)
    >>> from_toml(to_toml(cfg)) == cfg
    True
    >>> replace(cfg, **{"evolution.mu": 2}).evolution.mu
    2

The sections and their checks are in :mod:`anticipate.config.sections`; this module holds the
presets, the loaders and the writers.  How a setting is declared and checked is in
``_settings.py``, TOML reading and writing in ``_toml.py``.
"""

from __future__ import annotations

import dataclasses
import hashlib
import re
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from anticipate.config import _toml
from anticipate.config._settings import (
    ConfigError,
    _field_names,
    _suggest,
    _unknown_key,
)
from anticipate.config.sections import (
    FOLLOW_RATE,
    SECTIONS,
    Config,
    ControllerConfig,
    EvolutionConfig,
    RunConfig,
    SensorConfig,
    TaskConfig,
    WorldConfig,
    validate,
)

__all__ = [
    "ConfigError",
    "FOLLOW_RATE",
    "WorldConfig",
    "SensorConfig",
    "ControllerConfig",
    "EvolutionConfig",
    "TaskConfig",
    "RunConfig",
    "Config",
    "SECTIONS",
    "PRESETS",
    "PRESET_DOCS",
    "preset",
    "register_preset",
    "validate",
    "to_toml",
    "from_toml",
    "load_config",
    "replace",
    "with_overrides",
    "config_hash",
    "hashes",
    "identity",
    "RESOURCE_KEYS",
    "as_dict",
    "from_dict",
    "field_docs",
    "parse_override",
    "parse_toml",
    "read_toml_text",
    "toml_value",
    "unknown_key",
]


# ---------------------------------------------------------------------------------------------
# presets

#: Named presets, in registration order: the lowest layer of a config (see the module
#: docstring).  Add one with :func:`register_preset`; :data:`PRESET_DOCS` says what each is for.
PRESETS: dict[str, Config] = {}
#: preset name -> one line on what it is for
PRESET_DOCS: dict[str, str] = {}

_PRESET_NAME = re.compile(r"[A-Za-z0-9_.-]+")


def register_preset(name: str, config: Config, doc: str) -> Config:
    """Make ``config`` the preset ``name`` (``--preset name``, or ``preset = "name"`` in a
    TOML file), with a one-line ``doc``; returns ``config``.

    A name is bound once: ``--preset name`` must mean the same config wherever it is given in
    one process.  Registering an equal config again does nothing.
    """
    if not isinstance(name, str) or not _PRESET_NAME.fullmatch(name):
        raise ValueError(f"preset name {name!r}: allowed: letters, digits, '_', '.', '-'")
    if not isinstance(config, Config):
        raise TypeError(f"preset {name!r}: a Config, got {type(config).__name__}")
    if not isinstance(doc, str) or not doc.strip():
        raise ValueError(f"preset {name!r}: a one-line doc saying what it is for")
    if name in PRESETS and PRESETS[name] != config:
        raise ValueError(f"preset {name!r} is already registered to another config")
    PRESETS[name] = config
    PRESET_DOCS[name] = doc.strip()
    return config


_PAPER = register_preset("paper", Config(), "the defaults: the paper's values and modified "
                         "ES; docs/assumptions.md where it is silent")
register_preset(
    "nolfi1997",
    dataclasses.replace(
        _PAPER,
        evolution=dataclasses.replace(
            _PAPER.evolution,
            selection="comma",
            mutation="uniform",
            mutation_amplitude=1.0,
            crossover_rate=0.0,
        ),
    ),
    "the original (20,100)-ES of Nolfi & Parisi: uniform mutation of amplitude 1, no crossover",
)
register_preset(
    "quick",
    dataclasses.replace(
        _PAPER,
        world=dataclasses.replace(_PAPER.world, epoch_steps=100),
        evolution=dataclasses.replace(
            _PAPER.evolution, generations=5, mu=4, lam=12, epochs=2, final_lives=2
        ),
    ),
    "a tiny budget for smoke tests",
)


def preset(name: str) -> Config:
    """The named preset (see :data:`PRESETS`)."""
    return _preset(name)


def _preset(name: str) -> Config:
    if not isinstance(name, str) or name not in PRESETS:
        raise ConfigError(
            f"unknown preset {name!r}", _suggest(str(name), list(PRESETS)), key="preset"
        )
    return PRESETS[name]


# ---------------------------------------------------------------------------------------------
# loading and writing (the TOML details are in _toml.py)


def load_config(
    preset: str = "paper",
    file: str | Path | None = None,
    overrides: Sequence[str] = (),
) -> Config:
    """Resolve a configuration: ``preset``, then ``file`` (TOML), then ``--set`` overrides.

    Each override is ``"section.key=value"``; ``value`` is read as a TOML value
    (``evolution.generations=50``, ``sensors.model="table"``) and, if that fails, as a bare
    string (``sensors.model=table``); it is then type-checked against the field.
    """
    cfg = _preset(preset)
    if file is not None:
        path = Path(file)
        cfg = from_toml(_toml.read_text(path), source=str(path), base=cfg)
    if isinstance(overrides, str):
        overrides = [overrides]
    values: dict[str, Any] = {}
    items: dict[str, str] = {}
    for item in overrides:
        key, value = _toml.parse_override(item, SECTIONS)
        section, _, name = key.partition(".")
        if section not in SECTIONS or name not in _field_names(SECTIONS[section]):
            raise _unknown_key(key, f"--set {item}", SECTIONS)
        values[key], items[key] = value, item  # a later --set of the same key wins
    if values:
        # applied together, so that `model=table` and `table_file=...` may come in any order
        try:
            cfg = with_overrides(cfg, values)
        except ConfigError as err:
            item = items.get(err.key or "")
            if not item:  # a constraint between keys: name the --set items of its section
                section = (err.key or "").partition(".")[0]
                item = ", ".join(v for k, v in items.items() if k.partition(".")[0] == section)
            raise err.located(f"--set {item}" if item else "--set") from None
    return validate(cfg)


def from_toml(text: str, source: str = "<string>", base: Config | None = None) -> Config:
    """Parse TOML text; keys given override ``base`` (default: the ``paper`` preset, or the
    preset named by a top-level ``preset = "..."``)."""
    return from_dict(_toml.parse(text, source), source=source, base=base)


def from_dict(
    d: Mapping[str, Any], source: str | None = "<dict>", base: Config | None = None
) -> Config:
    """Build a Config from ``{section: {key: value}}``; given keys override ``base``.

    ``base`` defaults to the ``paper`` preset; a top-level ``preset = "name"`` replaces it.
    """
    if not isinstance(d, Mapping):
        raise ConfigError(f"invalid configuration {d!r}", "allowed: a table of sections",
                          source=source)
    if "preset" in d:
        try:
            base = _preset(d["preset"])
        except ConfigError as err:
            raise err.located(source) from None
    cfg = base if base is not None else _PAPER
    changes = _toml.section_changes(d, SECTIONS, source)
    try:
        sections = {
            name: dataclasses.replace(getattr(cfg, name), **changes[name]) for name in changes
        }
        return dataclasses.replace(cfg, **sections)
    except ConfigError as err:
        raise err.located(source) from None


def with_overrides(
    cfg: Config, overrides: Mapping[str, Any], source: str | None = None
) -> Config:
    """``cfg`` with dotted keys replaced, e.g. ``{"evolution.generations": 5}``; validated."""
    nested: dict[str, dict[str, Any]] = {}
    for dotted, value in overrides.items():
        section, sep, key = str(dotted).partition(".")
        if not sep or section not in SECTIONS or "." in key:
            raise _unknown_key(str(dotted), source, SECTIONS)
        nested.setdefault(section, {})[key] = value
    return from_dict(nested, source=source, base=cfg)


def replace(cfg: Config, **dotted: Any) -> Config:
    """``replace(cfg, **{"evolution.generations": 5})``: a validated copy with those values."""
    return with_overrides(cfg, dotted)


def as_dict(cfg: Config) -> dict[str, dict[str, Any]]:
    """``{section: {key: value}}`` of plain Python values (tuples as lists)."""
    out: dict[str, dict[str, Any]] = {}
    for name in SECTIONS:
        section = getattr(cfg, name)
        out[name] = {
            f.name: list(v) if isinstance(v := getattr(section, f.name), tuple) else v
            for f in dataclasses.fields(section)
        }
    return out


def field_docs() -> dict[str, tuple[str, str]]:
    """``{"section.key": (doc, unit)}`` for every setting."""
    return {
        f"{s}.{f.name}": (f.metadata["doc"], f.metadata["unit"])
        for s, cls in SECTIONS.items()
        for f in dataclasses.fields(cls)
    }


def to_toml(cfg: Config, comments: bool = True) -> str:
    """The whole resolved config as TOML, sections in order; with comments, each key has a
    ``# doc [unit]`` line above it. ``tomllib.loads`` reads it back exactly."""
    lines: list[str] = []
    if comments:
        lines.append("# anticipate configuration (every value resolved; the readings of the paper: "
                     "docs/assumptions.md)")
        lines.append(f"# config_hash = {config_hash(cfg)}")
        lines.append("")
    lines += _toml.render({name: getattr(cfg, name) for name in SECTIONS}, comments)
    return "\n".join(lines)


#: The settings that change no result (the kernel's threads): outside a run's identity.  A
#: run's hash, its run directory's config.toml and its champion hold them at their defaults
#: (:func:`identity`), so a run resumed, or run again, with other values is the same run.
RESOURCE_KEYS = ("run.threads",)


def identity(cfg: Config) -> Config:
    """``cfg`` with the settings of :data:`RESOURCE_KEYS` at their defaults: what a run
    directory stores and :func:`config_hash` hashes."""
    changes: dict[str, dict[str, Any]] = {}
    for key in RESOURCE_KEYS:
        section, _, name = key.partition(".")
        default = getattr(SECTIONS[section](), name)
        if getattr(getattr(cfg, section), name) != default:
            changes.setdefault(section, {})[name] = default
    if not changes:
        return cfg
    return dataclasses.replace(cfg, **{
        section: dataclasses.replace(getattr(cfg, section), **values)
        for section, values in changes.items()})


def _text_hash(cfg: Config) -> str:
    return hashlib.sha256(to_toml(cfg, comments=False).encode("utf-8")).hexdigest()[:12]


def config_hash(cfg: Config) -> str:
    """First 12 hex digits of the sha256 of the canonical TOML (no comments) of the config's
    :func:`identity`: equal for configs that differ only in settings that change no result."""
    return _text_hash(identity(cfg))


def hashes(cfg: Config) -> tuple[str, ...]:
    """The hashes a file written for ``cfg`` may hold: :func:`config_hash`, and the hash of
    the whole config with its :data:`RESOURCE_KEYS` as they are, which a run directory or
    champion written before these settings left the identity holds (it still resumes and
    loads)."""
    return tuple(dict.fromkeys((config_hash(cfg), _text_hash(cfg))))


# ---------------------------------------------------------------------------------------------
# TOML reading and writing for files built on the config's format (study, calibration files)

def read_toml_text(path: str | Path, what: str = "config file",
                   allowed: str = "the path of a readable TOML file") -> str:
    """The text of the TOML file ``path`` (a ``what``), or a one-line ConfigError naming it
    and what is wrong (``allowed``: what the argument may be)."""
    return _toml.read_text(Path(path), what, allowed)


def parse_toml(text: str, source: str) -> dict[str, Any]:
    """TOML ``text`` as a dict; a syntax error is a ConfigError naming ``source`` and the line."""
    return _toml.parse(text, source)


def parse_override(item: str) -> tuple[str, Any]:
    """A ``section.key=value`` item (``--set``) as (dotted key, value)."""
    return _toml.parse_override(item, SECTIONS)


def toml_value(v: Any) -> str:
    """A setting's value as TOML writes it (``true``, ``0.1``, ``"text"``, ``[1.0, 2.0]``)."""
    return _toml._toml_value(v)


def unknown_key(key: str, source: str | None = None) -> ConfigError:
    """The ConfigError of a dotted key that is no setting, with the closest one."""
    return _unknown_key(key, source, SECTIONS)
