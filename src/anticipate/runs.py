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

import io
import os
import tempfile
import zipfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from anticipate import config as config_mod


class RunError(Exception):
    """A problem a user can fix (bad directory, bad file): one line, no traceback."""


def atomic_write_bytes(path: str | Path, data: bytes) -> None:
    """Write ``data`` to ``path`` via a temporary file and a rename; on failure the previous
    version of ``path`` is left intact and a :class:`RunError` says why."""
    path = Path(path)
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    except OSError as e:
        raise RunError(f"cannot write in {path.parent}: {e.strerror}") from None
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except OSError as e:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        raise RunError(f"could not write {path} ({e.strerror}); its previous version is intact") from None


def atomic_write_text(path: str | Path, text: str) -> None:
    atomic_write_bytes(path, text.encode())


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
    if not path.is_file():
        raise RunError(f"{what} {path} does not exist")
    try:
        with np.load(path, allow_pickle=False) as f:
            data = {k: f[k] for k in f.files}
    except (OSError, ValueError, zipfile.BadZipFile, EOFError) as e:
        raise RunError(f"{what} {path} is truncated or corrupted ({e}); "
                       "rerun or resume the command that wrote it") from None
    missing = [k for k in required if k not in data]
    if missing:
        raise RunError(f"{what} {path} lacks {', '.join(missing)}: not a file anticipate wrote")
    return data


def write_csv(path: str | Path, header: list[str], rows: list[list[Any]]) -> None:
    """A CSV with a header line, written atomically; floats in repr form (round-trip exact)."""
    def cell(v: Any) -> str:
        if isinstance(v, (float, np.floating)):
            return repr(float(v))
        return str(v)
    lines = [",".join(header)] + [",".join(cell(v) for v in row) for row in rows]
    atomic_write_text(path, "\n".join(lines) + "\n")


def read_csv(path: str | Path) -> dict[str, np.ndarray]:
    """A CSV written by :func:`write_csv` as columns (numbers where they parse)."""
    lines = Path(path).read_text().splitlines()
    header = lines[0].split(",")
    cols: list[list[str]] = [[] for _ in header]
    for line in lines[1:]:
        for c, v in zip(cols, line.split(",")):
            c.append(v)
    out: dict[str, np.ndarray] = {}
    for name, c in zip(header, cols):
        try:
            out[name] = np.array([float(v) for v in c])
        except ValueError:
            out[name] = np.array(c)
    return out


# --------------------------------------------------------------------------------------------
# Run directories
# --------------------------------------------------------------------------------------------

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
        raise RunError(f"output {out} exists and is not a directory")
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise RunError(f"cannot create output directory {out}: {e.strerror}") from None
    if not os.access(out, os.W_OK):
        raise RunError(f"output directory {out} is not writable")
    if cfg_path.exists():
        same = cfg_path.read_text() == config_toml
        if force:
            for name in ("checkpoint.npz", "champion.npz", "generations.csv", "timing.csv",
                         "reevaluation.csv"):
                (out / name).unlink(missing_ok=True)
        elif not same:
            raise RunError(f"{out} holds a different run (its config.toml differs); "
                           "choose another --out, or pass --force to overwrite it")
        elif not resume:
            raise RunError(f"{out} already holds this run; pass --resume to continue it "
                           "(or --force to start it over)")
    elif any(out.iterdir()) and not force:
        raise RunError(f"{out} is not empty and holds no anticipate run; "
                       "choose another --out, or pass --force")
    for stale in out.glob(".*.tmp"):  # left by a run killed in the middle of a write
        stale.unlink(missing_ok=True)
    atomic_write_text(cfg_path, config_toml)
    return out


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
        "genome": champ.genome, "arch": np.array(champ.arch), "config": np.array(config_mod.to_toml(champ.config)),
        "config_hash": np.array(champ.config_hash), "scores": champ.scores,
        "score": np.array(champ.score), "seed": np.array(champ.seed),
    })


def load_champion(path: str | Path, arch: str | None = None) -> Champion:
    """Load a ``champion.npz`` (or the one inside a run directory); checks it is complete, that
    its genome fits its architecture and, if ``arch`` is given, that it is of that kind."""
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
        raise RunError(f"champion {path} is an {a!r} controller, not {arch!r}")
    genome = np.asarray(d["genome"], dtype=np.float64)
    if genome.shape != (ctrl.n_genes,):
        raise RunError(f"champion {path}: genome has shape {genome.shape}, an {a} genome has "
                       f"{ctrl.n_genes} genes")
    cfg = config_mod.from_toml(str(d["config"]), source=f"{path} (config)")
    h = str(d["config_hash"])
    if config_mod.config_hash(cfg) != h:
        raise RunError(f"champion {path}: its config does not match its config hash {h} "
                       "(the file was altered)")
    return Champion(genome, a, cfg, h, np.asarray(d["scores"]), float(d["score"]),
                    int(d["seed"]), str(path))
