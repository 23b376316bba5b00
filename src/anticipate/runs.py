"""Run directories: what a run leaves on disk, written so that nothing is ever half-written.

An ``anticipate evolve`` run directory holds::

    config.toml        the whole resolved configuration (the run's identity)
    generations.csv    generation, colour, best, mean, median, std, evaluations (one row each)
    timing.csv         wall-clock seconds per generation (the one file that differs between
                       identical runs)
    checkpoint.npz     ES state after the last completed generation + the rows so far
    reevaluation.csv   the final population re-evaluated: per individual its lives' fitness
    champion.npz       the champion: genome, architecture, config, config hash, scores

Every file is written to a temporary file in the same directory and renamed over the old
one (:func:`atomic_write_bytes`), so a reader, or a run killed at any moment, only ever sees
a complete previous or a complete new version.
"""

from __future__ import annotations

import contextlib
import errno
import io
import os
import signal
import tempfile
import threading
import zipfile
import zlib
from collections.abc import Iterator, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from anticipate import config as config_mod

_UMASK = os.umask(0o022)  # read the process's umask (and put it back at once)
os.umask(_UMASK)


class RunError(Exception):
    """A problem a user can fix (bad directory, bad file): one line, no traceback."""


def atomic_write_bytes(path: str | Path, data: bytes, durable: bool = True) -> None:
    """Write ``data`` to ``path`` via a temporary file and a rename; on failure (a full or
    read-only disk, a Ctrl-C in the middle) the previous version of ``path`` is left intact,
    the temporary file is removed, and a :class:`RunError` says so.

    ``durable``: fsync before the rename, so the file survives a power loss too (~1 ms here).
    A file that is rebuilt from the checkpoint on resume (generations.csv) or only informs
    (timing.csv) skips it: a killed process loses nothing either way, and an evolution writes
    these every generation."""
    path = Path(path)
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    except OSError as e:
        raise RunError(f"cannot write in {path.parent} ({e.strerror}); "
                       f"{_previous(path)}; {_fix(e)}") from None
    try:
        with os.fdopen(fd, "wb") as f:
            # mkstemp makes the file private (0600): give it the mode a plain open() would
            try:
                mode = path.stat().st_mode & 0o777
            except OSError:
                mode = 0o666 & ~_UMASK
            os.fchmod(f.fileno(), mode)
            f.write(data)
            f.flush()
            if durable:
                os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException as e:  # OSError, or KeyboardInterrupt between write and rename
        try:
            os.unlink(tmp)
        except OSError:
            pass
        if not isinstance(e, OSError):
            raise
        raise RunError(f"could not write {path} ({e.strerror}); {_previous(path)}; "
                       f"{_fix(e)}") from None


def _previous(path: Path) -> str:
    return "its previous version is intact" if path.exists() else "nothing was written there"


def _fix(e: OSError) -> str:
    """What the user can do about a failed write."""
    if e.errno in (errno.ENOSPC, errno.EDQUOT):
        return "free some disk space and rerun the command (finished work is kept)"
    if e.errno in (errno.EROFS, errno.EACCES, errno.EPERM):
        return "choose a writable --out"
    return "check the disk and rerun the command (finished work is kept)"


@contextlib.contextmanager
def deferred_signals(signums: tuple[int, ...] = (signal.SIGINT, signal.SIGTERM)) -> Iterator[None]:
    """Hold Ctrl-C (SIGINT) and SIGTERM until the block ends, then act on them as usual.

    For a group of writes that belong together (checkpoint.npz, generations.csv and
    timing.csv of one generation): an interrupt then lands before or after the group, never
    inside it.  (SIGKILL cannot be held; each file is still atomic on its own and a resumed
    run rewrites the others from the checkpoint.)  Outside the main thread it does nothing.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    pending: list[int] = []
    previous = {}
    for sig in signums:
        try:
            previous[sig] = signal.signal(sig, lambda signum, frame: pending.append(signum))
        except (ValueError, OSError):  # pragma: no cover
            pass
    try:
        yield
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)
        for sig in dict.fromkeys(pending):
            handler = previous.get(sig)
            if callable(handler):
                handler(sig, None)
            elif handler == signal.SIG_DFL:
                os.kill(os.getpid(), sig)


def atomic_write_text(path: str | Path, text: str, durable: bool = True) -> None:
    atomic_write_bytes(path, text.encode(), durable)


def save_npz(path: str | Path, arrays: Mapping[str, Any]) -> None:
    """``np.savez`` atomically, with deterministic bytes (fixed zip timestamps)."""
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", compression=zipfile.ZIP_STORED) as zf:
        for name in sorted(arrays):
            member = io.BytesIO()
            np.lib.format.write_array(member, np.asanyarray(arrays[name]), allow_pickle=False)
            info = zipfile.ZipInfo(f"{name}.npy", date_time=(1980, 1, 1, 0, 0, 0))
            zf.writestr(info, member.getvalue())
    atomic_write_bytes(path, buf.getvalue())


def load_npz(path: str | Path, required: tuple[str, ...], what: str) -> dict[str, np.ndarray]:
    """Load an ``.npz`` written by :func:`save_npz`; a missing, truncated or corrupted file, or
    one without the ``required`` arrays, is a :class:`RunError` naming the file."""
    path = Path(path)
    if not path.exists():
        raise RunError(f"{what} {path} does not exist")
    if not path.is_file():
        raise RunError(f"{what} {path} is not a file")
    if not zipfile.is_zipfile(path):
        raise RunError(f"{what} {path} is truncated or corrupted (not an .npz archive); "
                       "rerun or resume the command that wrote it")
    try:
        with np.load(path, allow_pickle=False) as f:
            data = {k: f[k] for k in f.files}
    except ValueError as e:
        if "allow_pickle" in str(e):
            raise RunError(f"{what} {path} holds pickled Python objects: not a file anticipate "
                           "wrote") from None
        raise RunError(f"{what} {path} is truncated or corrupted ({_first_sentence(e)}); "
                       "rerun or resume the command that wrote it") from None
    except (OSError, zipfile.BadZipFile, EOFError, KeyError, zlib.error) as e:
        raise RunError(f"{what} {path} is truncated or corrupted ({_first_sentence(e)}); "
                       "rerun or resume the command that wrote it") from None
    missing = [k for k in required if k not in data]
    if missing:
        raise RunError(f"{what} {path} lacks {', '.join(missing)}: not a file anticipate wrote")
    return data


def _first_sentence(e: BaseException) -> str:
    text = str(e).strip().split(". ")[0].rstrip(".")
    return text[:120] or type(e).__name__


def write_csv(path: str | Path, header: list[str], rows: list[list[Any]],
              durable: bool = True) -> None:
    """A CSV with a header line, written atomically (``durable``: see
    :func:`atomic_write_bytes`); floats in repr form (round-trip exact)."""
    def cell(v: Any) -> str:
        if isinstance(v, (float, np.floating)):
            return repr(float(v))
        return str(v)
    lines = [",".join(header)] + [",".join(cell(v) for v in row) for row in rows]
    atomic_write_text(path, "\n".join(lines) + "\n", durable)


def read_csv(path: str | Path) -> dict[str, np.ndarray]:
    """A CSV written by :func:`write_csv` as columns (numbers where they parse)."""
    lines = Path(path).read_text().splitlines()
    header = lines[0].split(",")
    cols: list[list[str]] = [[] for _ in header]
    for line in lines[1:]:
        for c, v in zip(cols, line.split(","), strict=True):
            c.append(v)
    out: dict[str, np.ndarray] = {}
    for name, c in zip(header, cols, strict=True):
        try:
            out[name] = np.array([float(v) for v in c])
        except ValueError:
            out[name] = np.array(c)
    return out


# --------------------------------------------------------------------------------------------
# Run directories
# --------------------------------------------------------------------------------------------

def is_temp_file(path: Path) -> bool:
    """A temporary file of :func:`atomic_write_bytes` (``.NAME.RANDOM.tmp``)."""
    return path.name.startswith(".") and path.name.endswith(".tmp") and path.is_file()


def remove_temp_files(directory: str | Path, recursive: bool = False) -> int:
    """Remove the temporary files a command killed in the middle of a write left in
    ``directory``; returns how many.  (Only for a directory no other process writes now.)"""
    d = Path(directory)
    n = 0
    for p in (d.rglob(".*.tmp") if recursive else d.glob(".*.tmp")):
        if is_temp_file(p):
            p.unlink(missing_ok=True)
            n += 1
    return n


def prepare_run_dir(out: str | Path, config_toml: str, resume: bool, force: bool) -> Path:
    """Create or check a run directory for a run with ``config_toml``.

    - a new or empty directory: created, the config written;
    - the same config already there: allowed with ``resume`` (or ``force`` to start over);
      otherwise an error saying to pass ``--resume``;
    - another run's config there: refused unless ``force``.
    """
    out = Path(out)
    cfg_path = out / "config.toml"
    if out.exists() and not out.is_dir():
        raise RunError(f"output {out} exists and is not a directory; choose a directory for --out")
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise RunError(f"cannot create output directory {out} ({e.strerror}); "
                       "choose a writable --out") from None
    if not os.access(out, os.W_OK):
        raise RunError(f"output directory {out} is not writable; choose a writable --out")
    if cfg_path.exists():
        stored = cfg_path.read_text()
        same = stored == config_toml
        if force:
            for name in ("checkpoint.npz", "champion.npz", "generations.csv", "timing.csv",
                         "reevaluation.csv"):
                (out / name).unlink(missing_ok=True)
        elif not same:
            raise RunError(f"{out} holds a different run (its config.toml differs"
                           f"{_differing(stored, config_toml)}); "
                           "choose another --out, or pass --force to overwrite it")
        elif not resume:
            raise RunError(f"{out} already holds this run; pass --resume to continue it "
                           "(or --force to start it over)")
    elif any(not is_temp_file(p) for p in out.iterdir()) and not force:
        raise RunError(f"{out} is not empty and holds no anticipate run; "
                       "choose another --out, or pass --force")
    remove_temp_files(out)
    atomic_write_text(cfg_path, config_toml)
    return out


def config_differences(a: config_mod.Config, b: config_mod.Config) -> list[str]:
    """The dotted keys whose values differ between two configs."""
    da, db = config_mod.as_dict(a), config_mod.as_dict(b)
    return [f"{s}.{k}" for s in da for k in da[s] if da[s][k] != db[s][k]]


def _differing(stored_toml: str, config_toml: str) -> str:
    """`` in key, key`` for a message, or nothing when the stored config does not parse."""
    try:
        keys = config_differences(config_mod.from_toml(stored_toml),
                                  config_mod.from_toml(config_toml))
    except config_mod.ConfigError:
        return ""
    if not keys:
        return ""
    return " in " + ", ".join(keys[:4]) + (f" and {len(keys) - 4} more" if len(keys) > 4 else "")


def stored_config(run_dir: str | Path) -> config_mod.Config:
    """The config stored in a run directory (for ``--resume DIR``)."""
    path = Path(run_dir) / "config.toml"
    if not path.is_file():
        raise RunError(f"{run_dir} holds no run to resume (no config.toml)")
    return config_mod.from_toml(path.read_text(), source=str(path))


@dataclass(frozen=True)
class Champion:
    """An evolved controller: what ``champion.npz`` holds."""

    genome: np.ndarray
    arch: str
    config: config_mod.Config
    config_hash: str
    scores: np.ndarray        # fitness of each re-evaluation life
    score: float              # the score that made it champion (mean or max of ``scores``)
    seed: int
    path: str = ""


CHAMPION_KEYS = ("genome", "arch", "config", "config_hash", "scores", "score", "seed")


def save_champion(path: str | Path, champ: Champion) -> None:
    save_npz(path, {
        "genome": champ.genome, "arch": np.array(champ.arch),
        "config": np.array(config_mod.to_toml(champ.config)),
        "config_hash": np.array(champ.config_hash), "scores": champ.scores,
        "score": np.array(champ.score), "seed": np.array(champ.seed),
    })


def load_champion(path: str | Path, arch: str | None = None,
                  config: config_mod.Config | None = None) -> Champion:
    """Load a ``champion.npz`` (or the one inside a run directory); checks it is complete, that
    its genome fits its architecture and, if ``arch`` is given, that it is of that kind; if
    ``config`` is given, that it was evolved with that configuration."""
    from anticipate import controllers

    path = Path(path)
    if path.is_dir():
        path = path / "champion.npz"
    d = load_npz(path, CHAMPION_KEYS, "champion")
    a = str(d["arch"])
    try:
        ctrl = controllers.get(a)
    except ValueError as e:
        raise RunError(f"champion {path}: {e}") from None
    if arch is not None and a != arch:
        raise RunError(f"champion {path} is an {a!r} controller, not {arch!r}; "
                       f"pass a champion of architecture {arch!r}")
    genome = np.asarray(d["genome"], dtype=np.float64)
    if genome.shape != (ctrl.n_genes,):
        raise RunError(f"champion {path}: genome has shape {genome.shape}, an {a} genome has "
                       f"{ctrl.n_genes} genes")
    cfg = config_mod.from_toml(str(d["config"]), source=f"{path} (config)")
    h = str(d["config_hash"])
    if config_mod.config_hash(cfg) != h:
        raise RunError(f"champion {path}: its config does not match its config hash {h} "
                       "(the file was altered)")
    if config is not None and h != config_mod.config_hash(config):
        keys = config_differences(cfg, config)
        raise RunError(f"champion {path} was evolved with another config (hash {h}, this command "
                       f"needs {config_mod.config_hash(config)}; they differ in "
                       f"{', '.join(keys[:4]) or 'comments only'}); pass a champion of this config")
    return Champion(genome, a, cfg, h, np.asarray(d["scores"]), float(d["score"]),
                    int(d["seed"]), str(path))
