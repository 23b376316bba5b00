"""Tests of anticipate.config: presets, TOML round trip, overrides, validation messages."""

from __future__ import annotations

import dataclasses
import math
import tomllib

import pytest

from anticipate.config import (
    PRESETS,
    SECTIONS,
    Config,
    ConfigError,
    ControllerConfig,
    EvolutionConfig,
    SensorConfig,
    WorldConfig,
    as_dict,
    config_hash,
    field_docs,
    from_dict,
    from_toml,
    load_config,
    preset,
    replace,
    to_toml,
    with_overrides,
)


@pytest.mark.parametrize("name", sorted(PRESETS))
def test_preset_round_trips_through_toml(name):
    """to_toml then from_toml gives back an equal Config, with and without comments."""
    cfg = preset(name)
    assert from_toml(to_toml(cfg)) == cfg
    assert from_toml(to_toml(cfg, comments=False)) == cfg
    # from a different base too: the TOML is the whole config
    other = "quick" if name != "quick" else "paper"
    assert from_toml(to_toml(cfg), base=preset(other)) == cfg


@pytest.mark.parametrize("name", sorted(PRESETS))
def test_preset_round_trips_through_dict(name):
    """as_dict then from_dict gives back an equal Config."""
    cfg = preset(name)
    assert from_dict(as_dict(cfg)) == cfg


def test_paper_preset_is_the_default_and_matches_spec():
    """The paper preset is Config() and holds SPEC §1's values."""
    cfg = preset("paper")
    assert cfg == Config()
    assert (cfg.world.arena_width, cfg.world.arena_height) == (0.60, 0.20)
    assert cfg.world.epoch_steps == 500 and cfg.world.time_step == 0.1
    assert (cfg.evolution.mu, cfg.evolution.lam, cfg.evolution.selection) == (20, 100, "plus")
    assert cfg.evolution.mutation_rate == 0.1 and cfg.evolution.mutation_sigma == 0.5
    assert cfg.evolution.crossover_rate == 0.4
    assert cfg.controller.genome_bound == 10.0 and cfg.controller.init_range == 1.0
    assert cfg.controller.learning_rate == 0.1
    assert dataclasses.replace(cfg.controller, arch="autoteaching").learning_rate == 0.2
    assert dataclasses.replace(cfg.controller, arch="reactive").learning_rate == 0.0
    assert cfg.run.seed == 1


def test_other_presets():
    """nolfi1997 is the original (mu, lam)-ES; quick is a tiny budget."""
    n = preset("nolfi1997").evolution
    assert (n.selection, n.mutation, n.mutation_amplitude, n.crossover_rate) == (
        "comma", "uniform", 1.0, 0.0,
    )
    q = preset("quick")
    assert (q.evolution.generations, q.evolution.mu, q.evolution.lam) == (5, 4, 12)
    assert (q.evolution.epochs, q.evolution.final_lives, q.world.epoch_steps) == (2, 2, 100)


def test_every_field_is_documented_with_unit_key():
    """Every setting has a non-empty doc and a unit entry, and to_toml comments each key."""
    docs = field_docs()
    assert len(docs) == sum(len(dataclasses.fields(c)) for c in SECTIONS.values())
    text = to_toml(Config())
    lines = text.splitlines()
    for key, (doc, unit) in docs.items():
        assert doc
        assert isinstance(unit, str)
        name = key.split(".")[1]
        i = next(i for i, ln in enumerate(lines) if ln.startswith(f"{name} = "))
        assert lines[i - 2] == f"# {doc}" + (f" [{unit}]" if unit else "")


def test_to_toml_is_valid_toml_in_section_order():
    """to_toml is readable by tomllib and lists the sections in order."""
    data = tomllib.loads(to_toml(preset("quick")))
    assert list(data) == list(SECTIONS)
    assert data["evolution"]["mu"] == 4


def test_toml_strings_with_special_characters_round_trip():
    """Strings are escaped so that any path survives the round trip."""
    path = 'dir with "quotes"\\and\ttab\u00e9\x7f.sample'
    cfg = replace(Config(), **{"sensors.model": "table", "sensors.table_file": path})
    assert from_toml(to_toml(cfg)) == cfg


def test_curve_params_tuple_round_trip():
    """A non-empty curve_params tuple round-trips and ints are stored as floats."""
    cfg = replace(Config(), **{"sensors.curve_params": [0, 0.04, 0.011, 3e-7]})
    assert cfg.sensors.curve_params == (0.0, 0.04, 0.011, 3e-7)
    assert all(type(v) is float for v in cfg.sensors.curve_params)
    assert from_toml(to_toml(cfg)) == cfg


def test_config_hash_stable_and_sensitive():
    """config_hash is 12 hex digits, equal for equal configs, different when a value changes."""
    h = config_hash(Config())
    assert len(h) == 12 and int(h, 16) >= 0
    assert config_hash(Config()) == h == config_hash(from_toml(to_toml(Config())))
    assert config_hash(replace(Config(), **{"evolution.generations": 201})) != h
    assert config_hash(replace(Config(), **{"run.seed": 2})) != h
    assert config_hash(preset("quick")) != h


def test_from_toml_overrides_base_and_preset_key():
    """Keys in a TOML override the base; a top-level preset key selects the base."""
    cfg = from_toml("[evolution]\ngenerations = 7\n")
    assert cfg == replace(preset("paper"), **{"evolution.generations": 7})
    cfg = from_toml('preset = "quick"\n[evolution]\nmu = 3\n')
    assert cfg.evolution.mu == 3 and cfg.evolution.lam == 12 and cfg.world.epoch_steps == 100
    with pytest.raises(ConfigError, match=r"unknown preset 'quik'.*did you mean 'quick'"):
        from_toml('preset = "quik"\n', source="run.toml")


def test_load_config_layers_preset_file_overrides(tmp_path):
    """load_config applies preset, then file, then --set overrides."""
    f = tmp_path / "run.toml"
    f.write_text("[evolution]\ngenerations = 9\nmu = 3\n")
    cfg = load_config("quick", f, ["evolution.mu=2"])
    assert cfg.evolution.generations == 9 and cfg.evolution.mu == 2
    assert cfg.evolution.lam == 12  # from the preset


@pytest.mark.parametrize(
    "item, key, expected",
    [
        ("evolution.generations=50", "evolution.generations", 50),
        ("evolution.mutation_rate=0.25", "evolution.mutation_rate", 0.25),
        ("world.arena_width=1", "world.arena_width", 1.0),  # int accepted for a float
        ("controller.learning=false", "controller.learning", False),
        ("evolution.reevaluate_parents = true", "evolution.reevaluate_parents", True),
        ('sensors.model="table"', "sensors.model", "table"),
        ("sensors.model=table", "sensors.model", "table"),
        ("sensors.table_file=data/khepera-wall.sample", "sensors.table_file",
         "data/khepera-wall.sample"),
        ("sensors.table_file=2024", "sensors.table_file", "2024"),
        ("sensors.curve_params=[0.01, 0.04, 0.01, 0]", "sensors.curve_params",
         (0.01, 0.04, 0.01, 0.0)),
    ],
)
def test_set_overrides(item, key, expected):
    """--set values are parsed as TOML values, or as bare strings, and typed by the field."""
    extra = ["sensors.table_file=x.sample"] if "model" in item else []
    cfg = load_config("paper", overrides=[item, *extra])
    section, name = key.split(".")
    value = getattr(getattr(cfg, section), name)
    assert value == expected and type(value) is type(expected)


def test_replace_and_with_overrides():
    """replace / with_overrides give validated copies; the original is unchanged."""
    base = Config()
    a = replace(base, **{"evolution.generations": 5, "run.seed": 9})
    b = with_overrides(base, {"evolution.generations": 5, "run.seed": 9})
    assert a == b and a.evolution.generations == 5 and base.evolution.generations == 200
    with pytest.raises(dataclasses.FrozenInstanceError):
        a.run.seed = 3  # type: ignore[misc]


# --- errors ----------------------------------------------------------------------------------


def test_unknown_key_names_closest_valid_key(tmp_path):
    """An unknown key names the file and the closest valid key."""
    f = tmp_path / "run.toml"
    f.write_text("[evolution]\nmutaton_rate = 0.2\n")
    with pytest.raises(ConfigError) as e:
        load_config(file=f)
    assert str(e.value) == (
        f"unknown key 'evolution.mutaton_rate' in {f}; did you mean 'evolution.mutation_rate'?"
    )
    assert e.value.key == "evolution.mutaton_rate"


def test_unknown_key_in_wrong_section_and_unknown_section():
    """A key in the wrong section points to its section; a misspelt section is suggested."""
    with pytest.raises(ConfigError, match=r"unknown key 'world.mu'.*did you mean 'evolution.mu'"):
        from_toml("[world]\nmu = 3\n")
    with pytest.raises(ConfigError, match=r"unknown section 'evolutoin'.*did you mean 'evolution'"):
        from_toml("[evolutoin]\nmu = 3\n")
    with pytest.raises(ConfigError, match=r"unknown key 'evolution.mutaton_rate' in --set"):
        load_config(overrides=["evolution.mutaton_rate=0.1"])
    with pytest.raises(ConfigError, match=r"did you mean 'evolution.mutation_rate'"):
        replace(Config(), **{"evolution.mutaton_rate": 0.1})


@pytest.mark.parametrize(
    "toml, key, value, allowed",
    [
        ("[evolution]\nmu = 2.5\n", "evolution.mu", "2.5", "an integer in [1, 100000]"),
        ("[evolution]\nmu = true\n", "evolution.mu", "True", "an integer in [1, 100000]"),
        ('[evolution]\nmutation_rate = "high"\n', "evolution.mutation_rate", "'high'",
         "a finite number in [0, 1]"),
        ("[controller]\nlearning = 1\n", "controller.learning", "1", "a boolean"),
        ("[sensors]\nmodel = 3\n", "sensors.model", "3", "one of 'curve', 'table'"),
        ("[sensors]\ncurve_params = 1.0\n", "sensors.curve_params", "1.0", "an array"),
    ],
)
def test_wrong_type_is_rejected(toml, key, value, allowed):
    """A value of the wrong type (bool is not int, int is not bool) names key, value, allowed."""
    with pytest.raises(ConfigError) as e:
        from_toml(toml, source="run.toml")
    msg = str(e.value)
    assert msg.startswith(f"invalid type for '{key}': {value}")
    assert "in run.toml" in msg and f"allowed: {allowed}" in msg


@pytest.mark.parametrize(
    "overrides, key, value, allowed",
    [
        (["evolution.epochs=-1"], "evolution.epochs", "-1", "an integer in [1, 100000]"),
        (["evolution.mutation_rate=1.5"], "evolution.mutation_rate", "1.5",
         "a finite number in [0, 1]"),
        (["evolution.crossover_rate=-0.1"], "evolution.crossover_rate", "-0.1",
         "a finite number in [0, 1]"),
        (["evolution.selection=comma", "evolution.mu=200"], "evolution.lam", "100",
         "lam >= mu (200) with selection = 'comma'"),
        (["controller.aaa_learning_rate=inf"], "controller.aaa_learning_rate", "inf",
         "a finite number >= 0"),
        (["controller.autoteaching_learning_rate=nan"], "controller.autoteaching_learning_rate",
         "nan", "a finite number >= 0"),
        (["controller.aaa_learning_rate=-0.1"], "controller.aaa_learning_rate", "-0.1",
         "a finite number >= 0"),
        (["controller.arch=lstm"], "controller.arch", "'lstm'",
         "one of 'reactive', 'autoteaching', 'aaa'"),
        (["evolution.selection=plussy"], "evolution.selection", "'plussy'",
         "one of 'plus', 'comma'"),
        (["world.epoch_steps=0"], "world.epoch_steps", "0", "an integer in [1, 100000]"),
        (["world.epoch_steps=100001"], "world.epoch_steps", "100001",
         "an integer in [1, 100000]"),
        (["world.robot_radius=0.1"], "world.robot_radius", "0.1",
         "2 * (robot_radius + start_margin) < min(arena_width, arena_height)"),
        (["world.arena_height=0.07"], "world.arena_height", "0.07",
         "half the shorter arena side >= the IR range d_max = 0.0400472 m "
         "(sensors.curve_params[1])"),
        (["sensors.dark_factor=0"], "sensors.dark_factor", "0.0", "a finite number in (0, 1]"),
        (["sensors.noise_sigma=-0.01"], "sensors.noise_sigma", "-0.01", "a finite number >= 0"),
        (["run.seed=-1"], "run.seed", "-1", "an integer >= 0"),
        (["run.threads=-2"], "run.threads", "-2", "an integer >= 0"),
        (["controller.genome_bound=0"], "controller.genome_bound", "0.0", "a finite number > 0"),
        (["controller.init_range=11"], "controller.init_range", "11.0",
         "0 < init_range <= genome_bound (10.0)"),
        (["evolution.generations=-1"], "evolution.generations", "-1", "an integer >= 0"),
    ],
)
def test_out_of_range_is_rejected(overrides, key, value, allowed):
    """An out-of-range value names key, value and the allowed range."""
    with pytest.raises(ConfigError) as e:
        load_config(overrides=overrides)
    msg = str(e.value)
    assert msg.startswith(f"invalid value for '{key}': {value} in --set")
    assert f"allowed: {allowed}" in msg
    assert e.value.key == key


def test_errors_from_code_have_no_source():
    """Constructing a section in code validates too; the message has no file."""
    with pytest.raises(ConfigError) as e:
        EvolutionConfig(mutation_rate=2.0)
    assert str(e.value) == (
        "invalid value for 'evolution.mutation_rate': 2.0; allowed: a finite number in [0, 1]"
    )
    with pytest.raises(ConfigError, match="evolution.mu"):
        EvolutionConfig(mu=True)
    with pytest.raises(ConfigError, match="world.arena_width"):
        WorldConfig(arena_width=math.inf)
    with pytest.raises(ConfigError, match="invalid type for 'world'"):
        Config(world=SensorConfig())  # type: ignore[arg-type]


def test_table_model_needs_table_file():
    """sensors.model = 'table' without a table_file is rejected, with it accepted."""
    with pytest.raises(ConfigError) as e:
        load_config(overrides=["sensors.model=table"])
    msg = str(e.value)
    assert "sensors.table_file" in msg and "non-empty path" in msg
    with pytest.raises(ConfigError, match="sensors.table_file"):
        SensorConfig(model="table")
    cfg = load_config(overrides=["sensors.model=table", "sensors.table_file=k.sample"])
    assert cfg.sensors.table_file == "k.sample"


def test_malformed_toml_gives_file_and_line(tmp_path):
    """A TOML syntax error names the file and the line."""
    f = tmp_path / "bad.toml"
    f.write_text("[evolution]\nmu = 4\nlam = = 5\n")
    with pytest.raises(ConfigError) as e:
        load_config(file=f)
    msg = str(e.value)
    assert msg.startswith(f"malformed TOML in {f}, line 3;")
    assert e.value.line == 3 and e.value.source == str(f)
    with pytest.raises(ConfigError, match=r"malformed TOML in <string>"):
        from_toml('[run]\nseed = "1\n')


def test_malformed_override_and_missing_file(tmp_path):
    """A --set item without '=' and an unreadable file raise ConfigError."""
    with pytest.raises(ConfigError, match="malformed override 'evolution.mu'"):
        load_config(overrides=["evolution.mu"])
    with pytest.raises(ConfigError, match="cannot read config file"):
        load_config(file=tmp_path / "missing.toml")
    with pytest.raises(ConfigError, match="unknown preset 'papr'.*did you mean 'paper'"):
        load_config("papr")


def test_config_error_is_value_error():
    """ConfigError is a ValueError, so generic handlers catch it."""
    assert issubclass(ConfigError, ValueError)
    with pytest.raises(ValueError):
        ControllerConfig(arch="none")


@pytest.mark.parametrize("params",
                         ["[1.0, 2.0]", "[0.04, 0.01, 0.01, 0.0]", "[0.0, 0.1, 0.001, 0.0]"])
def test_bad_curve_params_are_refused(params):
    """curve_params must be 4 numbers with 0 <= d_sat < d_max and d_max - d_sat <= 8 decay."""
    with pytest.raises(ConfigError, match="sensors.curve_params.*d_sat, d_max, decay, k_angle"):
        load_config(overrides=[f"sensors.curve_params={params}"])
