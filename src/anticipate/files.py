"""Files written so that nothing is ever half-written: atomic writes, npz, CSV, temp files,
the lock that keeps one command at a time in an output directory, and input files checked
before they are read.

Every file is written to a temporary file in the same directory and renamed over the old
one (:func:`atomic_write_bytes`), so a reader, or a command killed at any moment, only ever
sees a complete previous or a complete new version.  A command that writes a directory for
a long time (``study``, ``calibrate``, ``reproduce``, ``evolve``) holds its lock
(:func:`hold_lock`) meanwhile, so that a second one started on it refuses at once instead of
racing the first.  A low module: every layer may use it, and it imports only the standard
library, numpy and :mod:`anticipate.faults` (the tests' faults at named moments).

Every file a command reads goes through :func:`read_input` or :func:`open_input` first: it
must be a regular file no larger than its kind's bound (:data:`INPUT_LIMITS`), so a FIFO, a
device, a directory or a disk image given by mistake is refused at once in one line, instead
of a read that blocks, or fills memory, without end.
"""

from __future__ import annotations

import contextlib
import csv
import datetime
import errno
import fcntl
import io
import json
import os
import shlex
import signal
import socket
import stat
import sys
import tempfile
import threading
import time
import zipfile
import zlib
from collections.abc import Iterator, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from anticipate import faults

_UMASK = os.umask(0o022)  # read the process's umask (and put it back at once)
os.umask(_UMASK)


class RunError(Exception):
    """A problem a user can fix (bad directory, bad file): one line, no traceback."""


# --------------------------------------------------------------------------------------------
# Input files
# --------------------------------------------------------------------------------------------

_MB = 10**6
#: the largest input file of each kind, in bytes: far above any real one (a sensor table is
#: 0.27 MB, a TOML file a few kB, a champion a few kB), far below what would fill memory
INPUT_LIMITS: dict[str, int] = {
    "sensor table": 16 * _MB,
    "config file": 4 * _MB,
    "study file": 4 * _MB,
    "calibration file": 4 * _MB,
    "champion": 64 * _MB,
}
#: the bound of a kind not in :data:`INPUT_LIMITS` (the tables and checkpoints a command
#: wrote itself, read back on resume)
DEFAULT_INPUT_LIMIT = 16_000 * _MB

_NOT_REGULAR = ((stat.S_ISDIR, "a directory"), (stat.S_ISFIFO, "a FIFO"),
                (stat.S_ISCHR, "a character device"), (stat.S_ISBLK, "a block device"),
                (stat.S_ISSOCK, "a socket"))


class InputFileError(RunError):
    """An input path that names no readable regular file of a sensible size: one line naming
    the file, its kind and what it is.  ``reason`` is that last part alone (``a FIFO, not a
    regular file``), for a loader that words its own error around it."""

    def __init__(self, path: str | Path, what: str, reason: str) -> None:
        self.path, self.what, self.reason = str(path), what, reason
        super().__init__(f"{what} {path} is {reason}")


def input_limit(what: str) -> int:
    """The largest ``what`` (a kind of :data:`INPUT_LIMITS`) that is read, in bytes."""
    return INPUT_LIMITS.get(what, DEFAULT_INPUT_LIMIT)


def _size(n: int) -> str:
    for unit, scale in (("GB", 10**9), ("MB", 10**6), ("kB", 10**3)):
        if n >= scale:
            return f"{n / scale:.3g} {unit}"
    return f"{n} bytes"


def _check_input(st: os.stat_result, path: str | Path, what: str, limit: int) -> None:
    for test, name in _NOT_REGULAR:
        if test(st.st_mode):
            raise InputFileError(path, what, f"{name}, not a regular file")
    if not stat.S_ISREG(st.st_mode):
        raise InputFileError(path, what, "not a regular file")
    if st.st_size > limit:
        raise InputFileError(path, what, f"too large: {_size(st.st_size)}, over the "
                                          f"{_size(limit)} a {what} may be")


@contextlib.contextmanager
def open_input(path: str | Path, what: str,
               limit: int | None = None) -> Iterator[io.BufferedReader]:
    """The input file ``path`` (a ``what``: ``sensor table``, ``config file``, ...) open for
    reading, once it is known to be a regular file of at most ``limit`` bytes (default: its
    kind's, :func:`input_limit`); else an :class:`InputFileError`, before a byte is read.

    The path is checked before it is opened (so a device is not even opened), then the open
    file again (so a FIFO or device put there in between is caught too); it is opened
    without blocking, so even then the open returns at once.  A path that does not exist or
    cannot be opened raises the ``OSError`` (each loader words its own "cannot read")."""
    limit = input_limit(what) if limit is None else limit
    _check_input(os.stat(path), path, what, limit)
    fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK | os.O_CLOEXEC)
    try:
        _check_input(os.fstat(fd), path, what, limit)
        os.set_blocking(fd, True)
        f = os.fdopen(fd, "rb")
    except BaseException:
        os.close(fd)
        raise
    with f:
        yield f


def read_input(path: str | Path, what: str, limit: int | None = None) -> bytes:
    """The bytes of the input file ``path`` (a ``what``), checked as :func:`open_input` does;
    a file that grew past ``limit`` while it was read is refused too."""
    limit = input_limit(what) if limit is None else limit
    with open_input(path, what, limit) as f:
        data = f.read(limit + 1)
    if len(data) > limit:
        raise InputFileError(path, what, f"too large: over the {_size(limit)} a {what} may "
                                          "be")
    return data


def read_input_text(path: str | Path, what: str, limit: int | None = None) -> str:
    """The text of the input file ``path`` (a ``what``), checked as :func:`read_input` does
    and decoded as UTF-8 (bytes that are not raise ``UnicodeDecodeError``, which each loader
    words as its own one line)."""
    return read_input(path, what, limit).decode("utf-8")


def read_input_csv(path: str | Path, what: str) -> list[list[str]]:
    """The rows of the CSV input file ``path`` (a ``what``), read as :func:`read_input_text`
    reads it; text that is not UTF-8, a file that cannot be read and a malformed CSV are each
    one :class:`RunError` line naming the file."""
    try:
        text = read_input_text(path, what)
    except UnicodeDecodeError:
        raise RunError(f"{path} is not a text CSV file") from None
    except InputFileError:
        raise
    except OSError as e:
        raise RunError(f"cannot read {path} ({e.strerror})") from None
    try:
        return list(csv.reader(io.StringIO(text)))
    except csv.Error as e:
        raise RunError(f"{path} is not a valid CSV file ({e})") from None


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
        raise RunError(f"cannot write in {path.parent} ({why(e)}); "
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
            faults.at("write", path)  # a test's full disk or kill, before the rename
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
        raise RunError(f"could not write {path} ({why(e)}); {_previous(path)}; "
                       f"{_fix(e)}") from None


def why(e: OSError) -> str:
    """An OSError's errno name and reason: ``ENOSPC: No space left on device``."""
    name = errno.errorcode.get(e.errno or 0)
    reason = e.strerror or str(e)
    return f"{name}: {reason}" if name else reason


def _previous(path: Path) -> str:
    return "its previous version is intact" if path.exists() else "nothing was written there"


def _fix(e: OSError) -> str:
    """What the user can do about a failed write."""
    if e.errno in (errno.ENOSPC, errno.EDQUOT):
        return "free some disk space and rerun the command (finished work is kept)"
    if e.errno in (errno.EROFS, errno.EACCES, errno.EPERM):
        return "choose a writable --out"
    if e.errno == errno.EFBIG:
        return ("raise the file-size limit (ulimit -f) or use a file system that takes larger "
                "files, and rerun the command (finished work is kept)")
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
    with contextlib.ExitStack() as opened:
        try:
            fp = opened.enter_context(open_input(path, what))
        except (FileNotFoundError, NotADirectoryError):
            raise RunError(f"{what} {path} does not exist") from None
        except OSError as e:
            raise RunError(f"cannot read {what} {path} ({why(e)})") from None
        data = _read_npz(fp, path, what)
    missing = [k for k in required if k not in data]
    if missing:
        raise RunError(f"{what} {path} lacks {', '.join(missing)}: not a file anticipate wrote")
    return data


def _read_npz(fp: io.BufferedReader, path: Path, what: str) -> dict[str, np.ndarray]:
    if not zipfile.is_zipfile(fp):
        raise RunError(f"{what} {path} is truncated or corrupted (not an .npz archive); "
                       "rerun or resume the command that wrote it")
    fp.seek(0)
    try:
        with np.load(fp, allow_pickle=False) as f:
            return {k: f[k] for k in f.files}
    except ValueError as e:
        if "allow_pickle" in str(e):
            raise RunError(f"{what} {path} holds pickled Python objects: not a file anticipate "
                           "wrote") from None
        raise RunError(f"{what} {path} is truncated or corrupted ({_first_sentence(e)}); "
                       "rerun or resume the command that wrote it") from None
    except (OSError, zipfile.BadZipFile, EOFError, KeyError, zlib.error) as e:
        raise RunError(f"{what} {path} is truncated or corrupted ({_first_sentence(e)}); "
                       "rerun or resume the command that wrote it") from None


def _first_sentence(e: BaseException) -> str:
    text = str(e).strip().split(". ")[0].rstrip(".")
    return text[:120] or type(e).__name__


def append_text(path: str | Path, text: str) -> None:
    """Append ``text`` to ``path``: no temporary file, no fsync.  For a log that a resumed run
    rebuilds from its checkpoint (generations.csv, timing.csv), so that a generation writes its
    own row instead of the whole file again; a kill in the middle leaves a row that the resume
    rewrites.  A failed append is a :class:`RunError` naming the file."""
    path = Path(path)
    try:
        faults.at("write", path)  # a test's full disk or kill
        with open(path, "a") as f:
            f.write(text)
    except OSError as e:
        raise RunError(f"could not write {path} ({why(e)}); the rows before are intact; "
                       f"{_fix(e)}") from None


def _cell(v: Any) -> str:
    if isinstance(v, (float, np.floating)):
        return repr(float(v))
    return str(v)


def write_csv(path: str | Path, header: list[str], rows: list[list[Any]],
              durable: bool = True) -> None:
    """A CSV with a header line, written atomically (``durable``: see
    :func:`atomic_write_bytes`); floats in repr form (round-trip exact)."""
    lines = [",".join(header)] + [",".join(_cell(v) for v in row) for row in rows]
    atomic_write_text(path, "\n".join(lines) + "\n", durable)


def append_csv_row(path: str | Path, row: list[Any]) -> None:
    """One row added to a CSV of :func:`write_csv` (:func:`append_text`), in the same cells."""
    append_text(path, ",".join(_cell(v) for v in row) + "\n")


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


def is_lock_file(path: Path) -> bool:
    """The lock file of :func:`hold_lock` (``DIR/.lock``): not a foreign file, not a
    temporary one."""
    return path.name == LOCK_FILE


# --------------------------------------------------------------------------------------------
# One driver per directory
# --------------------------------------------------------------------------------------------

#: the lock file a command holds in its output directory while it writes there
LOCK_FILE = ".lock"
#: ``ANTICIPATE_NO_LOCK=1``: no lock at all (for a file system where locks do not work)
NO_LOCK_ENV = "ANTICIPATE_NO_LOCK"
#: what flock says on a file system without locks (some NFS and FUSE mounts)
_NO_LOCKS = frozenset({errno.ENOLCK, errno.EOPNOTSUPP, errno.ENOTSUP, errno.ENOSYS})
#: the locks this process holds, by the real path of their directory: (lock, depth)
_HELD: dict[str, list] = {}


@dataclass(frozen=True)
class DirLock:
    """A held lock: its file and who holds it (:func:`holder_record`)."""

    path: Path
    holder: dict[str, Any]
    fd: int


def holder_record(command: str) -> dict[str, Any]:
    """Who holds a lock: host, pid, start time (ISO, local, to the second), the command and
    the whole command line."""
    return {"host": socket.gethostname(), "pid": os.getpid(),
            "since": datetime.datetime.now().isoformat(timespec="seconds"),
            "command": command, "argv": shlex.join(sys.argv)}


def read_holder(directory: str | Path) -> dict[str, Any] | None:
    """The holder ``DIR/.lock`` names (it may be gone: the file stays after a kill), or None
    when there is no such file or it names nobody."""
    try:
        return _parse_holder(Path(directory, LOCK_FILE).read_bytes())
    except OSError:
        return None


def _parse_holder(data: bytes) -> dict[str, Any] | None:
    try:
        d = json.loads(data.decode())
    except (UnicodeDecodeError, ValueError):
        return None
    return d if isinstance(d, dict) and "pid" in d else None


def describe_holder(h: dict[str, Any]) -> str:
    """``host H, pid P, since T``."""
    return f"host {h.get('host', '?')}, pid {h.get('pid', '?')}, since {h.get('since', '?')}"


@contextlib.contextmanager
def hold_lock(directory: str | Path, command: str, flag: str = "--out") -> Iterator[DirLock | None]:
    """Hold the lock of ``directory`` (which must exist) for the block: an exclusive,
    non-blocking ``flock`` on ``DIR/.lock``, the file naming the holder.

    - another process holds it: a :class:`RunError` at once, naming the holder (nothing is
      written in the directory);
    - a lock file that names a process which holds it no more (killed: the kernel releases a
      flock when its holder dies) is taken over, and one line on stderr says so;
    - a file system where flock does not work (ENOLCK, EOPNOTSUPP, ENOSYS): a
      :class:`RunError`, rather than two commands racing, unless ``ANTICIPATE_NO_LOCK=1``,
      which skips the lock (and yields None);
    - held already by this process (a command that calls a function that locks too): the
      same lock, released by the outermost block.

    At the end of the block the file is removed, then the lock released.  ``flag`` names the
    directory in messages (``--out DIR``).
    """
    d = Path(directory)
    if os.environ.get(NO_LOCK_ENV) == "1":
        yield None
        return
    key = os.path.realpath(d)
    if key in _HELD:
        _HELD[key][1] += 1
        try:
            yield _HELD[key][0]
        finally:
            _HELD[key][1] -= 1
        return
    lock = _acquire(d, command, flag)
    _HELD[key] = [lock, 1]
    try:
        yield lock
    finally:
        del _HELD[key]
        _release(lock)


_BUSY = frozenset({errno.EWOULDBLOCK, errno.EAGAIN, errno.EACCES})


def _acquire(d: Path, command: str, flag: str) -> DirLock:
    path = d / LOCK_FILE
    while True:
        fd, created = _open_lock_file(path, flag)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError as e:
            os.close(fd)
            if e.errno in _BUSY:
                h = _holder_of(path)
                who = (f"another anticipate {h.get('command', 'command')} ({describe_holder(h)})"
                       if h else "another anticipate command")
                raise RunError(f"{flag} {d} is in use by {who}; wait for it to finish or stop "
                               "it") from None
            if created:  # no lock works here: leave nothing behind
                path.unlink(missing_ok=True)
            if e.errno in _NO_LOCKS:
                raise RunError(f"{flag} {d} is on a file system where file locks do not work "
                               f"({e.strerror}), so nothing would stop a second command "
                               "writing there at the same time; use a directory on a local "
                               f"disk, or set {NO_LOCK_ENV}=1 to run without the lock (and "
                               "start one command there at a time)") from None
            raise RunError(f"cannot lock {flag} {d} ({e.strerror}); check the disk and the "
                           "path") from None
        if _same_file(path, fd):
            break
        os.close(fd)  # a holder that ended removed the file meanwhile: lock the new one
    try:
        old = _parse_holder(_read_fd(fd))
        holder = holder_record(command)
        os.ftruncate(fd, 0)
        os.pwrite(fd, (json.dumps(holder) + "\n").encode(), 0)
    except BaseException:
        os.close(fd)
        raise
    if old is not None:
        print(f"note: {flag} {d}: the lock of anticipate {old.get('command', 'command')} "
              f"({describe_holder(old)}) is stale (that process is gone); taking it over",
              file=sys.stderr, flush=True)
    return DirLock(path, holder, fd)


def _open_lock_file(path: Path, flag: str) -> tuple[int, bool]:
    """The lock file opened for reading and writing, and whether this call made it."""
    while True:
        try:
            return os.open(path, os.O_RDWR | os.O_CREAT | os.O_EXCL | os.O_CLOEXEC,
                           0o666 & ~_UMASK), True
        except FileExistsError:
            try:
                return os.open(path, os.O_RDWR | os.O_CLOEXEC), False
            except FileNotFoundError:  # removed by a holder that ended: make it again
                continue
            except OSError as e:
                err = e
        except OSError as e:
            err = e
        raise RunError(f"cannot write in {flag} {path.parent} ({err.strerror}); choose a "
                       "writable directory")


def _holder_of(path: Path) -> dict[str, Any] | None:
    """The holder a held lock file names; its holder may be writing it just now, so wait a
    moment for it."""
    deadline = time.monotonic() + 1.0
    while True:
        h = read_holder(path.parent)
        if h is not None or time.monotonic() > deadline:
            return h
        time.sleep(0.02)


def _read_fd(fd: int) -> bytes:
    chunks, offset = [], 0
    while chunk := os.pread(fd, 65536, offset):
        chunks.append(chunk)
        offset += len(chunk)
    return b"".join(chunks)


def _same_file(path: Path, fd: int) -> bool:
    try:
        a, b = os.stat(path), os.fstat(fd)
    except OSError:
        return False
    return (a.st_dev, a.st_ino) == (b.st_dev, b.st_ino)


def _release(lock: DirLock) -> None:
    """Remove the lock file (while still holding it, so that no one takes a file about to
    vanish), then release it."""
    try:
        if _same_file(lock.path, lock.fd):
            lock.path.unlink()
    except OSError:
        pass
    finally:
        os.close(lock.fd)
