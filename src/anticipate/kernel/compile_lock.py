"""Compile once a machine: the lock that lets one process compile while the others wait.

Every worker of a study (local processes, Ray actors) needs the same kernel variants.  The
first to miss one takes an exclusive lock in numba's cache directory and compiles; the others
wait on the lock, find the variants compiled when they get it, and load them from the cache.
"""

from __future__ import annotations

import contextlib
import fcntl
import os
import tempfile
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path
from typing import Any

__all__ = ["compile_once", "ensure_compiled", "lock_path"]


def lock_path() -> Path:
    """The compile lock of this machine: in numba's cache directory (``NUMBA_CACHE_DIR``, or
    the package's ``__pycache__`` where numba caches by default), else the temp directory."""
    cache = os.environ.get("NUMBA_CACHE_DIR")
    if cache:
        d = Path(cache)
    else:
        d = Path(__file__).resolve().parents[1] / "__pycache__"
    try:
        d.mkdir(parents=True, exist_ok=True)
        if os.access(d, os.W_OK):
            return d / "anticipate-compile.lock"
    except OSError:
        pass
    return Path(tempfile.gettempdir()) / "anticipate-compile.lock"


@contextlib.contextmanager
def _locked(path: Path) -> Iterator[None]:
    with open(path, "a") as f:
        fcntl.lockf(f, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.lockf(f, fcntl.LOCK_UN)


def compile_once(missing: Callable[[], Sequence], compile_: Callable[[Sequence], None],
                 lock: Path) -> bool:
    """Compile what ``missing()`` lists, once on this machine: when something is missing, take
    the exclusive lock ``lock``, ask again (another process may have compiled it meanwhile)
    and compile the rest.  Returns whether this call compiled anything."""
    if not missing():
        return False
    with _locked(lock):
        todo = missing()
        if not todo:
            return False
        compile_(todo)
        return True


def ensure_compiled(variants: Sequence[Any]) -> bool:
    """The kernel ``variants`` (:func:`anticipate.kernel.config_variants`), compiled once on
    this machine."""
    from anticipate.kernel.build import compile_variants, is_compiled

    variants = list(variants)
    return compile_once(lambda: [v for v in variants if not is_compiled(v)],
                        lambda todo: compile_variants(todo), lock_path())
