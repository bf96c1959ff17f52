"""Reading a file the user named: a regular file, of a bounded size, checked before reading.

Every input file hddbench reads (experiment and controller YAML, feedforward tables, IEEJ RRO
files, ``.mat`` controllers) goes through :func:`read_user_bytes`: the path is opened without
blocking (a FIFO would wait for a writer), its type and size are read from the open file
(``fstat``) and only a regular file within the bound is read.  A FIFO, a socket, a device such
as ``/dev/zero`` or ``/dev/urandom``, or a folder is refused without reading a byte.
:func:`check_values` is the one finiteness and range check of the numbers read from them.
"""

from __future__ import annotations

import os
import stat
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .errors import ConfigError

__all__ = ["read_user_bytes", "read_user_bytes_head", "read_user_text", "cut", "check_values",
           "real_array", "file_kind", "regular_file_problem"]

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


def regular_file_problem(path: Path) -> str | None:
    """Why ``path`` (links followed) is not a regular file to read, or None when it is one.

    Reads only the file's status (``stat`` never blocks on a FIFO).
    """
    try:
        st = os.stat(path)
    except FileNotFoundError:
        return "file not found"
    except OSError as exc:
        return f"cannot read ({exc.strerror or exc})"
    if not stat.S_ISREG(st.st_mode):
        return f"is {file_kind(st.st_mode)}, not a regular file"
    return None


def _size_words(n: int) -> str:
    return f"{n / 2**20:.0f} MiB" if n >= 2**20 else f"{n // 1024} KiB" if n >= 1024 else f"{n} B"


def _open_regular(path: Path, source: str | None, key: str | None,
                  what: str) -> tuple[int, os.stat_result]:
    """An open descriptor of the regular file ``path`` and its status (see the module)."""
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
    st = os.fstat(fd)
    if not stat.S_ISREG(st.st_mode):
        os.close(fd)
        raise ConfigError(f"{about}is {file_kind(st.st_mode)}, not a regular file: refused "
                          "without reading it", where, key)
    if _NONBLOCK:
        os.set_blocking(fd, True)
    return fd, st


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
    fd, st = _open_regular(path, source, key, what)
    try:
        if st.st_size > max_bytes:
            raise ConfigError(f"{about}file is larger than {_size_words(max_bytes)} "
                              f"({_size_words(st.st_size)}): not a {what}", where, key)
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


def read_user_bytes_head(path: Path, count: int, source: str | None = None,
                         key: str | None = None, what: str = "file") -> bytes:
    """The first ``count`` bytes of the regular file ``path`` (a format's magic number);
    refused like :func:`read_user_bytes`, whatever its size."""
    fd, _ = _open_regular(Path(path), source, key, what)
    try:
        return os.read(fd, count)
    except OSError as exc:
        raise ConfigError(f"cannot read file ({exc.strerror or exc})", source or str(path),
                          key) from None
    finally:
        os.close(fd)


def read_user_text(path: Path, max_bytes: int, source: str | None = None,
                   key: str | None = None, what: str = "file") -> str:
    """:func:`read_user_bytes` decoded as UTF-8 (a refusal names the line of a bad byte)."""
    raw = read_user_bytes(path, max_bytes, source, key, what)
    try:
        return raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = raw[: exc.start].count(b"\n") + 1
        about = "" if source is None else f"{what} {Path(path).name}: "
        raise ConfigError(f"{about}not UTF-8 text (byte 0x{raw[exc.start]:02x} on line {line})",
                          source or str(path), key) from None


def _position(index: tuple[int, ...], axes: tuple[str, ...]) -> str:
    return ", ".join(f"{name} {i}" for name, i in zip(axes, index, strict=False))


def check_values(values: ArrayLike, limit: float, *, what: str, source: str | None,
                 key: str | None, unit: str = "", axes: tuple[str, ...] = ("sample",)) -> None:
    """Refuse a NaN, an infinity or a magnitude above ``limit`` in user data, naming where.

    The one finiteness and range check of every numeric input read from a file (replayed
    disturbances, feedforward tables, RRO files, ``.mat`` coefficients).  ``axes`` names the
    array's axes for the message (``("seed row", "sample")``); ``unit`` follows the limit.

    Raises
    ------
    ConfigError
        ``{what} has a non-finite value (nan) at sample 7`` or ``{what} has a value of
        magnitude 1e+300 at sample 3; allowed at most 1e+06 {unit}``.
    """
    arr = np.asarray(values, dtype=np.float64)
    if arr.size == 0:
        return
    with np.errstate(invalid="ignore", over="ignore"):
        bad = ~np.isfinite(arr)
        if bad.any():
            idx = tuple(int(i) for i in np.argwhere(bad)[0])
            raise ConfigError(f"{what} has a non-finite value ({arr[idx]}) at "
                              f"{_position(idx, axes)}", source, key)
        mag = np.abs(arr)
        worst = int(np.argmax(mag))
        peak = float(mag.flat[worst])
    if peak > limit:
        idx = tuple(int(i) for i in np.unravel_index(worst, arr.shape))
        raise ConfigError(f"{what} has a value of magnitude {peak:.3g} at "
                          f"{_position(idx, axes)}; allowed at most {limit:.0e}"
                          f"{' ' + unit if unit else ''}", source, key)


#: Longest piece of user text or number quoted in a message [characters].
MAX_QUOTED = 60


def cut(value: object, limit: int = MAX_QUOTED, quote: bool = False) -> str:
    """``value`` as text for a message, cut to ``limit`` characters (``...`` and the length).

    Numbers are quoted in ``.6g`` form (no 300-digit integers); long text keeps its start;
    with ``quote`` text is quoted as Python does (``'abc'``).
    """
    if isinstance(value, bool):
        return str(value)
    if isinstance(value, int) and abs(value) >= 10**15:
        if abs(value) < 10**308:
            return f"{float(value):.6g}"
        return f"an integer of about {int(abs(value).bit_length() * 0.30103) + 1} digits"
    if isinstance(value, float):
        return f"{value:.6g}"
    text = value if isinstance(value, str) and not quote else repr(value)
    text = text.replace("\n", " ").replace("\r", " ")
    if len(text) <= limit:
        return text
    return f"{text[: limit - 3]}... ({len(text)} characters)"


def real_array(value: object, what: str, source: str | None = None,
               key: str | None = None) -> NDArray[np.float64]:
    """``value`` (numbers, nested lists, a numpy array) as a float64 array, or a refusal.

    A complex value with a non-zero imaginary part is refused naming ``what`` (a controller's
    coefficients are real; numpy would drop the imaginary part with only a warning), as are
    text, None, booleans, objects and ragged nesting.

    Raises
    ------
    ConfigError
        ``{what} is complex ...``, ``{what} is not numeric ...`` or ``... not a rectangular
        matrix``, naming ``source`` and ``key``.
    """
    if isinstance(value, (str, bytes, bool)) or value is None:
        raise ConfigError(f"{what} is not numeric (got {cut(value, quote=True)})", source, key)
    try:
        arr = np.asarray(value)
    except (ValueError, TypeError):
        raise ConfigError(f"{what} is not a rectangular matrix (its rows have different "
                          "lengths)", source, key) from None
    if arr.dtype.kind == "O":  # ragged, or objects: try element by element for the reason
        flat = _flatten(value)
        if any(isinstance(v, complex) and v.imag != 0 for v in flat):
            raise ConfigError(f"{what} is complex; a controller's coefficients are real",
                              source, key)
        if any(isinstance(v, (list, tuple)) for v in flat) or not flat:
            raise ConfigError(f"{what} is not a rectangular matrix (its rows have different "
                              "lengths)", source, key)
        raise ConfigError(f"{what} is not numeric (a matrix of numbers is needed)", source, key)
    if arr.dtype.kind == "c":
        if np.any(arr.imag != 0):
            raise ConfigError(f"{what} is complex; a controller's coefficients are real (give "
                              "the real part if the imaginary one is round-off)", source, key)
        arr = arr.real
    if arr.dtype.kind not in "fiu":
        raise ConfigError(f"{what} is not numeric (got {cut(arr.dtype.name)} values)", source,
                          key)
    return np.asarray(arr, dtype=np.float64)


def _flatten(value: object) -> list[object]:
    out: list[object] = []
    stack = [value]
    while stack and len(out) < 100_000:
        v = stack.pop()
        if isinstance(v, (list, tuple)):
            if any(isinstance(x, (list, tuple)) for x in v) and not all(
                    isinstance(x, (list, tuple)) for x in v):
                out.append(list(v))  # a mix of rows and numbers: ragged
            stack.extend(v)
        elif isinstance(v, np.ndarray):
            stack.extend(v.tolist() if v.dtype.kind != "O" else list(v.ravel()))
        else:
            out.append(v)
    return out
