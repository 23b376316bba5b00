"""The data files a config reads (the real-robot sensor and object tables), each read once
per process: what :meth:`~anticipate.kernel.KernelParams.from_config` loads and
:func:`check_data_files` checks when a config is loaded."""

from __future__ import annotations

import os
from pathlib import Path
from typing import TYPE_CHECKING

from anticipate import data
from anticipate.files import RunError
from anticipate.sim import sensors

if TYPE_CHECKING:
    from anticipate.config import Config

__all__ = ["check_data_files", "data_files", "load_tables"]

_TABLES: dict[tuple, sensors.SampleTable] = {}


def _load_table(path: str) -> sensors.SampleTable:
    """A sample table, read once per process (keyed by path, size and modification time).
    ``path`` is a setting's: the file as given, else looked up by :mod:`anticipate.data`
    (``ANTICIPATE_DATA``); nowhere is a one-line RunError saying where it comes from."""
    given = Path(path).expanduser()
    # a path that names its file exactly (absolute) is read as given: the loader says what is
    # wrong with it; a bare name or relative path is looked up (ANTICIPATE_DATA, ...)
    path = str(given if given.is_absolute() else data.resolve(path))
    try:
        st = os.stat(path)
        key = (os.path.abspath(path), st.st_size, st.st_mtime_ns)
    except OSError:
        return sensors.load_sample(path)  # let the loader say what is wrong
    if key not in _TABLES:
        _TABLES[key] = sensors.load_sample(path)
    return _TABLES[key]


def _table_setting(key: str, path: str) -> sensors.SampleTable:
    """The sample table a setting names, or a RunError naming the setting and the file."""
    try:
        return _load_table(path)
    except RunError as e:  # not found in any data folder
        raise RunError(f"{e} (the file of {key}; allowed: the path of a readable "
                       "EvoRobot .sample file, or its name in a data folder)") from None
    except sensors.SampleFileError as e:
        if e.line == 0:  # not readable at all
            why = str(e).split(": line 0: ", 1)[-1]
            raise RunError(f"{key} {e.path}: {why}; allowed: the path of "
                           "a readable EvoRobot .sample file") from None
        raise RunError(f"malformed {key} {e}") from None


def data_files(cfg: Config) -> list[tuple[str, str]]:
    """The data-file settings ``(key, value)`` a config reads: the sensor table of
    ``sensors.model = "table"``, and the tracking task's object table when it names one."""
    s, t = cfg.sensors, cfg.task
    if s.model != "table":
        return []
    files = [("sensors.table_file", s.table_file)]
    if t.kind == "tracking" and t.object_table_file:
        files.append(("task.object_table_file", t.object_table_file))
    return files


def check_data_files(cfg: Config) -> None:
    """Read every data file ``cfg`` names (:func:`data_files`; each read once per process), so
    that a missing or malformed one is a one-line RunError before any work starts."""
    for key, path in data_files(cfg):
        _table_setting(key, path)




def load_tables(cfg: Config) -> dict[str, sensors.SampleTable]:
    """The tables ``cfg`` reads, by setting (:func:`data_files`), each read once per
    process; a missing or malformed one is a one-line RunError naming the setting."""
    return {k: _table_setting(k, v) for k, v in data_files(cfg)}
