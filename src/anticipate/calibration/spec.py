"""A calibration file: a study file, plus the search's space, targets and budget.

The file is a study file (:mod:`anticipate.studies.spec`: ``name``, ``base``, ``archs``,
``runs`` per trial, ``long_epochs``, ``switch``, ``frozen_control``, ``extended_epochs``,
``[set]``) without ``[grid]``, ``[[variant]]`` (a trial is one cell) or ``scenarios``, plus::

    trials = 60                 # trials of the search (--trials replaces it)
    seed = 1                    # seeds the sampler of every trial
    startup_trials = 10         # random proposals before TPE models the trials (Optuna's default)
    confirm_runs = 30           # the best settings again at this many fresh seeds (0: none)
    confirm_frozen_control = true     # the confirmation's lives (default: the trials'), so
    confirm_extended_epochs = 50000   # that it answers what the trials did not ask
    confirm_scenarios = true
    rungs = [5, 15, 45]         # racing over seeds (:mod:`anticipate.calibration.racing`):
    promote = 3                 #   runs per architecture at each rung (the first is ``runs``),
    budget = 1500               #   the best 1/promote go on, the most runs of all trials
    top_rung_extended_epochs = 50000  # the extended life, at the top rung only
    scenarios = true            # every trial's champions live the scenarios of Fig. 5
    reference = true            # trial 0 is the defaults, raced to the top rung: the
                                # plausibility's Bayes factors are against it
    [space]                     # the settings the search proposes
    "controller.aaa_learning_rate" = {low = 0.03, high = 0.3, log = true}
    "evolution.generations" = {low = 100, high = 300, int = true}
    "world.max_speed" = {choices = [0.08, 0.144]}
    [target]                    # the statistics to come close to: ARCH.STAT
    "aaa.crash_free_fraction" = 0.727
    "autoteaching.crashes_mean" = {value = 400, weight = 0.5, scale = 400}
    [observed]                  # the paper's own observations (:mod:`anticipate.studies.
    "aaa.crash_free" = {k = 8, n = 11}           # plausibility`), for each top-rung trial
    "autoteaching.crashes" = {mean_of = 11, low = 350, high = 450}

A statistic is ``ARCH.STAT``: ARCH one of ``archs``, STAT a numeric column of the study
summary (:data:`STATISTICS`), or one the calibration derives (:data:`DERIVED`): the
fraction of the extended lives that stayed crash-free, and Fig. 5's fall in crashes.  The
distance of a trial is the weighted root mean square of
the scaled errors, ``sqrt(sum_i w_i ((s_i - t_i) / scale_i)^2 / sum_i w_i)``; a target's
``weight`` is 1 and its ``scale`` ``|value|`` (1 for a target of 0) unless given, so by
default each error is relative.  A statistic a trial cannot compute (no run left a value) is
an infinite distance.  Below the top rung, a target that needs the top rung's extended life
is left out of the distance (the others' weights keep their ratios).

Every key is checked as a study file's are; each mistake is one
:class:`~anticipate.config.ConfigError` line naming the file, the table and the key.
"""

from __future__ import annotations

import dataclasses
import json
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from anticipate import config as config_mod
from anticipate.calibration.racing import Racing
from anticipate.config import Config, ConfigError
from anticipate.console import closest
from anticipate.studies import spec as study_spec
from anticipate.studies.plausibility import Observed, parse_observed
from anticipate.studies.spec import Cell, Study
from anticipate.studies.tables import summary_columns

__all__ = ["CALIBRATION_KEYS", "DERIVED", "STATISTICS", "Calibration", "Param", "Target",
           "calibration_path", "load_calibration", "packaged_calibrations"]

#: the keys a calibration file holds besides a study file's, and what each holds
CALIBRATION_KEYS: dict[str, str] = {
    "trials": "an integer in [1, 100000]",
    "seed": "an integer >= 0",
    "startup_trials": "an integer >= 0",
    "confirm_runs": f"an integer in [0, {study_spec.MAX_RUNS}]",
    "confirm_frozen_control": "a boolean (true/false)",
    "confirm_extended_epochs": f"an integer in [0, {study_spec.MAX_EPOCHS}]",
    "confirm_scenarios": "a boolean (true/false)",
    "rungs": f"a list of increasing integers in [1, {study_spec.MAX_RUNS}], the first = runs",
    "promote": "an integer >= 2",
    "budget": "an integer >= 1 (runs of all trials and architectures together)",
    "top_rung_extended_epochs": f"an integer in [0, {study_spec.MAX_EPOCHS}]",
    "reference": "a boolean (true/false)",
    "observed": "a table of observations ARCH.QUANTITY, each {k, n} or {mean_of, low, high}",
    "space": "a table of settings, each {low, high[, log][, int]} or {choices = [...]}",
    "target": "a table of statistics ARCH.STAT, each a number or {value[, weight][, scale]}",
}
MAX_TRIALS = 100_000
#: the statistics a target may name (after ``ARCH.``): the study summary's numeric columns
STATISTICS: tuple[str, ...] = tuple(c for c in summary_columns(())
                                    if c not in ("cell", "overrides", "arch"))
#: the statistics a calibration derives from a trial's tables, beyond the summary's: the
#: share of extended lives that stayed crash-free, and Fig. 5-left's fall (white_then_dark):
#: the mean over runs of crashes in epochs 100-199 minus crashes in 900-999, and that mean
#: as a share of the first (1: every crash after the switch gone by the end)
DERIVED: tuple[str, ...] = ("extended_crash_free_fraction", "fig5_fall_mean",
                            "fig5_fall_fraction")
#: statistics that need the frozen control, or the extended life
_NEEDS_FROZEN = ("frozen_", "learning_minus_frozen_", "wilcoxon_")
_NEEDS_EXTENDED = ("extended_",)
_NEEDS_SCENARIOS = ("fig5_",)
_SPACE_FIELDS = {"low", "high", "log", "int", "choices"}
_TARGET_FIELDS = {"value", "weight", "scale"}


@dataclass(frozen=True)
class Param:
    """One dimension of the space: a setting and the values the search may give it."""

    key: str                        # "section.key"
    low: float | int | None = None
    high: float | int | None = None
    log: bool = False
    integer: bool = False
    choices: tuple[Any, ...] = ()

    def distribution(self):
        """The Optuna distribution of this dimension."""
        from optuna import distributions as d

        if self.choices:
            return d.CategoricalDistribution(self.choices)
        if self.integer:
            return d.IntDistribution(int(self.low), int(self.high), log=self.log)
        return d.FloatDistribution(float(self.low), float(self.high), log=self.log)

    def describe(self) -> str:
        if self.choices:
            return "one of " + ", ".join(study_spec.format_value(c) for c in self.choices)
        kind = "integers" if self.integer else "reals"
        return f"{kind} in [{self.low}, {self.high}]" + (", log scale" if self.log else "")


@dataclass(frozen=True)
class Target:
    """One statistic to come close to: ``arch.stat`` near ``value``."""

    arch: str
    stat: str
    value: float
    weight: float = 1.0
    scale: float = 1.0

    @property
    def name(self) -> str:
        return f"{self.arch}.{self.stat}"


@dataclass(frozen=True)
class Calibration:
    """A parsed and validated calibration file."""

    study: Study                    # the trials' study: its one cell is [set] (+ --set)
    trials: int
    seed: int
    startup_trials: int
    confirm_runs: int
    space: tuple[Param, ...]
    targets: tuple[Target, ...]
    path: Path = Path()
    text: str = field(default="", repr=False)
    confirm_frozen_control: bool = False
    confirm_extended_epochs: int = 0
    confirm_scenarios: bool = False
    racing: Racing = Racing(rungs=(1,))
    top_rung_extended_epochs: int = 0
    observed: tuple[Observed, ...] = ()

    @property
    def name(self) -> str:
        return self.study.name

    @property
    def raced(self) -> bool:
        """Whether trials race over more than one rung."""
        return len(self.racing.rungs) > 1

    def rung_study(self, params: Mapping[str, Any], rung: int) -> Study:
        """The study of one trial at ``rung``: its runs, and at the top rung the extended
        life of ``top_rung_extended_epochs``."""
        study = self.trial_study(params, runs=self.racing.rungs[rung])
        if rung == self.racing.top and self.top_rung_extended_epochs:
            study = dataclasses.replace(study, extended_epochs=self.top_rung_extended_epochs)
        return study

    def measured(self, target: Target, rung: int) -> bool:
        """Whether ``target`` is measured at ``rung`` (an extended-life statistic of the top
        rung's extended life only there)."""
        return (rung == self.racing.top or self.study.extended_epochs > 0
                or not target.stat.startswith(_NEEDS_EXTENDED))

    def defaults(self) -> dict[str, Any]:
        """The settings of [space] as the file's base and [set] have them (the reference)."""
        return {p.key: study_spec.canonical_value(self.study.config, p.key) for p in self.space}

    def trial_study(self, params: Mapping[str, Any], runs: int | None = None) -> Study:
        """The study of one trial: one cell, ``c00``, of the file's settings and ``params``
        (canonical values), ``runs`` seeds (default: the file's ``runs``)."""
        where = f"{self.path} [space]"
        cfg = study_spec.apply_settings(self.study.config, params, where)
        canon = {k: study_spec.canonical_value(cfg, k) for k in params}
        return dataclasses.replace(self.study, cells=(Cell("c00", canon, cfg),),
                                   grid_keys=tuple(params),
                                   runs=self.study.runs if runs is None else runs)

    def distance(self, stats: Mapping[str, float], rung: int | None = None) -> float:
        """The weighted, scaled distance of ``stats`` (``{ARCH.STAT: value}``) to the
        targets measured at ``rung`` (default: the top rung, every target); infinite when a
        targeted statistic is missing or not a number."""
        rung = self.racing.top if rung is None else rung
        total = weights = 0.0
        for t in self.targets:
            if not self.measured(t, rung):
                continue
            s = stats.get(t.name)
            if s is None or not math.isfinite(s):
                return math.inf
            total += t.weight * ((s - t.value) / t.scale) ** 2
            weights += t.weight
        return math.sqrt(total / weights)

    def identity(self) -> dict[str, Any]:
        """What ``DIR/calibration.json`` holds: what the trials depend on.  Not ``trials``
        nor ``budget`` (more extend a calibration) nor the confirmation's lives (changed, the rerun
        redoes the confirmation and keeps the trials); anything else makes it another."""
        # only what a raced file sets: a file of one rung keeps its identity.  Not the budget:
        # a step's trial is proposed from the trials before it alone (promotions tell Optuna
        # nothing), so a larger budget extends a search as more trials do
        racing = {}
        if self.raced:
            racing = {"rungs": list(self.racing.rungs), "promote": self.racing.promote,
                      "top_rung_extended_epochs": self.top_rung_extended_epochs}
        if self.racing.reference:
            racing["reference"] = True
        if self.observed:
            racing["observed"] = [dataclasses.asdict(o) for o in self.observed]
        return {
            "study": self.study.identity(), "seed": self.seed,
            "startup_trials": self.startup_trials, "confirm_runs": self.confirm_runs,
            "space": [dataclasses.asdict(p) | {"choices": list(p.choices)} for p in self.space],
            "targets": [dataclasses.asdict(t) for t in self.targets], **racing,
        }


def _bad(key: str, value: Any, allowed: str, src: str) -> ConfigError:
    return ConfigError(f"invalid value for {key!r}: {value!r}", f"allowed: {allowed}", key=key,
                       source=src)


def _number(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _int_key(d: Mapping, key: str, lo: int, hi: int | None, default: int | None,
             src: str) -> int:
    if key not in d:
        if default is None:
            raise ConfigError(f"missing key {key!r}", f"allowed: {CALIBRATION_KEYS[key]}",
                              key=key, source=src)
        return default
    v = d[key]
    if not isinstance(v, int) or isinstance(v, bool) or v < lo or (hi is not None and v > hi):
        raise _bad(key, v, CALIBRATION_KEYS[key], src)
    return v


def _bool_key(d: Mapping, key: str, default: bool, src: str) -> bool:
    v = d.get(key, default)
    if not isinstance(v, bool):
        raise _bad(key, v, CALIBRATION_KEYS[key], src)
    return v


def _param(key: str, spec: Any, study: Study, src: str) -> Param:
    where = f"{src} [space]"
    study_spec.check_key(key, where)
    if key in study.settings:
        raise ConfigError(f"{key!r} is both in [space] and in [set] (or --set)",
                          "allowed: a setting the search proposes, or one it keeps fixed, "
                          "not both", key=key, source=where)
    if not isinstance(spec, Mapping):
        raise _bad(key, spec, CALIBRATION_KEYS["space"], where)
    unknown = sorted(set(spec) - _SPACE_FIELDS)
    if unknown:
        raise ConfigError(f"unknown field {unknown[0]!r} in {key!r}",
                          "allowed: low, high, log, int, or choices", key=key, source=where)
    if "choices" in spec:
        if set(spec) != {"choices"}:
            raise ConfigError(f"{key!r} has choices and a range", "allowed: {choices = [...]} "
                              "or {low, high[, log][, int]}", key=key, source=where)
        choices = spec["choices"]
        if not isinstance(choices, list) or not choices:
            raise _bad(key, choices, "a non-empty list of values", where)
        canon = [study_spec.canonical_value(
            study_spec.apply_settings(study.config, {key: c}, where), key) for c in choices]
        if len(set(map(repr, canon))) != len(canon):
            raise _bad(key, choices, "a list of different values", where)
        ok = all(isinstance(c, (bool, int, float, str)) for c in canon)
        if not ok:
            raise _bad(key, choices, "a list of numbers, strings or booleans", where)
        return Param(key, choices=tuple(canon))
    for f in ("low", "high"):
        if f not in spec:
            raise ConfigError(f"{key!r} lacks {f!r}", "allowed: {low, high[, log][, int]} or "
                              "{choices = [...]}", key=key, source=where)
    low, high = spec["low"], spec["high"]
    integer, log = spec.get("int", False), spec.get("log", False)
    for f, v in (("int", integer), ("log", log)):
        if not isinstance(v, bool):
            raise _bad(f"{key}.{f}", v, "true or false", where)
    for f, v in (("low", low), ("high", high)):
        if not _number(v) or not math.isfinite(v) or (integer and v != int(v)):
            raise _bad(f"{key}.{f}", v, "an integer" if integer else "a finite number", where)
    if not low < high:
        raise ConfigError(f"{key!r}: low = {low!r} is not below high = {high!r}",
                          "allowed: low < high", key=key, source=where)
    if log and low <= 0:
        raise _bad(f"{key}.low", low, "a number > 0 on a log scale", where)
    for v in (low, high):  # both ends must be valid values of the setting
        study_spec.apply_settings(study.config, {key: int(v) if integer else float(v)}, where)
    return Param(key, int(low) if integer else float(low), int(high) if integer else float(high),
                 log=log, integer=integer)


def _target(name: str, spec: Any, study: Study, src: str, top_extended: int = 0) -> Target:
    where = f"{src} [target]"
    arch, sep, stat = name.partition(".")
    if not sep or arch not in study.archs:
        raise ConfigError(f"unknown statistic {name!r}", "allowed: ARCH.STAT with ARCH one of "
                          f"the file's archs ({', '.join(study.archs)})", key=name, source=where)
    if stat not in STATISTICS + DERIVED:
        close = closest(stat, STATISTICS + DERIVED)
        hint = f"did you mean {arch + '.' + close!r}? " if close else ""
        raise ConfigError(f"unknown statistic {name!r}", f"{hint}allowed: {arch}.STAT with "
                          f"STAT one of {', '.join(STATISTICS + DERIVED)}", key=name,
                          source=where)
    if stat.startswith(_NEEDS_FROZEN) and not study.frozen_control:
        raise ConfigError(f"statistic {name!r} needs the frozen control",
                          "allowed: frozen_control = true, or another statistic", key=name,
                          source=where)
    if stat.startswith(_NEEDS_EXTENDED) and study.extended_epochs == 0 and not top_extended:
        raise ConfigError(f"statistic {name!r} needs the extended life",
                          "allowed: extended_epochs > 0 or top_rung_extended_epochs > 0, or "
                          "another statistic", key=name, source=where)
    if stat.startswith(_NEEDS_SCENARIOS) and not study.scenarios:
        raise ConfigError(f"statistic {name!r} needs the adaptation scenarios",
                          "allowed: scenarios = true, or another statistic", key=name,
                          source=where)
    if _number(spec):
        spec = {"value": spec}
    if not isinstance(spec, Mapping) or "value" not in spec:
        raise _bad(name, spec, CALIBRATION_KEYS["target"], where)
    unknown = sorted(set(spec) - _TARGET_FIELDS)
    if unknown:
        raise ConfigError(f"unknown field {unknown[0]!r} in {name!r}",
                          "allowed: value, weight, scale", key=name, source=where)
    value = spec["value"]
    if not _number(value) or not math.isfinite(value):
        raise _bad(name, value, "a finite number", where)
    weight = spec.get("weight", 1.0)
    scale = spec.get("scale", abs(value) or 1.0)
    for f, v in (("weight", weight), ("scale", scale)):
        if not _number(v) or not math.isfinite(v) or v <= 0:
            raise _bad(f"{name}.{f}", v, "a finite number > 0", where)
    return Target(arch, stat, float(value), float(weight), float(scale))


def _table(d: Mapping, key: str, src: str) -> dict[str, Any]:
    t = d.get(key, {})
    if not isinstance(t, Mapping):
        raise _bad(key, t, CALIBRATION_KEYS[key], src)
    if not t:
        raise ConfigError(f"empty [{key}]", f"allowed: {CALIBRATION_KEYS[key]}", key=key,
                          source=src)
    if key == "space":  # [space.world] max_speed = {...} is "world.max_speed"
        flat: dict[str, Any] = {}
        for k, v in t.items():
            if isinstance(v, Mapping) and k in config_mod.SECTIONS and not set(v) & _SPACE_FIELDS:
                flat.update({f"{k}.{kk}": vv for kk, vv in v.items()})
            else:
                flat[k] = v
        return flat
    return dict(t)


def packaged_calibrations() -> dict[str, Path]:
    """The calibration files the package ships, by name (file name without ``.toml``),
    sorted (``files/*.toml`` beside this module)."""
    return study_spec.packaged_files("anticipate.calibration")


def calibration_path(name_or_path: str | Path) -> Path:
    """The calibration file ``name_or_path`` means: a path as given (it exists, holds a ``/``
    or ends in ``.toml``), else the packaged calibration of that name (``paper``); an
    unknown name is a one-line ConfigError listing the packaged ones."""
    return study_spec.find_file(name_or_path, packaged_calibrations(), "calibration")


def load_calibration(path: str | Path, trials: int | None = None,
                     overrides: tuple[str, ...] | list[str] = (),
                     budget: int | None = None) -> Calibration:
    """Read and validate the calibration file ``path`` (or the packaged calibration of that
    name: :func:`calibration_path`); ``trials`` replaces its ``trials``, ``overrides``
    (``--set`` items) add to its ``[set]``, ``budget`` replaces its ``budget``."""
    path = calibration_path(path)
    src = str(path)
    d = config_mod.parse_toml(config_mod.read_toml_text(
        path, "calibration file", "the path of a readable calibration TOML file"), src)
    for key in ("grid", "variant"):
        if key in d:
            raise ConfigError(f"a calibration file has no [{key}]", "a trial is one cell: the "
                              "file's [set] with the settings [space] proposes, and the "
                              "targets are statistics of its lives", key=key, source=src)
    study = study_spec.load_study(path, overrides=overrides, extra_keys=CALIBRATION_KEYS)
    n = _int_key(d, "trials", 1, MAX_TRIALS, None, src) if trials is None else trials
    if not 1 <= n <= MAX_TRIALS:
        raise _bad("trials", n, CALIBRATION_KEYS["trials"], "--trials")
    seed = _int_key(d, "seed", 0, None, 0, src)
    startup = _int_key(d, "startup_trials", 0, None, 10, src)
    confirm = _int_key(d, "confirm_runs", 0, study_spec.MAX_RUNS, 30, src)
    confirm_frozen = _bool_key(d, "confirm_frozen_control", study.frozen_control, src)
    confirm_extended = _int_key(d, "confirm_extended_epochs", 0, study_spec.MAX_EPOCHS,
                                study.extended_epochs, src)
    confirm_scenarios = _bool_key(d, "confirm_scenarios", False, src)
    space = tuple(_param(k, v, study, src) for k, v in _table(d, "space", src).items())
    racing = _racing(d, study, n, src)
    if budget is not None:
        if isinstance(budget, bool) or not isinstance(budget, int) or budget < 1:
            raise _bad("budget", budget, CALIBRATION_KEYS["budget"], "--budget")
        racing = dataclasses.replace(racing, budget=budget)
    top_extended = _int_key(d, "top_rung_extended_epochs", 0, study_spec.MAX_EPOCHS, 0, src)
    if top_extended and len(racing.rungs) < 2:
        raise ConfigError("top_rung_extended_epochs needs rungs",
                          "allowed: rungs = [R0, R1, ...] with R0 = runs, or extended_epochs "
                          "for every trial", key="top_rung_extended_epochs", source=src)
    targets = tuple(_target(k, v, study, src, top_extended)
                    for k, v in _table(d, "target", src).items())
    observed = ()
    if "observed" in d:
        observed = parse_observed(_table(d, "observed", src), study.archs, f"{src} [observed]")
    cal = Calibration(study=study, trials=n, seed=seed, startup_trials=startup,
                      confirm_runs=confirm, space=space, targets=targets, path=Path(path),
                      text=study.text, confirm_frozen_control=confirm_frozen,
                      confirm_extended_epochs=confirm_extended,
                      confirm_scenarios=confirm_scenarios, racing=racing,
                      top_rung_extended_epochs=top_extended, observed=observed)
    if racing.reference:
        for p, v in cal.defaults().items():
            param = next(q for q in space if q.key == p)
            inside = v in param.choices if param.choices else param.low <= v <= param.high
            if not inside:
                raise ConfigError(f"reference = true, but the default {p} = {v!r} is outside "
                                  "[space]", f"allowed: {param.describe()}", key=p,
                                  source=f"{src} [space]")
    return cal


def _racing(d: Mapping, study: Study, trials: int, src: str) -> Racing:
    """The racing of the file: ``rungs`` (default: one, ``runs``), ``promote``, ``budget``,
    ``reference``."""
    rungs = d.get("rungs", [study.runs])
    ok = (isinstance(rungs, list) and rungs
          and all(isinstance(r, int) and not isinstance(r, bool) for r in rungs)
          and all(1 <= r <= study_spec.MAX_RUNS for r in rungs)
          and all(b > a for a, b in zip(rungs, rungs[1:], strict=False)))
    if not ok:
        raise _bad("rungs", rungs, CALIBRATION_KEYS["rungs"], src)
    if rungs[0] != study.runs:
        raise ConfigError(f"rungs = {rungs} does not start at runs = {study.runs}",
                          "allowed: the first rung is the file's runs", key="rungs", source=src)
    promote = _int_key(d, "promote", 2, None, 3, src)
    budget = _int_key(d, "budget", 1, None, 0, src) if "budget" in d else None
    reference = _bool_key(d, "reference", False, src)
    return Racing(rungs=tuple(rungs), promote=promote, budget=budget, trials=trials,
                  archs=len(study.archs), reference=reference)


def identity_text(cal: Calibration) -> str:
    """``DIR/calibration.json``'s text."""
    return json.dumps(cal.identity(), indent=1, sort_keys=True) + "\n"


def trial_config(cal: Calibration, params: Mapping[str, Any]) -> Config:
    """The config of a trial's cell (before each job's arch and seed)."""
    return cal.trial_study(params).cells[0].config
