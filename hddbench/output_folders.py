"""Output folders: written only where the user chose, complete or absent, never clobbering.

The rules every folder hddbench writes (run, sweep, design, compare) follows:

- **Plain names.**  A folder derived from a config (``results/<experiment name>``) uses a plain
  name: not empty, no path separator, no ``..``, no leading dot (:func:`name_problem`), so it
  cannot land outside ``results/``.
- **A marker.**  Every folder hddbench writes holds :data:`MARKER` (``.hddbench-run``, JSON with
  ``written_by``, ``kind``, ``api_version``).  ``--force`` replaces only a folder with that marker;
  anything else is refused and left byte-identical.  The current folder or one of its parents is
  never a target.
- **One writer.**  A run holds an exclusive lock ``.<name>.lock`` beside its target from before it
  computes until its folder is in place (:func:`reserve`); a second run to the same target stops
  at once with "another run is writing X".  The lock is an ``flock`` (on Windows a byte-range
  lock): the kernel releases it when its process dies, so a killed run never leaves a stale
  lock.
- **Built aside, renamed into place.**  Files are written to ``.<name>.tmp-<pid>-<token>`` and the
  folder is renamed onto the target at the end (:func:`staged_folder`).  A target that appeared
  meanwhile is never deleted.  Temporary folders of dead runs (owner process gone) are removed
  the next time their target is reserved, and reported.
"""

from __future__ import annotations

import contextlib
import errno
import importlib
import json
import logging
import os
import re
import secrets
import shutil
import sys
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from .errors import ConfigError, ResultsError

__all__ = [
    "MARKER",
    "RESULTS_ROOT",
    "name_problem",
    "check_name",
    "default_folder",
    "read_marker",
    "reserve",
    "staged_folder",
]

#: Marker file of every folder hddbench writes.
MARKER = ".hddbench-run"
#: Where folders go when the user names none.
RESULTS_ROOT = Path("results")
_MAX_NAME = 120
_STALE = re.compile(r"^\.(?P<name>.+)\.(?:tmp|old)-(?P<pid>\d+)-[0-9a-f]+$")
_LEGACY_TMP = re.compile(r"^\.(?P<name>.+)\.(?:tmp|old)-[A-Za-z0-9_]+$")
log = logging.getLogger("hddbench")

#: How a run locks its target: ``flock`` (POSIX) or ``msvcrt`` (Windows byte-range locks); both
#: are released by the kernel when the process dies, so a killed run never leaves a stale lock.
_LOCKING = "msvcrt" if sys.platform == "win32" else "flock"
#: Windows: the locked byte lies past the owner's pid, which other runs read to name it.
_MSVCRT_LOCK_OFFSET = 1 << 20

_HELD: dict[str, tuple[int, int]] = {}  # lock path -> (fd, depth): reentrant within a process


# --------------------------------------------------------------------------- names
def name_problem(value: Any) -> str | None:
    """Why ``value`` cannot name a folder or file, or None when it is a plain name."""
    if not isinstance(value, str):
        return "must be a text name"
    if not value.strip():
        return "must not be empty"
    if len(value) > _MAX_NAME:
        return f"must be at most {_MAX_NAME} characters"
    if "/" in value or "\\" in value or (os.altsep and os.altsep in value):
        return "must be a plain name without path separators ('/' or '\\')"
    if ".." in value:
        return "must not contain '..'"
    if value.startswith("."):
        return "must not start with '.'"
    if any(ord(ch) < 32 or ord(ch) == 127 for ch in value):
        return "must not contain control characters"
    if value != value.strip():
        return "must not start or end with spaces"
    return None


def check_name(value: Any, source: str | None = None, key: str | None = None) -> str:
    """``value`` if it is a plain name (:func:`name_problem`), else a :class:`ConfigError`."""
    problem = name_problem(value)
    if problem is not None:
        allowed = "letters, digits, '-', '_', '.', '+', spaces"
        raise ConfigError(f"{problem} (got {value!r}; a plain name: {allowed})", source, key)
    return str(value)


def default_folder(name: str, prefix: str = "", suffix: str = "", source: str | None = None,
                   key: str | None = None) -> Path:
    """``results/<prefix><name><suffix>`` for a plain ``name``."""
    check_name(name, source, key)
    return RESULTS_ROOT / f"{prefix}{name}{suffix}"


# --------------------------------------------------------------------------- markers
def read_marker(folder: Path) -> dict[str, Any] | None:
    """The marker of a folder hddbench wrote, or None (no marker, unreadable, or not a folder)."""
    path = Path(folder) / MARKER
    try:
        if path.is_symlink() or not path.is_file():
            return None
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    if not isinstance(data, dict) or data.get("written_by") != "hddbench":
        return None
    return data


def _write_marker(folder: Path, kind: str, api_version: int) -> None:
    from .version import version

    data = {"written_by": "hddbench", "version": version(), "kind": kind,
            "api_version": api_version}
    (folder / MARKER).write_text(json.dumps(data) + "\n", encoding="utf-8")


# --------------------------------------------------------------------------- target checks
def _check_target(target: Path) -> None:
    """Refuse the current folder, its parents and the filesystem root as a target."""
    resolved = target.resolve()
    cwd = Path.cwd().resolve()
    if resolved == cwd or resolved in cwd.parents:
        raise ResultsError(
            f"{target} is the current folder or one of its parents: a run needs a folder of its "
            "own (e.g. --out results/NAME)"
        )
    if resolved.parent == resolved:
        raise ResultsError(f"{target} is the filesystem root: choose a folder of its own")


def _check_replaceable(target: Path, require_marker: bool = True) -> None:
    """Refuse to replace ``target`` unless it is a real folder hddbench wrote."""
    if target.is_symlink():
        raise ResultsError(
            f"{target} is a symbolic link: --force replaces only folders hddbench wrote; "
            "remove it yourself or choose another --out"
        )
    if not target.is_dir():
        raise ResultsError(
            f"{target} exists and is not a folder: --force replaces only folders hddbench wrote; "
            "remove it yourself or choose another --out"
        )
    if require_marker and read_marker(target) is None:
        raise ResultsError(
            f"{target} was not written by hddbench (no {MARKER} marker in it): --force replaces "
            "only hddbench's own folders; it was left untouched: remove it yourself or choose "
            "another --out"
        )


def _pid_alive(pid: int) -> bool:
    if pid == os.getpid():
        return True
    if os.name != "posix":  # os.kill would terminate the process there: ask psutil
        import psutil

        return bool(psutil.pid_exists(pid))
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except (PermissionError, OverflowError):
        return True
    return True


def _clean_stale(target: Path) -> None:
    """Remove temporary folders of dead runs writing ``target``; report those not removable."""
    parent = target.parent
    try:
        entries = list(parent.iterdir())
    except OSError:
        return
    for entry in entries:
        m = _STALE.match(entry.name)
        if m and m.group("name") == target.name and entry.is_dir() and not entry.is_symlink():
            pid = int(m.group("pid"))
            if _pid_alive(pid):
                continue
            shutil.rmtree(entry, ignore_errors=True)
            if entry.exists():
                log.warning("%s: temporary folder of an interrupted run (process %d) could not "
                            "be removed; delete it to free its space", entry, pid)
            else:
                log.warning("removed %s: temporary folder of an interrupted run (process %d)",
                            entry, pid)
            continue
        m = _LEGACY_TMP.match(entry.name)
        if m and m.group("name") == target.name and entry.is_dir():
            log.warning("%s: temporary folder left by an interrupted run of an older hddbench; "
                        "delete it to free its space", entry)


# --------------------------------------------------------------------------- locking
def _lock_path(target: Path) -> Path:
    return target.parent / f".{target.name}.lock"


def _os_error(exc: OSError, target: Path, doing: str) -> ResultsError:
    what = exc.strerror or str(exc)
    hint = {errno.ENOSPC: " (disk full)", errno.EROFS: "", errno.EACCES: ""}.get(exc.errno or 0, "")
    return ResultsError(f"cannot {doing} {target}: {what}{hint}; nothing was written there")


def _try_lock(fd: int) -> bool:
    """Lock the file of ``fd`` exclusively without waiting; False if another process holds it."""
    if _LOCKING == "msvcrt":
        msvcrt: Any = importlib.import_module("msvcrt")
        os.lseek(fd, _MSVCRT_LOCK_OFFSET, os.SEEK_SET)
        try:
            msvcrt.locking(fd, msvcrt.LK_NBLCK, 1)
        except OSError:
            return False
        finally:
            os.lseek(fd, 0, os.SEEK_SET)
        return True
    fcntl: Any = importlib.import_module("fcntl")
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        return False
    return True


def _acquire(lock: Path, target: Path) -> int:
    while True:
        fd = os.open(lock, os.O_RDWR | os.O_CREAT, 0o644)
        try:
            locked = _try_lock(fd)
            if not locked:
                os.lseek(fd, 0, os.SEEK_SET)
                owner = os.read(fd, 32).decode(errors="replace").strip()
        except BaseException:
            os.close(fd)
            raise
        if not locked:
            os.close(fd)
            who = f" (process {owner})" if owner.isdigit() else ""
            raise ResultsError(
                f"another run is writing {target}{who}: wait for it to finish or choose "
                "another --out"
            )
        try:  # the file we locked must still be the one at `lock` (a releaser unlinks it)
            same = os.path.samestat(os.fstat(fd), os.stat(lock))
        except FileNotFoundError:
            same = False
        if not same:
            os.close(fd)
            continue
        os.ftruncate(fd, 0)
        os.write(fd, f"{os.getpid()}\n".encode())
        return fd


@contextlib.contextmanager
def reserve(target: Path, force: bool = False, require_marker: bool = True) -> Iterator[Path]:
    """Hold ``target`` for this process: checks, exclusive lock, stale temporaries removed.

    Enter it before computing, so a second run to the same target stops at once.  Reentrant
    within one process (:func:`staged_folder` reserves too).

    Raises
    ------
    ResultsError
        ``target`` is the current folder or a parent of it; exists without ``force``; exists
        and is not a folder hddbench wrote (with ``force``); another run holds it; or it
        cannot be written (read-only or full disk, no permission).
    """
    target = Path(target)
    _check_target(target)
    lock = _lock_path(target)
    key = str(lock.resolve())
    if key in _HELD:
        fd, depth = _HELD[key]
        _HELD[key] = (fd, depth + 1)
        try:
            yield target
        finally:
            fd, depth = _HELD[key]
            _HELD[key] = (fd, depth - 1)
        return
    if os.path.lexists(target):  # fail before creating anything
        if not force:
            raise ResultsError(
                f"{target} already exists; choose another --out or pass --force to replace it"
            )
        _check_replaceable(target, require_marker)
    try:
        target.parent.mkdir(parents=True, exist_ok=True)
        fd = _acquire(lock, target)
    except OSError as exc:
        raise _os_error(exc, target, "write") from None
    _HELD[key] = (fd, 1)
    try:
        if os.path.lexists(target):  # re-check under the lock
            if not force:
                raise ResultsError(
                    f"{target} already exists; choose another --out or pass --force to replace it"
                )
            _check_replaceable(target, require_marker)
        _clean_stale(target)
        yield target
    finally:
        del _HELD[key]
        with contextlib.suppress(OSError):
            os.unlink(lock)
        os.close(fd)


@contextlib.contextmanager
def staged_folder(target: Path, force: bool = False, *, kind: str, api_version: int,
                  require_marker: bool = True) -> Iterator[Path]:
    """Yield a temporary folder that becomes ``target`` when the block ends without error.

    On an error (or Ctrl-C) the temporary folder is removed and ``target`` is untouched.  The
    marker is written last, so only a complete folder carries it.

    Raises
    ------
    ResultsError
        See :func:`reserve`; also when ``target`` appeared meanwhile without ``force`` (this
        run's folder is then kept beside it, under a visible name, and nothing is replaced).
    """
    target = Path(target)
    with reserve(target, force, require_marker):
        token = secrets.token_hex(4)
        tmp = target.parent / f".{target.name}.tmp-{os.getpid()}-{token}"
        try:
            tmp.mkdir()
        except OSError as exc:
            raise _os_error(exc, target, "write") from None
        try:
            yield tmp
            _write_marker(tmp, kind, api_version)
        except BaseException as exc:
            shutil.rmtree(tmp, ignore_errors=True)
            if isinstance(exc, OSError):
                raise _os_error(exc, target, "write") from None
            raise
        _move_into_place(tmp, target, force, require_marker, token)


def _move_into_place(tmp: Path, target: Path, force: bool, require_marker: bool,
                     token: str) -> None:
    if not os.path.lexists(target):
        try:
            tmp.rename(target)
            return
        except OSError as exc:
            if exc.errno not in (errno.EEXIST, errno.ENOTEMPTY):
                shutil.rmtree(tmp, ignore_errors=True)
                raise _os_error(exc, target, "write") from None
    if not force:
        kept = target.with_name(f"{target.name}.new-{os.getpid()}-{token}")
        tmp.rename(kept)
        raise ResultsError(
            f"{target} appeared while this run was writing it; nothing was replaced: this run's "
            f"complete folder is {kept}"
        )
    try:
        _check_replaceable(target, require_marker)
    except ResultsError:
        kept = target.with_name(f"{target.name}.new-{os.getpid()}-{token}")
        tmp.rename(kept)
        raise
    old = target.with_name(f".{target.name}.old-{os.getpid()}-{token}")
    target.rename(old)
    tmp.rename(target)
    shutil.rmtree(old, ignore_errors=True)
