"""A study file: the paper's protocol over many seeds and a grid of settings.

A study is named by the path of its file, or by the name of one the package ships
(``anticipate study --list``; ``files/*.toml`` beside this module): ``paper-100`` is
:func:`packaged_studies`' ``paper-100.toml`` when no file ``paper-100`` is in the current
directory (a name holds no ``/`` and does not end in ``.toml``).  A study file is TOML::

    name = "paper-100"          # what the study is called (default: the file's stem)
    base = "paper"              # a preset name, or the path of a config TOML file
    archs = ["aaa", "autoteaching"]
    runs = 100                  # seeds 1..runs for every (cell, arch)
    first_seed = 1              # or seeds first_seed..first_seed+runs-1 (fresh seeds)
    long_epochs = 1000          # the champion's long life, walls alternating every `switch`
    switch = 10
    frozen_control = true       # the same life with learning off
    extended_epochs = 50000     # a crash-free champion lives on this long (0: no extended life)
    scenarios = true            # the adaptation scenarios of Fig. 5 (default false)
    [set]                       # settings of every cell
    "evolution.generations" = 200
    [grid]                      # the cells: the cartesian product of these lists
    "controller.aaa_learning_rate" = [0.03, 0.1, 0.3]

or, instead of ``[grid]``, one cell per ``[[variant]]`` table (one assumption at a time; an
empty ``[[variant]]`` is the cell of the defaults)::

    [[variant]]
    [[variant]]
    "sensors.dark_factor" = 0.3

Neither: one cell.  Both: refused (which cells would be meant is not clear).  A settings key is
written dotted (``"sensors.noise_sigma"``) or as a sub-table (``[grid.sensors]``,
``noise_sigma = [0, 0.1]``).  ``controller.arch`` and ``run.seed`` are the study's own
(``archs``, ``runs``) and cannot be set.

Every key is checked as a config is: an unknown one gets the closest valid name, a bad value
its allowed range, and each cell's whole config is built and validated (with its sensor table
read) before any work starts.  Each error is one :class:`~anticipate.config.ConfigError` line
naming the file, the table and the key.

Layers of a cell's config, lowest first: ``base``, ``[set]``, the command line's ``--set``,
the cell's own values, then each job's ``controller.arch`` and ``run.seed``.  A ``base`` path
is read relative to the directory the study is run from, as ``--config`` paths are.  A data
file (``sensors.table_file``, ``task.object_table_file``) is that path when it exists there,
else it is looked up by :mod:`anticipate.data` (``ANTICIPATE_DATA``): a shipped study names
the real-robot tables by file name alone.  A cell whose data file is nowhere is kept, with the
settings it lacks in :attr:`Cell.missing`: the runner leaves it out and says so
(:mod:`anticipate.studies.runner`).

``scenarios = true``: each job's champion also lives the three adaptation scenarios of paper
§4.3 (Fig. 5), learning on, as ``reproduce`` lives them at its paper scale: 1000 epochs, the
walls switching after the first 100 (``white:100,dark:900``, ``white:100,alternate:100``,
``dark:100,alternate:100``), whatever ``long_epochs`` is: the paper's figure is of 1000-epoch
lives (:mod:`anticipate.studies.scenarios`).  Turning it on for a study directory that ran
without it adds the scenarios to the jobs done; nothing else of theirs changes.

Cells are numbered in file order (``c00``, ``c01``, ...; a grid's last key varies fastest).
"""

from __future__ import annotations

import dataclasses
import itertools
import math
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

from anticipate import config as config_mod
from anticipate import data, files
from anticipate.config import Config, ConfigError
from anticipate.console import did_you_mean

__all__ = ["MAX_CELLS", "MAX_RUNS", "STUDY_KEYS", "Cell", "Study", "apply_settings",
           "canonical_value", "check_key", "describe", "format_value", "load_study",
           "packaged_files", "packaged_studies", "study_path"]

#: the most seeds of a study (a run directory is named seedNN)
MAX_RUNS = 10_000
#: the most epochs of one long life (as ``anticipate longrun``)
MAX_EPOCHS = 10_000_000
#: the most cells of a study (a grid's product, or [[variant]] tables): each is a whole
#: config, built and checked before any work starts
MAX_CELLS = 10_000
#: the largest seed (``run.seed`` is a 64-bit integer)
MAX_SEED = 2**63 - 1
#: the top-level keys of a study file, and what each holds
STUDY_KEYS: dict[str, str] = {
    "name": "a string",
    "base": "a preset name or the path of a config TOML file",
    "archs": "a list of architectures",
    "runs": f"an integer in [1, {MAX_RUNS}]",
    "first_seed": "an integer >= 1 (the last seed, first_seed + runs - 1, at most 2**63 - 1)",
    "long_epochs": f"an integer in [1, {MAX_EPOCHS}]",
    "switch": "an integer >= 1",
    "frozen_control": "a boolean (true/false)",
    "extended_epochs": f"an integer in [0, {MAX_EPOCHS}]",
    "scenarios": "a boolean (true/false)",
    "set": "a table of settings",
    "grid": "a table of settings, each a list of values",
    "variant": "an array of tables of settings ([[variant]])",
}
#: the keys a study sets itself, per job
OWN_KEYS = {"controller.arch": "archs", "run.seed": "runs"}


@dataclass(frozen=True)
class Cell:
    """One cell of a study: its id, the settings it changes (canonical values, in the order
    given), its config (``base`` + ``[set]`` + ``--set`` + these), and the data-file settings
    ``(key, value)`` whose file is nowhere (:mod:`anticipate.data`): such a cell is skipped."""

    id: str
    overrides: dict[str, Any]
    config: Config = field(repr=False, compare=False)
    missing: tuple[tuple[str, str], ...] = field(default=(), compare=False)


@dataclass(frozen=True)
class Study:
    """A parsed and validated study file."""

    name: str
    base: str
    archs: tuple[str, ...]
    runs: int
    long_epochs: int
    switch: int
    frozen_control: bool
    extended_epochs: int
    scenarios: bool                # each champion also lives the adaptation scenarios (Fig. 5)
    settings: dict[str, Any]       # [set] and --set, canonical values
    config: Config = field(repr=False, compare=False)  # base + [set] + --set
    grid_keys: tuple[str, ...]     # the keys the cells vary, in file order
    cells: tuple[Cell, ...] = ()
    path: Path = Path()
    text: str = field(default="", repr=False)  # the file as read
    first_seed: int = 1            # the seeds are first_seed .. first_seed + runs - 1

    @property
    def seeds(self) -> range:
        """The seeds of every (cell, arch), in order."""
        return range(self.first_seed, self.first_seed + self.runs)

    @property
    def runnable(self) -> tuple[Cell, ...]:
        """The cells whose data files are all here (in file order)."""
        return tuple(c for c in self.cells if not c.missing)

    @property
    def skipped(self) -> tuple[Cell, ...]:
        """The cells that lack a data file (in file order)."""
        return tuple(c for c in self.cells if c.missing)

    @property
    def schedule(self) -> str:
        """The wall colours of the long (and extended) life."""
        return f"alternate:{self.switch}"

    def job_config(self, cell: Cell, arch: str, seed: int) -> Config:
        """The config of the job (cell, arch, seed): the cell's, with ``controller.arch`` and
        ``run.seed``, and the learning rates ``arch`` does not read (another architecture's)
        as ``base`` + ``[set]`` have them.  So a grid of one architecture's learning rate
        gives the other architectures equal configs in every cell: one job each, whose row
        is shared (:func:`anticipate.studies.runner.plan`)."""
        from anticipate import controllers

        reads = {f"controller.{k}" for k in controllers.get(arch).rate_keys}
        unread = {k: canonical_value(self.config, k) for k in _learning_rate_keys()
                  if k not in reads}
        return config_mod.with_overrides(cell.config, {**unread, "controller.arch": arch,
                                                       "run.seed": seed})

    def identity(self) -> dict[str, Any]:
        """What ``DIR/cells.json`` holds: the study's settings and resolved cells (each with
        the hash of its config before arch and seed)."""
        return {
            "name": self.name, "base": self.base, "grid_keys": list(self.grid_keys),
            "archs": list(self.archs), "runs": self.runs, "long_epochs": self.long_epochs,
            "switch": self.switch, "frozen_control": self.frozen_control,
            "extended_epochs": self.extended_epochs, "scenarios": self.scenarios,
            **({"first_seed": self.first_seed} if self.first_seed != 1 else {}),
            "set": _jsonable(self.settings),
            "cells": [{"id": c.id, "overrides": _jsonable(c.overrides),
                       "config_hash": config_mod.config_hash(c.config)} for c in self.cells],
        }


# ------------------------------------------------------------------------- packaged studies

def packaged_files(package: str) -> dict[str, Path]:
    """The TOML files a package ships in its ``files/`` folder, by name (file name without
    ``.toml``), sorted: the packaged studies, the packaged calibrations."""
    root = resources.files(package).joinpath("files")
    found = [Path(str(f)) for f in root.iterdir() if f.name.endswith(".toml")]
    return {p.stem: p for p in sorted(found, key=lambda p: p.stem)}


def packaged_studies() -> dict[str, Path]:
    """The study files the package ships, by name (file name without ``.toml``), sorted."""
    return packaged_files("anticipate.studies")


def find_file(name_or_path: str | Path, shipped: Mapping[str, Path], what: str) -> Path:
    """The file ``name_or_path`` means: a path as given (it exists, holds a ``/`` or ends in
    ``.toml``), else the packaged file of that name in ``shipped``; an unknown name is a
    one-line :class:`~anticipate.config.ConfigError` listing the packaged ones (``what``: the
    kind of file, ``"study"``)."""
    text = str(name_or_path)
    p = Path(name_or_path)
    if p.exists() or "/" in text or os.sep in text or text.endswith(".toml"):
        return p
    if text in shipped:
        return shipped[text]
    hint = did_you_mean(text, shipped)
    raise ConfigError(f"no {what} file or packaged {what} {text!r}", f"{hint + ' ' if hint else ''}"
                      f"allowed: the path of a {what} TOML file, or a packaged {what} "
                      f"({', '.join(shipped)})")


def study_path(name_or_path: str | Path) -> Path:
    """The study file ``name_or_path`` means: a path as given (it exists, holds a ``/`` or
    ends in ``.toml``), else the packaged study of that name; an unknown name is a one-line
    :class:`~anticipate.config.ConfigError` listing the packaged ones."""
    return find_file(name_or_path, packaged_studies(), "study")


def describe(path: str | Path) -> str:
    """A study file's one-line description: its first comment line (empty without one)."""
    for line in files.read_input_text(path, "study file").splitlines():
        if line.strip().startswith("#"):
            return line.strip().lstrip("#").strip()
        if line.strip():
            break
    return ""


# ---------------------------------------------------------------------------------- loading

def load_study(path: str | Path, runs: int | None = None, overrides: Sequence[str] = (),
               extra_keys: Mapping[str, str] | None = None) -> Study:
    """Read and validate the study file ``path`` (or the packaged study of that name:
    :func:`study_path`); ``runs`` replaces its ``runs``, ``overrides`` (``section.key=value``
    items, as ``--set``) add to its ``[set]``.  ``extra_keys`` are top-level keys (with what
    each holds) that a file built on the study format may hold besides :data:`STUDY_KEYS`
    (a calibration file's ``trials``, ``[space]``...): the caller reads and checks them."""
    path = study_path(path)
    src = str(path)
    text = config_mod.read_toml_text(path, "study file", "the path of a readable study TOML file")
    d = config_mod.parse_toml(text, src)
    allowed_keys = {**STUDY_KEYS, **(extra_keys or {})}
    for key in d:
        if key not in allowed_keys:
            hint = did_you_mean(key, allowed_keys) or "allowed: " + ", ".join(allowed_keys)
            raise ConfigError(f"unknown key {key!r}", hint, key=key, source=src)
    for key in ("archs", "runs"):
        if key not in d:
            raise ConfigError(f"missing key {key!r}", f"allowed: {STUDY_KEYS[key]}", key=key,
                              source=src)
    name = _get(d, "name", str, path.stem, src)
    if not name.strip():
        raise _bad("name", name, "a non-empty string", src)
    base_name = _get(d, "base", str, "paper", src)
    archs = _archs(d["archs"], src)
    n_runs = _int(d, "runs", 1, MAX_RUNS, None, src) if runs is None else runs
    long_epochs = _int(d, "long_epochs", 1, MAX_EPOCHS, 1000, src)
    switch = _int(d, "switch", 1, None, 10, src)
    frozen = _get(d, "frozen_control", bool, True, src)
    extended = _int(d, "extended_epochs", 0, MAX_EPOCHS, 0, src)
    scenarios = _get(d, "scenarios", bool, False, src)
    first_seed = _int(d, "first_seed", 1, None, 1, src)
    if first_seed + n_runs - 1 > MAX_SEED:
        raise _bad("first_seed", first_seed, f"an integer in [1, {MAX_SEED - n_runs + 1}] "
                   f"(the last seed, first_seed + runs - 1 with runs = {n_runs}, at most "
                   "2**63 - 1)", src)

    base = _base_config(base_name, src)
    # [set], then --set
    file_set = _settings_table(d.get("set", {}), "set", src)
    cfg = apply_settings(base, file_set, f"{src} [set]")
    cli_set: dict[str, Any] = {}
    for item in overrides:
        key, value = config_mod.parse_override(item)
        check_key(key, f"--set {item}")
        cfg = apply_settings(cfg, {key: value}, f"--set {item}")
        cli_set[key] = value
    settings = {k: canonical_value(cfg, k) for k in {**file_set, **cli_set}}

    if "grid" in d and "variant" in d:
        raise ConfigError("[grid] and [[variant]] together", "allowed: one of them (a grid's "
                          "cartesian product, or one cell per variant)", source=src)
    if "grid" in d:
        grid_keys, cell_overrides, where = _grid(d["grid"], cfg, src)
    elif "variant" in d:
        grid_keys, cell_overrides, where = _variants(d["variant"], cfg, src)
    else:
        grid_keys, cell_overrides, where = (), [{}], [f"{src}"]
    from anticipate import kernel  # the data files a cell reads

    width = max(2, len(str(len(cell_overrides) - 1)))
    cells, seen = [], {}
    for i, (values, at) in enumerate(zip(cell_overrides, where, strict=True)):
        cid = f"c{i:0{width}d}"
        cell_cfg = apply_settings(cfg, values, at)
        canon = {k: canonical_value(cell_cfg, k) for k in values}
        frozen_canon = repr(sorted(canon.items()))
        if frozen_canon in seen:
            raise ConfigError(f"cells {seen[frozen_canon]} and {cid} are the same", f"in {at}: "
                              "allowed: cells that differ in at least one setting", source=src)
        seen[frozen_canon] = cid
        missing = tuple((k, v) for k, v in kernel.data_files(cell_cfg)
                        if data.locate(v) is None)
        if not missing:
            _check_readable(cell_cfg, cid, at)
        cells.append(Cell(cid, canon, cell_cfg, missing))
    return Study(name=name, base=base_name, archs=archs, runs=n_runs, long_epochs=long_epochs,
                 switch=switch, frozen_control=frozen, extended_epochs=extended,
                 scenarios=scenarios, settings=settings, config=cfg,
                 grid_keys=tuple(grid_keys), cells=tuple(cells), path=path, text=text,
                 first_seed=first_seed)


def _learning_rate_keys() -> list[str]:
    """The ``[controller]`` keys of the architectures' learning rates (one per rule)."""
    return [f"controller.{f.name}" for f in dataclasses.fields(config_mod.ControllerConfig)
            if f.name.endswith("_learning_rate")]


def _bad(key: str, value: Any, allowed: str, src: str) -> ConfigError:
    return ConfigError(f"invalid value for {key!r}: {value!r}", f"allowed: {allowed}", key=key,
                       source=src)


def _get(d: Mapping, key: str, tp: type, default: Any, src: str) -> Any:
    if key not in d:
        return default
    v = d[key]
    ok = isinstance(v, bool) if tp is bool else isinstance(v, tp) and not isinstance(v, bool)
    if not ok:
        raise _bad(key, v, STUDY_KEYS[key], src)
    return v


def _int(d: Mapping, key: str, lo: int, hi: int | None, default: int | None, src: str) -> int:
    v = _get(d, key, int, default, src)
    if v < lo or (hi is not None and v > hi):
        raise _bad(key, v, STUDY_KEYS[key], src)
    return v


def _archs(v: Any, src: str) -> tuple[str, ...]:
    from anticipate import controllers

    allowed = ", ".join(controllers.ARCHITECTURES)
    if not isinstance(v, list) or not v or not all(isinstance(a, str) for a in v):
        raise _bad("archs", v, f"a non-empty list of architectures: {allowed}", src)
    for a in v:
        if a not in controllers.REGISTRY:
            hint = did_you_mean(a, controllers.ARCHITECTURES)
            raise ConfigError(f"unknown architecture {a!r} in 'archs'",
                              f"{hint + ' ' if hint else ''}allowed: {allowed}", key="archs",
                              source=src)
    if len(set(v)) != len(v):
        raise _bad("archs", v, "a list of different architectures", src)
    return tuple(v)


def _base_config(base: str, src: str) -> Config:
    if base in config_mod.PRESETS:
        return config_mod.load_config(base)
    if Path(base).is_file():
        return config_mod.load_config("paper", base)
    hint = did_you_mean(base, config_mod.PRESETS)
    raise ConfigError(f"invalid value for 'base': {base!r} is neither a preset nor a file",
                      f"{hint + ' ' if hint else ''}allowed: a preset "
                      f"({', '.join(config_mod.PRESETS)}) or the path of a config TOML file, "
                      "relative to the directory the study runs in",
                      key="base", source=src)


def _flatten(table: Any, where: str, src: str) -> dict[str, Any]:
    """A settings table as ``{"section.key": value}``: dotted keys as given, sub-tables
    (``[grid.sensors]``) flattened."""
    if not isinstance(table, Mapping):
        raise ConfigError(f"invalid value for {where!r}: {table!r}",
                          "allowed: a table of settings", key=where, source=src)
    out: dict[str, Any] = {}
    for k, v in table.items():
        if isinstance(v, Mapping) and k in config_mod.SECTIONS:
            for kk, vv in v.items():
                out[f"{k}.{kk}"] = vv
        else:
            out[k] = v
    return out


def check_key(key: str, where: str) -> None:
    """``key`` must be a setting, and not one the study sets per job."""
    if key in OWN_KEYS:
        raise ConfigError(f"{key!r} cannot be set in a study", f"the study's "
                          f"'{OWN_KEYS[key]}' sets it for each job", key=key, source=where)
    section, sep, name = key.partition(".")
    cls = config_mod.SECTIONS.get(section)
    if not sep or cls is None or name not in {f.name for f in dataclasses.fields(cls)}:
        raise config_mod.unknown_key(key, where)


def _settings_table(table: Any, name: str, src: str) -> dict[str, Any]:
    flat = _flatten(table, name, src)
    for key in flat:
        check_key(key, f"{src} [{name}]")
    return flat


def apply_settings(cfg: Config, values: Mapping[str, Any], where: str) -> Config:
    """``cfg`` with ``values``; an error names ``where``."""
    if not values:
        return cfg
    try:
        return config_mod.with_overrides(cfg, values, source=where)
    except ConfigError as e:
        raise e.located(where) from None


def canonical_value(cfg: Config, key: str) -> Any:
    """The value of the dotted ``key`` in ``cfg`` as a plain Python value (a tuple a list)."""
    section, _, name = key.partition(".")
    return config_mod.as_dict(cfg)[section][name]


def _grid(table: Any, cfg: Config, src: str) -> tuple[list[str], list[dict], list[str]]:
    grid = _settings_table(table, "grid", src)
    if not grid:
        raise ConfigError("empty [grid]", "allowed: at least one setting with a list of values",
                          key="grid", source=src)
    for key, values in grid.items():
        if not isinstance(values, list):
            raise ConfigError(f"invalid value for '{key}': {values!r}", "allowed: a list of "
                              "values (one cell each)", key=key, source=f"{src} [grid]")
        if not values:
            raise ConfigError(f"empty list for '{key}'", "allowed: a list of at least one value",
                              key=key, source=f"{src} [grid]")
    n_cells = math.prod(len(v) for v in grid.values())
    if n_cells > MAX_CELLS:  # refused before a cell is built
        sizes = " x ".join(str(len(v)) for v in grid.values())
        raise ConfigError(f"[grid] of {n_cells} cells ({sizes})", f"allowed: at most "
                          f"{MAX_CELLS} cells (the product of the lists' lengths)",
                          key="grid", source=src)
    lists = []
    for key, values in grid.items():
        where = f"{src} [grid] {key}"
        canon = [canonical_value(apply_settings(cfg, {key: v}, where), key) for v in values]
        for i, c in enumerate(canon):
            if c in canon[:i]:
                raise ConfigError(f"'{key}' lists {values[i]!r} twice",
                                  "allowed: different values", key=key, source=f"{src} [grid]")
        lists.append(canon)
    keys = list(grid)
    cells = [dict(zip(keys, combo, strict=True)) for combo in itertools.product(*lists)]
    where = [f"{src} [grid] cell " + ", ".join(f"{k}={v!r}" for k, v in c.items()) for c in cells]
    return keys, cells, where


def _variants(table: Any, cfg: Config, src: str) -> tuple[list[str], list[dict], list[str]]:
    if not isinstance(table, list) or not table:
        raise ConfigError(f"invalid value for 'variant': {table!r}", "allowed: one or more "
                          "[[variant]] tables", key="variant", source=src)
    if len(table) > MAX_CELLS:
        raise ConfigError(f"{len(table)} [[variant]] tables", f"allowed: at most {MAX_CELLS} "
                          "cells", key="variant", source=src)
    keys: dict[str, None] = {}
    cells, where = [], []
    for i, t in enumerate(table):
        at = f"{src} [[variant]] {i + 1}"
        flat = _flatten(t, "variant", src)
        for key in flat:
            check_key(key, at)
            keys[key] = None
        cells.append(flat)
        where.append(at)
    return list(keys), cells, where


def _check_readable(cfg: Config, cid: str, where: str) -> None:
    """A cell's sensor table, when it is there, must be a readable table before any work
    starts (:func:`anticipate.kernel.check_data_files`)."""
    from anticipate import kernel
    from anticipate.files import RunError

    try:
        kernel.check_data_files(cfg)
    except RunError as e:
        raise ConfigError(f"cell {cid}: {e}", source=where) from None


# ---------------------------------------------------------------------------------- values

def _jsonable(d: Mapping[str, Any]) -> dict[str, Any]:
    return {k: list(v) if isinstance(v, tuple) else v for k, v in d.items()}


def format_value(v: Any) -> str:
    """A setting's value in a CSV cell, as TOML writes it (``true``, ``0.1``, ``[1.0, 2.0]``);
    a string as it is; ``None`` empty."""
    if v is None:
        return ""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return repr(v)
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(format_value(x) for x in v) + "]"
    return str(v)
