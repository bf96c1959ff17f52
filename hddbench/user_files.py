"""Reading a file the user named: a regular file, of a bounded size, checked before reading.

Every input file hddbench reads (experiment and controller YAML, feedforward tables, IEEJ RRO
files, ``.mat`` controllers) goes through :func:`read_user_bytes`: the path is opened without
blocking (a FIFO would wait for a writer), its type and size are read from the open file
(``fstat``) and only a regular file within the bound is read.  A FIFO, a socket, a device such
as ``/dev/zero`` or ``/dev/urandom``, or a folder is refused without reading a byte.
"""

from __future__ import annotations

import os
import stat
from pathlib import Path

from .errors import ConfigError

__all__ = ["read_user_bytes", "file_kind"]

_NONBLOCK = getattr(os, "O_NONBLOCK", 0)
_CLOEXEC = getattr(os, "O_CLOEXEC", 0)


def file_kind(mode: int) -> str:
    """What a file of ``st_mode`` ``mode`` is, in words (``a FIFO``, ``a device`` ...)."""
    if stat.S_ISDIR(mode):
        return "a folder"
    if stat.S_ISFIFO(mode):
        return "a FIFO (named pipe)"
    if stat.S_ISCHR(mode) or stat.S_ISBLK(mode):
        return "a device"
    if stat.S_ISSOCK(mode):
        return "a socket"
    return "not a regular file"


def _size_words(n: int) -> str:
    return f"{n / 2**20:.0f} MiB" if n >= 2**20 else f"{n // 1024} KiB" if n >= 1024 else f"{n} B"


def read_user_bytes(path: Path, max_bytes: int, source: str | None = None,
                    key: str | None = None, what: str = "file") -> bytes:
    """The bytes of the regular file ``path``, at most ``max_bytes`` of them.

    ``source`` and ``key`` name where the path was given (a config and its key) for the error;
    without ``source`` the file itself is named.

    Raises
    ------
    ConfigError
        Not found, not readable, not a regular file (refused without reading), or larger than
        ``max_bytes`` (refused from its size, before reading).
    """
    path = Path(path)
    where = source or str(path)
    about = "" if source is None else f"{what} {path}: "
    try:
        fd = os.open(path, os.O_RDONLY | _NONBLOCK | _CLOEXEC)
    except FileNotFoundError:
        raise ConfigError(f"{about}file not found", where, key) from None
    except IsADirectoryError:
        raise ConfigError(f"{about}is a folder, not a file", where, key) from None
    except OSError as exc:
        raise ConfigError(f"{about}cannot read file ({exc.strerror or exc})", where,
                          key) from None
    try:
        st = os.fstat(fd)
        if not stat.S_ISREG(st.st_mode):
            raise ConfigError(f"{about}is {file_kind(st.st_mode)}, not a regular file: "
                              "refused without reading it", where, key)
        if st.st_size > max_bytes:
            raise ConfigError(f"{about}file is larger than {_size_words(max_bytes)} "
                              f"({_size_words(st.st_size)}): not a {what}", where, key)
        if _NONBLOCK:
            os.set_blocking(fd, True)
        chunks, total = [], 0
        while True:
            chunk = os.read(fd, min(1 << 20, max_bytes + 1 - total))
            if not chunk:
                break
            chunks.append(chunk)
            total += len(chunk)
            if total > max_bytes:  # grew while being read
                raise ConfigError(f"{about}file is larger than {_size_words(max_bytes)}: not a "
                                  f"{what}", where, key)
        return b"".join(chunks)
    except OSError as exc:
        raise ConfigError(f"{about}cannot read file ({exc.strerror or exc})", where,
                          key) from None
    finally:
        os.close(fd)
