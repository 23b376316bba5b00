"""Run directories: what a run leaves on disk, written so that nothing is ever half-written.

An ``anticipate evolve`` run directory holds::

    config.toml        the whole resolved configuration (the run's identity)
    generations.csv    generation, colour, best, mean, median, std, evaluations (one row each)
    timing.csv         wall-clock seconds and robot-steps per generation (a run evolved with
                       others: its share of their kernel call, by robot-steps); the one file
                       that differs between identical runs
    checkpoint.npz     ES state after the last completed generation + the rows so far
    reevaluation.csv   the final population re-evaluated: per individual its lives' fitness
    champion.npz       the champion: genome, architecture, config, config hash, scores


Every file is written atomically (:mod:`anticipate.files`): a reader, or a run killed at
any moment, only ever sees a complete previous or a complete new version.
"""

from __future__ import annotations

import os
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from anticipate import config as config_mod
from anticipate import files

#: seconds between two checkpoints of an evolution (``--checkpoint-seconds``): a SIGKILL or a
#: lost machine costs at most this much work a run; Ctrl-C, SIGTERM and errors save first and
#: lose nothing.  Every generation (0) cost a small study a sixth of its time in writes
#: (checkpoint.npz with its fsync, a few ms a run and generation), and results do not depend
#: on it
CHECKPOINT_SECONDS = 10.0


__all__ = [
    "CHAMPION_KEYS", "CHECKPOINT_SECONDS", "Champion", "config_differences", "load_champion",
    "make_out", "make_run_dir", "prepare_out", "prepare_run_dir", "same_settings",
    "save_champion", "stored_config",
]


def same_settings(a: str, b: str) -> bool:
    """Whether two config.toml texts hold the same settings: equal texts, or equal hashes
    (:func:`anticipate.config.config_hash`: the canonical TOML of the settings that change
    results, so an older config.toml that holds ``run.threads`` is the same run)."""
    if a == b:
        return True
    try:
        return (config_mod.config_hash(config_mod.from_toml(a))
                == config_mod.config_hash(config_mod.from_toml(b)))
    except config_mod.ConfigError:  # a damaged or foreign file is another run
        return False


def make_run_dir(out: str | Path) -> Path:
    """Create a run directory (or say why it cannot be), and check it can be written: the
    first step of :func:`prepare_run_dir`, before :func:`~anticipate.files.hold_lock`."""
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise files.RunError(f"output {out} exists and is not a directory; choose a directory "
                             "for --out")
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise files.RunError(f"cannot create output directory {out} ({e.strerror}); "
                             "choose a writable --out") from None
    if not os.access(out, os.W_OK):
        raise files.RunError(f"output directory {out} is not writable; choose a writable --out")
    return out


def prepare_run_dir(out: str | Path, config_toml: str, resume: bool, force: bool, *,
                    options: bool = True) -> Path:
    """Create or check a run directory for a run with ``config_toml``.

    - a new or empty directory: created, the config written;
    - the same config already there: allowed with ``resume`` (or ``force`` to start over);
      otherwise an error saying to pass ``--resume``.  The same config: the same settings
      (:func:`same_settings`), whatever the comments say, so a run written before a
      setting's description was reworded resumes (and gets the new comments);
    - another run's config there: refused unless ``force``.

    ``options``: whether a message may advise ``evolve``'s ``--out``, ``--resume`` and
    ``--force``; a study's job (whose directory the study names, and which resumes by itself)
    passes False, and its messages say what to do with the directory instead.
    """
    out = make_run_dir(out)
    cfg_path = out / "config.toml"
    if cfg_path.exists():
        stored = files.read_input(cfg_path, "config file").decode("utf-8", "replace")
        same = same_settings(stored, config_toml)
        if force:
            for name in ("checkpoint.npz", "champion.npz", "generations.csv", "timing.csv",
                         "reevaluation.csv"):
                (out / name).unlink(missing_ok=True)
        elif not same:
            fix = ("choose another --out, or pass --force to overwrite it" if options else
                   "delete that directory and rerun the command to run this job again")
            raise files.RunError(f"{out} holds a different run (its config.toml differs"
                                 f"{_differing(stored, config_toml)}); {fix}")
        elif not resume:
            raise files.RunError(f"{out} already holds this run; pass --resume to continue it "
                                 "(or --force to start it over)" if options else
                                 f"{out} already holds this run")
    elif not force and any(not (files.is_temp_file(p) or files.is_lock_file(p))
                           for p in out.iterdir()):
        fix = ("choose another --out, or pass --force" if options else
               "delete that directory and rerun the command to run this job again")
        raise files.RunError(f"{out} is not empty and holds no anticipate run; {fix}")
    files.remove_temp_files(out)
    files.atomic_write_text(cfg_path, config_toml)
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
        raise files.RunError(f"{run_dir} holds no run to resume (no config.toml)")
    return config_mod.from_toml(files.read_input(path, "config file").decode("utf-8", "replace"),
                                source=str(path))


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
    files.save_npz(path, {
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
    d = files.load_npz(path, CHAMPION_KEYS, "champion")
    a = str(d["arch"])
    try:
        ctrl = controllers.get(a)
    except ValueError as e:
        raise files.RunError(f"champion {path}: {e}") from None
    if arch is not None and a != arch:
        raise files.RunError(f"champion {path} is an {a!r} controller, not {arch!r}; "
                             f"pass a champion of architecture {arch!r}")
    genome = np.asarray(d["genome"], dtype=np.float64)
    if genome.shape != (ctrl.n_genes,):
        raise files.RunError(f"champion {path}: genome has shape {genome.shape}, an {a} genome has "
                             f"{ctrl.n_genes} genes")
    cfg = config_mod.from_toml(str(d["config"]), source=f"{path} (config)")
    h = str(d["config_hash"])
    if h not in config_mod.hashes(cfg):
        raise files.RunError(f"champion {path}: its config does not match its config hash {h} "
                             "(the file was altered)")
    if config is not None and config_mod.config_hash(cfg) != config_mod.config_hash(config):
        keys = config_differences(cfg, config)
        raise files.RunError(f"champion {path} was evolved with another config (hash {h}, this "
                             f"command needs {config_mod.config_hash(config)}; they differ in "
                             f"{', '.join(keys[:4]) or 'comments only'}); pass a champion of "
                             "this config")
    return Champion(genome, a, cfg, h, np.asarray(d["scores"]), float(d["score"]),
                    int(d["seed"]), str(path))


def make_out(out: str | Path) -> Path:
    """Create an output directory (or say why it cannot be): the first step of
    :func:`prepare_out`, before :func:`~anticipate.files.hold_lock`."""
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise files.RunError(f"--out {out} exists and is not a directory; choose a directory")
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise files.RunError(f"cannot create --out {out} ({e.strerror}); choose a writable "
                             "directory") from None
    return out


def prepare_out(out: str | Path, own: tuple[str, ...], force: bool, what: str,
                recursive: bool = False, *, can_force: bool = True) -> Path:
    """Check an output directory before work starts: create it (or say why it cannot be),
    check it can be written, and refuse one that holds something other than this command's
    own files (``own``: the names that mark them) unless ``force``; the message advises
    ``--force`` only where the command has it (``can_force``).  Then the temporary files a
    killed command left are removed: a command that holds the directory's lock
    (:func:`~anticipate.files.hold_lock`) takes it before this, so that none are another's."""
    out = make_out(out)
    try:
        fd, probe = tempfile.mkstemp(prefix=".write-test.", suffix=".tmp", dir=out)
    except OSError as e:
        raise files.RunError(f"cannot write in --out {out} ({e.strerror}); choose a writable "
                             "directory") from None
    os.close(fd)
    os.unlink(probe)
    names = {p.name for p in out.iterdir() if not (files.is_temp_file(p) or files.is_lock_file(p))}
    if names and not names & set(own) and not force:
        fix = ("choose another --out, or pass --force to write there anyway" if can_force
               else "choose another --out")
        raise files.RunError(f"--out {out} is not empty and holds no {what}; {fix}")
    files.remove_temp_files(out, recursive=recursive)  # left by a command killed while writing
    return out
