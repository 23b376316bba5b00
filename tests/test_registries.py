"""The controller and preset registries drive the config (issue 15, item 2): a new
architecture or preset is one module (or one value) and one ``register`` line, with no edit
of ``anticipate.config``.  tests/toy_controller.py is such an architecture."""

from __future__ import annotations

import dataclasses
import subprocess
import sys
import tomllib

import numpy as np
import pytest

import toy_controller
from anticipate import controllers, files
from anticipate.cli import main
from anticipate.config import (
    PRESET_DOCS,
    PRESETS,
    ConfigError,
    ControllerConfig,
    config_hash,
    from_toml,
    load_config,
    preset,
    register_preset,
    replace,
    to_toml,
)
from anticipate.controllers.base import Controller
from anticipate.protocol import runs
from test_config_pins import PINNED


@pytest.fixture
def registries():
    """Whatever a test registers is gone after it: the registries are process-wide, and
    the pinned TOML (tests/test_config_pins.py) lists the registered architectures."""
    saved = [(d, dict(d)) for d in (controllers.REGISTRY, PRESETS, PRESET_DOCS)]
    yield
    for d, items in saved:
        d.clear()
        d.update(items)


def _learner(name: str, setting: str) -> Controller:
    """A learning architecture reading ``setting`` (the toy's step: it is never run here)."""
    return dataclasses.replace(toy_controller.CONTROLLER, name=name, learns=True,
                               learning_rate_setting=setting)


# --- controllers -----------------------------------------------------------------------------


def test_builtin_learning_rates_come_from_their_controllers():
    """Each architecture's rate is the [controller] key its module names (at the default the
    config declares for it); one that does not learn reads none."""
    cfg = ControllerConfig()
    for c in controllers.REGISTRY.values():
        rate = ControllerConfig(arch=c.name).learning_rate
        if c.learns:
            assert rate == getattr(cfg, c.learning_rate_setting)
        else:
            assert c.learning_rate_setting is None and rate == 0.0
    assert (cfg.aaa_learning_rate, cfg.autoteaching_learning_rate) == (0.1, 0.2)
    over = replace(load_config(), **{"controller.arch": "autoteaching",
                                     "controller.autoteaching_learning_rate": 0.05})
    assert over.controller.learning_rate == 0.05


def test_arch_is_checked_against_the_registry_when_validated(registries, capsys):
    """An unregistered name is refused with the registered ones and the closest; once
    registered (after the config was imported) it is accepted and listed by config show."""
    with pytest.raises(ConfigError) as e:
        load_config(overrides=["controller.arch=toy"])
    assert str(e.value) == ("invalid value for 'controller.arch': 'toy' in --set "
                            "controller.arch=toy; allowed: one of 'reactive', 'autoteaching', "
                            "'aaa', 'aaa_errin', 'aaa_hidden', 'recurrent'")
    with pytest.raises(ConfigError, match=r"allowed: one of .*; did you mean 'autoteaching'\?"):
        ControllerConfig(arch="autoteach")

    assert controllers.register(toy_controller.CONTROLLER) is toy_controller.CONTROLLER
    cfg = load_config("quick", overrides=["controller.arch=toy"])
    assert cfg.controller.arch == "toy" and cfg.controller.learning_rate == 0.0
    assert "toy" in controllers.ARCHITECTURES
    listed = ("#   allowed: one of 'reactive', 'autoteaching', 'aaa', 'aaa_errin', 'aaa_hidden', "
              "'recurrent', 'toy'")
    assert listed in to_toml(cfg)
    capsys.readouterr()
    assert main(["config", "show", "--set", "controller.arch=toy"]) == 0
    assert listed in capsys.readouterr().out
    assert from_toml(to_toml(cfg)) == cfg
    with pytest.raises(ConfigError, match=r"did you mean 'toy'\?"):
        ControllerConfig(arch="tyo")


def test_registering_changes_no_stored_hash(registries):
    """config_hash hashes values, not the comments that list the registry: registering an
    architecture leaves every pinned hash where it was."""
    controllers.register(toy_controller.CONTROLLER)
    for name, overrides, expected, _ in PINNED:
        assert config_hash(load_config(name, overrides=list(overrides))) == expected


def test_controllers_do_not_import_the_config():
    """Data flows one way: the config reads the controller registry, a controller never reads
    the config (so there is no import cycle to break, now or when one is added)."""
    code = ("import sys, anticipate.controllers; "
            "sys.exit('anticipate.config' in sys.modules)")
    assert subprocess.run([sys.executable, "-c", code]).returncode == 0


def test_register_refuses_what_would_make_a_name_ambiguous(registries):
    """The same object twice is fine; another controller under a taken name, a name that
    cannot name a kernel, or something that is not a Controller is refused."""
    controllers.register(controllers.get("aaa"))
    other = dataclasses.replace(toy_controller.CONTROLLER, name="aaa")
    with pytest.raises(ValueError, match="'aaa' is already registered"):
        controllers.register(other)
    with pytest.raises(ValueError, match="not a Python identifier"):
        controllers.register(dataclasses.replace(toy_controller.CONTROLLER, name="toy-2"))
    with pytest.raises(TypeError):
        controllers.register("toy")  # type: ignore[arg-type]
    assert controllers.get("aaa").name == "aaa" and "toy-2" not in controllers.REGISTRY


def test_a_learning_controller_must_name_its_rate():
    """learns and learning_rate_setting go together: a learner without a rate would learn
    nothing, a non-learner with one would be misread."""
    with pytest.raises(ValueError, match="exactly when learns is true"):
        dataclasses.replace(toy_controller.CONTROLLER, learns=True)
    with pytest.raises(ValueError, match="exactly when learns is true"):
        dataclasses.replace(toy_controller.CONTROLLER, learning_rate_setting="aaa_learning_rate")


def test_a_learning_controller_reads_the_key_it_names(registries):
    """A registered learner reads the [controller] key it names; a key that does not exist
    is refused when the config is validated, naming the keys there are."""
    controllers.register(_learner("toylearner", "aaa_learning_rate"))
    cfg = load_config(overrides=["controller.arch=toylearner", "controller.aaa_learning_rate=0.3"])
    assert cfg.controller.learning_rate == 0.3
    controllers.register(_learner("toybad", "toy_learning_rate"))
    with pytest.raises(ConfigError) as e:
        load_config(overrides=["controller.arch=toybad"])
    assert str(e.value) == (
        "invalid value for 'controller.arch': 'toybad' in --set controller.arch=toybad; "
        "allowed: an architecture whose learning_rate_setting is one of 'aaa_learning_rate', "
        "'autoteaching_learning_rate' (this one names 'toy_learning_rate')")


def test_a_fourth_architecture_evolves_from_the_command_line(registries, tmp_path, capsys):
    """`anticipate evolve --arch toy` runs a controller defined outside the package after its
    one register line: the kernel compiles for it, the run directory holds its champion."""
    controllers.register(toy_controller.CONTROLLER)
    out = tmp_path / "toy"
    assert main(["evolve", "--arch", "toy", "--preset", "quick", "--seed", "1", "--out", str(out),
                 "--set", "evolution.generations=2", "--quiet"]) == 0
    champion = runs.load_champion(out, arch="toy")
    assert champion.arch == "toy" and champion.genome.shape == (10,)
    assert np.isfinite(champion.score)
    stored = tomllib.loads((out / "config.toml").read_text())
    assert stored["controller"]["arch"] == "toy"
    assert runs.stored_config(out).controller.arch == "toy"
    assert len(files.read_csv(out / "generations.csv")["generation"]) == 2


# --- presets ---------------------------------------------------------------------------------


def test_builtin_presets_are_registered_with_docs():
    """paper, nolfi1997 and quick, in that order, each with a line on what it is for."""
    assert list(PRESETS) == ["paper", "nolfi1997", "quick"]
    assert list(PRESET_DOCS) == list(PRESETS) and all(PRESET_DOCS.values())


def test_register_preset_is_one_line(registries, tmp_path):
    """A registered preset works everywhere a preset name does: --preset, a TOML file's
    ``preset = "..."``; a misspelt one gets the closest name."""
    long = register_preset("paperlong", replace(preset("paper"), **{"evolution.generations": 400}),
                           "the paper's protocol, twice the generations")
    assert load_config("paperlong") == long and PRESET_DOCS["paperlong"].startswith("the paper")
    f = tmp_path / "run.toml"
    f.write_text('preset = "paperlong"\n[run]\nseed = 4\n')
    assert load_config(file=f).evolution.generations == 400
    with pytest.raises(ConfigError, match=r"unknown preset 'paperlng'; did you mean 'paperlong'\?"):
        load_config("paperlng")


def test_register_preset_refuses_rebinding_a_name(registries):
    """A preset name means one config in a process; an equal config again is fine."""
    register_preset("quick", preset("quick"), "a tiny budget for smoke tests")
    with pytest.raises(ValueError, match="'quick' is already registered"):
        register_preset("quick", preset("paper"), "not quick")
    with pytest.raises(ValueError, match="one-line doc"):
        register_preset("nodoc", preset("paper"), "")
    with pytest.raises(TypeError):
        register_preset("notaconfig", {"run": {}}, "a dict")  # type: ignore[arg-type]
    assert preset("quick").evolution.generations == 5


def test_the_config_names_the_package_architectures_in_registry_order():
    """config.sections names the package's architectures so that a config loads without the
    controller modules (numba); the names and their order are the registry's."""
    from anticipate.config import sections

    assert sections._BUILTIN_ARCHS == tuple(controllers.REGISTRY)[:len(sections._BUILTIN_ARCHS)]
    assert set(sections._BUILTIN_ARCHS) <= set(controllers.REGISTRY)


def test_a_config_loads_without_numba():
    """Importing the settings and loading a config (presets, TOML, --set) loads no numba."""
    import subprocess
    import sys

    code = ("import sys, anticipate.config as c\n"
            "cfg = c.load_config('quick', overrides=['controller.arch=autoteaching'])\n"
            "c.from_toml(c.to_toml(cfg))\n"
            "print('numba' in sys.modules)\n")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip() == "False"


# --- a built-in is never replaced without a word ---------------------------------------------


def test_no_registry_replaces_a_builtin_silently(registries):
    """Every registry a user extends (architectures, tasks, presets, executors) refuses to
    bind a built-in's name to something else, with an error naming it; registering the same
    object again is fine, and the built-in is still there afterwards."""
    from anticipate import tasks
    from anticipate.studies import executors

    with pytest.raises(ValueError, match="architecture 'reactive' is already registered"):
        controllers.register(dataclasses.replace(toy_controller.CONTROLLER, name="reactive"))
    target = tasks.get("target")
    with pytest.raises(ValueError, match="task 'target' is already registered"):
        tasks.register(dataclasses.replace(target, doc=target.doc + " (another)"))
    assert tasks.register(target) is target and tasks.get("target") is target
    with pytest.raises(ValueError, match="preset 'paper' is already registered"):
        register_preset("paper", preset("quick"), "not the paper's")

    builtin = executors.EXECUTORS["inline"]

    class Mine(executors.Executor):
        name = "inline"

    for bind in (lambda: executors.EXECUTORS.__setitem__("inline", Mine),
                 lambda: executors.EXECUTORS.update(inline=Mine),
                 lambda: executors.register_executor("inline", Mine)):
        with pytest.raises(ValueError, match=r"executor 'inline' is already registered "
                           r"\(anticipate\.studies\.executors\.inline\.InlineExecutor\); "
                           r"register Mine under another name, or pass replace=True"):
            bind()
        assert executors.EXECUTORS["inline"] is builtin
    executors.EXECUTORS["inline"] = builtin  # the same class again: nothing happens
    assert list(executors.EXECUTORS) == ["local", "inline", "ray"]


def test_an_executor_registry_takes_new_names_and_replaces_only_on_purpose():
    """A new name is one line (``EXECUTORS["mine"] = Mine``) and get_executor finds it;
    ``register_executor(name, cls, replace=True)`` replaces a built-in; a name that is not an
    identifier, or a class that is not an Executor, is refused."""
    from anticipate.studies import executors

    saved = dict(executors.EXECUTORS)

    class Mine(executors.Executor):
        name = "mine"

    try:
        executors.EXECUTORS["mine"] = Mine
        assert isinstance(executors.get_executor("mine"), Mine)
        assert executors.register_executor("inline", Mine, replace=True) is Mine
        assert isinstance(executors.get_executor("inline"), Mine)
        with pytest.raises(ValueError, match="allowed: a Python identifier"):
            executors.EXECUTORS["my executor"] = Mine
        with pytest.raises(TypeError, match="a subclass of Executor"):
            executors.EXECUTORS["other"] = dict  # type: ignore[assignment]
    finally:
        dict.clear(executors.EXECUTORS)
        dict.update(executors.EXECUTORS, saved)
    assert list(executors.EXECUTORS) == ["local", "inline", "ray"]
