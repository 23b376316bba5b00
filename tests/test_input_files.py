"""Every input path is checked before it is read (:func:`anticipate.files.read_input`): a
FIFO, a device (``/dev/zero``), a directory and a 2 GB file, given as each kind of input file
(a sensor table, a config file, a study file, a calibration file, a champion), are each
refused in one ``error:`` line naming the file and what it is, exit 2, at once: within 2 s
and under 200 MB of memory, where an unchecked read blocks for ever (a FIFO) or fills memory
without end (``/dev/zero``).  Nothing is written in ``--out``.

Each case runs the command line in a subprocess, which measures its own ``main()``: the
package is imported before the clock starts, so the time and the memory (the growth of the
process's peak, ``ru_maxrss``) are the refusal's, not those of numba's and Optuna's imports
(about 230 MB here, whatever the input)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from anticipate import files

#: the command that reads each kind of input file, PATH standing for it and OUT for its --out
COMMANDS = {
    "sensor table": ["evolve", "--arch", "aaa", "--seed", "1", "--preset", "quick", "--out",
                     "OUT", "--set", "sensors.model=table", "--set", "sensors.table_file=PATH"],
    "config file": ["config", "show", "--config", "PATH"],
    "study file": ["study", "PATH", "--out", "OUT"],
    "calibration file": ["calibrate", "PATH", "--out", "OUT"],
    "champion": ["longrun", "PATH", "--epochs", "10", "--schedule", "white:10", "--out", "OUT"],
}
#: what each bad input is called in the error line
BAD = {"fifo": "a FIFO", "device": "a character device", "directory": "a directory",
       "sparse": "too large"}

#: the child: imports first, then the clock and main(); its result on the last stdout line
CHILD = """\
import json, resource, sys, time
import anticipate.cli, anticipate.config, anticipate.kernel, anticipate.protocol.runs
import anticipate.sim.sensors, anticipate.studies.spec, anticipate.calibration.spec
peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
t = time.perf_counter()
rc = anticipate.cli.main(sys.argv[1:])
s = time.perf_counter() - t
mb = (resource.getrusage(resource.RUSAGE_SELF).ru_maxrss - peak) / 1024
print(json.dumps({"rc": rc, "seconds": s, "mb": mb}))
"""


@pytest.fixture(scope="module")
def bad_inputs(tmp_path_factory) -> dict[str, Path]:
    d = tmp_path_factory.mktemp("bad-inputs")
    os.mkfifo(d / "fifo")
    (d / "directory").mkdir()
    with open(d / "sparse", "wb") as f:  # 2 GB, no block of it on disk
        f.truncate(2 * 10**9)
    return {"fifo": d / "fifo", "device": Path("/dev/zero"), "directory": d / "directory",
            "sparse": d / "sparse"}


@pytest.mark.parametrize("bad", list(BAD))
@pytest.mark.parametrize("kind", list(COMMANDS))
def test_a_bad_input_file_is_refused_at_once_in_one_line(bad_inputs, tmp_path, kind, bad):
    """The ``kind`` given as a FIFO, /dev/zero, a directory or a 2 GB sparse file: exit 2,
    stderr one line ``error: ...`` naming the path (and, but for a directory given as a
    champion, which names a run directory, what it is), in under 2 s and 200 MB; --out is not
    made."""
    path, out = bad_inputs[bad], tmp_path / "out"
    argv = [a.replace("PATH", str(path)).replace("OUT", str(out)) for a in COMMANDS[kind]]
    p = subprocess.run([sys.executable, "-c", CHILD, *argv], capture_output=True, text=True,
                       timeout=120)
    assert p.returncode == 0, p.stderr[-3000:]
    got = json.loads(p.stdout.strip().splitlines()[-1])
    lines = p.stderr.strip().splitlines()
    assert got["rc"] == 2 and len(lines) == 1 and lines[0].startswith("error: "), p.stderr
    assert "Traceback" not in p.stderr
    assert str(path) in lines[0], lines[0]
    if not (kind == "champion" and bad == "directory"):  # DIR means DIR/champion.npz
        assert BAD[bad] in lines[0], lines[0]
    assert got["seconds"] < 2.0, got
    assert got["mb"] < 200, got
    assert not out.exists()


def test_the_checks_name_what_the_path_is(bad_inputs, tmp_path):
    """read_input in-process: what each path is, and that nothing of it was read; a regular
    file within its bound is read whole; a missing one is the OSError its loader words."""
    for bad, what in BAD.items():
        with pytest.raises(files.InputFileError, match=what) as e:
            files.read_input(bad_inputs[bad], "sensor table")
        assert str(e.value).startswith(f"sensor table {bad_inputs[bad]} is {what}")
    ok = tmp_path / "ok.toml"
    ok.write_bytes(b"x = 1\n")
    assert files.read_input(ok, "config file") == b"x = 1\n"
    with pytest.raises(files.InputFileError, match=r"too large: 6 bytes, over the 5 bytes"):
        files.read_input(ok, "config file", limit=5)
    with pytest.raises(FileNotFoundError):
        files.read_input(tmp_path / "none.toml", "config file")
    assert files.input_limit("sensor table") == files.INPUT_LIMITS["sensor table"]
    assert files.input_limit("checkpoint") == files.DEFAULT_INPUT_LIMIT


def test_a_binary_file_as_a_sensor_table_is_one_line(tmp_path):
    """Bytes that are not text, where a .sample table is expected: a SampleFileError naming
    the line, not a UnicodeDecodeError."""
    from anticipate.sim import sensors

    p = tmp_path / "t.sample"
    p.write_bytes(b"8 180 20 5 5\n\xff\xfe\n")
    with pytest.raises(sensors.SampleFileError, match=r"line 2: byte ff is not text"):
        sensors.load_sample(p)


#: the record a command keeps in its --out, read when it is run again there
RECORDS = {
    "monitor": (["monitor", "CHAMP", "--epochs", "10", "--schedule", "white:10", "--out", "OUT"],
                "monitor.json", "monitored life's record"),
    "longrun": (["longrun", "CHAMP", "--epochs", "10", "--schedule", "white:10", "--out", "OUT",
                 "--quiet"], "longrun.json", "long life's record"),
    "trajectories": (["trajectories", "CHAMP", "--starts", "2", "--adapt", "white:10", "--out",
                      "OUT"], "trajectories.json", "trajectories' record"),
    "reproduce": (["reproduce", "--scale", "quick", "--runs", "1", "--archs", "aaa", "--out",
                   "OUT", "--quiet"], "reproduce.json", "reproduction plan"),
    "plot": (["plot", "OUT"], "reproduce.json", "reproduction plan"),
}


@pytest.fixture(scope="module")
def champion_file(tmp_path_factory) -> Path:
    """An AAA champion.npz (its genome drawn, never evolved): enough for a command to get as
    far as its --out."""
    import numpy as np

    from anticipate import config, controllers
    from anticipate.protocol import runs

    cfg = config.load_config("quick", overrides=["controller.arch=aaa"])
    path = tmp_path_factory.mktemp("champion") / "champion.npz"
    genome = np.random.default_rng(1).uniform(-1, 1, controllers.get("aaa").n_genes)
    runs.save_champion(path, runs.Champion(genome, "aaa", cfg, config.config_hash(cfg),
                                           np.zeros(3), 0.0, 1))
    return path


@pytest.mark.parametrize("command", list(RECORDS))
def test_a_fifo_where_a_command_keeps_its_record_is_refused(champion_file, tmp_path, command):
    """A FIFO in --out where the command keeps the record it compares a rerun with
    (monitor.json, longrun.json, trajectories.json, reproduce.json, which plot reads too):
    one error line naming it, exit 2, instead of a read that waits for a writer for ever."""
    argv, name, what = RECORDS[command]
    out = tmp_path / "out"
    out.mkdir()
    os.mkfifo(out / name)
    if command == "trajectories":  # the record is read when there are trajectories to check
        (out / "trajectories.npz").write_bytes(b"")
    argv = [a.replace("CHAMP", str(champion_file)).replace("OUT", str(out)) for a in argv]
    p = subprocess.run([sys.executable, "-m", "anticipate.cli", *argv], capture_output=True,
                       text=True, timeout=120)
    assert p.returncode == 2, p.stderr[-3000:]
    assert p.stderr.splitlines() == [f"error: {what} {out / name} is a FIFO, not a regular file"]


@pytest.mark.parametrize("name", ["cells.json", "results.csv", "scenarios.csv"])
def test_a_fifo_among_a_stored_studys_tables_is_refused_in_one_line(tmp_path, name):
    """``study --replot DIR`` and ``report --check`` over a study whose table is a FIFO: one
    ``error:`` line naming it, exit 2, no hang."""
    import shutil

    root = tmp_path / "repo"
    study = root / "docs" / "results" / "paper-100"
    shutil.copytree(Path(__file__).resolve().parents[1] / "docs" / "results" / "paper-100",
                    study)
    (study / name).unlink(missing_ok=True)
    os.mkfifo(study / name)
    (root / "docs" / "page.md").write_text(
        "<!-- BEGIN report:paper-100/archs -->\n<!-- END report:paper-100/archs -->\n")
    for argv in (["study", "--replot", str(study)], ["report", "--check", "--root", str(root)]):
        p = subprocess.run([sys.executable, "-m", "anticipate.cli", *argv], capture_output=True,
                           text=True, timeout=60)
        lines = p.stderr.strip().splitlines()
        assert p.returncode == 2 and len(lines) == 1 and lines[0].startswith("error: "), p.stderr
        assert "a FIFO" in lines[0] and name in lines[0], lines[0]
