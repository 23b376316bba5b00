"""anticipate.data: where a data file named by a setting is found (ANTICIPATE_DATA, then
./data, then ../shared/data beside the checkout); a missing one is a one-line error saying
where it was looked for and where it comes from; everything that needs the real-robot tables
still works, or says why not, without them."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from anticipate import data
from anticipate.cli import main
from anticipate.config import load_config
from anticipate.files import RunError
from anticipate.kernel import KernelParams

WALL = "khepera-wall.sample"


@pytest.fixture
def dirs(tmp_path, monkeypatch) -> dict[str, Path]:
    """Folders a, b (for ANTICIPATE_DATA) and f (the only fallback), all empty; the current
    directory an empty one."""
    d = {k: tmp_path / k for k in ("a", "b", "f", "cwd")}
    for p in d.values():
        p.mkdir()
    monkeypatch.chdir(d["cwd"])
    monkeypatch.delenv(data.ENV_VAR, raising=False)
    monkeypatch.setattr(data, "fallback_dirs", lambda: [d["f"]])
    return d


# ------------------------------------------------------------------------------ the lookup

def test_the_environment_variable_comes_before_the_fallbacks(dirs, monkeypatch):
    """A file in the fallback folder is found there; ANTICIPATE_DATA naming another folder
    that also holds it wins; a file only in the fallback is still found."""
    (dirs["f"] / WALL).write_text("f")
    assert data.find(WALL) == dirs["f"] / WALL
    monkeypatch.setenv(data.ENV_VAR, str(dirs["a"]))
    assert data.find(WALL) == dirs["f"] / WALL
    (dirs["a"] / WALL).write_text("a")
    assert data.find(WALL) == dirs["a"] / WALL
    assert data.search_dirs() == [dirs["a"], dirs["f"]]


def test_several_folders_in_order(dirs, monkeypatch):
    """ANTICIPATE_DATA=a<pathsep>b: a file only in b is found in b, one in both in a; empty
    entries are ignored; a name in none of them is None."""
    monkeypatch.setenv(data.ENV_VAR, os.pathsep.join([str(dirs["a"]), "", str(dirs["b"])]))
    assert data.env_dirs() == [dirs["a"], dirs["b"]]
    (dirs["b"] / WALL).write_text("b")
    assert data.find(WALL) == dirs["b"] / WALL
    (dirs["a"] / WALL).write_text("a")
    assert data.find(WALL) == dirs["a"] / WALL
    assert data.find("nothing.sample") is None


def test_the_default_fallbacks_are_dot_data_then_shared_data_beside_the_checkout(tmp_path,
                                                                                 monkeypatch):
    """Without ANTICIPATE_DATA: ./data of the current directory first, then ../shared/data
    beside the source checkout this module runs from."""
    monkeypatch.chdir(tmp_path)
    monkeypatch.delenv(data.ENV_VAR, raising=False)
    fallbacks = data.fallback_dirs()
    assert fallbacks[0] == tmp_path / "data"
    root = Path(data.__file__).resolve().parents[2]
    if (root / "pyproject.toml").is_file():
        assert fallbacks[1:] == [root.parent / "shared" / "data"]
    write = tmp_path / "data" / "made-up.sample"
    write.parent.mkdir()
    write.write_text("x")
    assert data.find("made-up.sample") == write


def test_resolve_uses_an_existing_path_as_given_and_looks_up_the_rest(dirs, monkeypatch):
    """A path that exists (relative to the current directory) is used as given, even when a
    data folder holds the same name; a relative path that does not exist is looked up in the
    folders by its path, then by its file name; an absolute one is not looked up."""
    monkeypatch.setenv(data.ENV_VAR, str(dirs["a"]))
    (dirs["a"] / WALL).write_text("a")
    (dirs["cwd"] / WALL).write_text("here")
    assert data.resolve(WALL) == Path(WALL)
    (dirs["cwd"] / WALL).unlink()
    assert data.resolve(WALL) == dirs["a"] / WALL
    assert data.resolve(f"old/place/{WALL}") == dirs["a"] / WALL
    (dirs["a"] / "sub").mkdir()
    (dirs["a"] / "sub" / WALL).write_text("sub")
    assert data.resolve(f"sub/{WALL}") == dirs["a"] / "sub" / WALL
    with pytest.raises(RunError):
        data.resolve(str(dirs["b"] / WALL))
    assert data.locate("") is None


def test_a_missing_file_is_one_line_saying_where_it_looked_and_where_it_comes_from(dirs,
                                                                                   monkeypatch):
    monkeypatch.setenv(data.ENV_VAR, str(dirs["a"]))
    with pytest.raises(RunError) as e:
        data.resolve(WALL)
    msg = str(e.value)
    assert "\n" not in msg
    assert msg.startswith(f"data file {WALL} not found (looked in ")
    assert str(dirs["a"]) in msg and str(dirs["f"]) in msg and str(dirs["cwd"]) in msg
    assert msg.endswith("it comes from evorobotpy2, folder xdiscrim/, file khepera-wall.sample;"
                        " put it in a folder named by ANTICIPATE_DATA")
    monkeypatch.delenv(data.ENV_VAR)
    assert "ANTICIPATE_DATA (not set)" in data.missing_message(WALL)
    other = data.missing_message("mine.sample")
    assert "evorobotpy2" not in other and "folder named by ANTICIPATE_DATA" in other
    assert data.origin(f"x/{WALL}") == "evorobotpy2, folder xdiscrim/, file khepera-wall.sample"
    assert data.origin("mine.sample") is None


# ------------------------------------------------------------------------ settings use it

def test_a_table_setting_may_name_the_file_alone(made_up_data):
    """sensors.table_file = "khepera-wall.sample" (and task.object_table_file) read the file
    the data folder holds."""
    wall, cyl = made_up_data / WALL, made_up_data / "khepera-scylinder.sample"
    cfg = load_config("quick", overrides=["sensors.model=table", f"sensors.table_file={WALL}",
                                          "task.kind=tracking",
                                          "task.object_table_file=khepera-scylinder.sample"])
    p = KernelParams.from_config(cfg)
    assert p.table.path == str(wall) and p.object_table.path == str(cyl)


def test_a_missing_table_is_one_line_and_exit_2_before_any_work(no_data, tmp_path, capsys):
    """evolve with sensors.table_file = khepera-wall.sample and no data folder: one line
    ``error: ...`` naming the file and where it comes from, exit 2, no run directory."""
    out = tmp_path / "run"
    rc = main(["evolve", "--arch", "aaa", "--seed", "1", "--out", str(out), "--preset", "quick",
               "--set", "sensors.model=table", "--set", f"sensors.table_file={WALL}"])
    err = capsys.readouterr().err.strip()
    assert rc == 2 and "\n" not in err, err
    assert err.startswith(f"error: data file {WALL} not found") and str(no_data) in err
    assert "evorobotpy2, folder xdiscrim/" in err and "ANTICIPATE_DATA" in err
    assert not out.exists()


# ------------------------------------------------------------------ a fresh clone, no data

def test_the_shipped_studies_load_without_any_data_folder(no_data, tmp_path, monkeypatch):
    """As in a fresh clone (no ANTICIPATE_DATA folder with the tables, no ./data, no
    ../shared/data): the shipped-study checks of test_study_files pass, the assumption
    study's table cell being the one skipped; the study starts (its directory says which cell
    it leaves out) instead of refusing."""
    from anticipate.studies import executors, runner, spec
    from test_study_files import check_shipped_studies

    monkeypatch.chdir(tmp_path)
    assert data.find(WALL) is None
    check_shipped_studies()
    a = spec.load_study("assumptions")
    assert [c.id for c in a.skipped] == ["c15"]
    run = runner.StudyRun(a, tmp_path / "out", executors.get_executor("local", 1), False)
    assert len(run.rows) == 15 * 2 * 30
    skipped = (tmp_path / "out" / runner.SKIPPED).read_text()
    assert '"id": "c15"' in skipped and str(no_data) in skipped
