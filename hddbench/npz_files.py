"""Reading ``.npz`` files safely: headers first, then the data.

Replayed disturbances (:func:`read_arrays`) and a run's stored arrays (:func:`check_stored_npz`,
before ``report`` or ``compare`` read ``pes.npz`` and ``analysis.npz``) go through here.

Each array's shape and dtype are read from its ``.npy`` header inside the zip (numpy's format
header, :mod:`numpy.lib.format`) and checked against what the simulation needs *before* any data
is loaded, so a wrong, hostile or huge file (a zip bomb declares a huge shape or a size that does
not match it) is refused at the cost of reading a few hundred bytes.  Only plain real numbers
are accepted: no pickled objects, no booleans, no complex values, no text; every value must be
finite and of a physically plausible size.
"""

from __future__ import annotations

import zipfile
import zlib
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.lib import format as npy_format
from numpy.typing import NDArray

from .errors import ConfigError, SimulationError
from .user_files import check_values, read_user_bytes_head, regular_file_problem

__all__ = ["ArrayHeader", "read_headers", "read_arrays", "read_table_arrays", "check_stored_npz",
           "MAX_ABS_VALUE", "MAX_REPLAY_BYTES"]

#: Largest magnitude of a replayed value (tracks or A): beyond it the data is not a recording.
MAX_ABS_VALUE = 1.0e6
#: Largest replayed data read into memory [bytes of float64], checked from the headers.
MAX_REPLAY_BYTES = 2**30
_KEY = "disturbances.replay"
_KINDS = {"b": "boolean", "c": "complex (a recorded sequence is real)", "U": "text",
          "S": "bytes", "V": "structured records", "M": "dates", "m": "time spans",
          "O": "Python objects (pickled)"}


@dataclass(frozen=True)
class ArrayHeader:
    """Shape and dtype of one array as its ``.npy`` header declares them."""

    name: str
    shape: tuple[int, ...]
    dtype: np.dtype
    fortran_order: bool
    stored_bytes: int  # uncompressed size of the member, as the zip declares it


@dataclass(frozen=True)
class _Use:
    """What an ``.npz`` is read for, in the words of its messages."""

    noun: str  # "replay file", "feedforward table"
    expect: str  # what such a file holds
    values: str  # what its arrays hold
    key: str


_REPLAY = _Use("replay file", "a replay is an .npz with arrays torque, sensor, flutter, rro "
               "(numpy.savez)", "a replayed sequence holds real numbers", _KEY)
_TABLE = _Use("feedforward table", "a feedforward table is an .npz of named 1-D arrays "
              "(numpy.savez)", "a feedforward table holds real numbers", "feedforward.file")


def _open_zip(path: Path, use: _Use = _REPLAY) -> zipfile.ZipFile:
    where = str(path)
    try:
        head = read_user_bytes_head(path, 6)
    except ConfigError as exc:
        raise ConfigError(f"{use.noun}: {exc.detail}", where, use.key) from None
    if head == b"\x93NUMPY":
        raise ConfigError(f"this is a single-array .npy file; {use.expect}", where, use.key)
    try:
        return zipfile.ZipFile(path)
    except (zipfile.BadZipFile, OSError, ValueError, EOFError):
        raise ConfigError(f"not a readable .npz file (truncated, corrupt, or another format); "
                          f"{use.expect}", where, use.key) from None


class _BadHeader(ValueError):
    """A member's ``.npy`` header cannot be read (the reason is the message)."""


def _header(zf: zipfile.ZipFile, name: str) -> ArrayHeader:
    info = zf.getinfo(f"{name}.npy")
    try:
        with zf.open(info) as fp:
            version = npy_format.read_magic(fp)
            if version == (1, 0):
                shape, fortran, dtype = npy_format.read_array_header_1_0(fp)
            elif version == (2, 0):
                shape, fortran, dtype = npy_format.read_array_header_2_0(fp)
            else:
                raise ValueError(f"unsupported .npy format version {version}")
    except Exception as exc:  # noqa: BLE001 - a header is user data: any failure means malformed
        raise _BadHeader(str(exc).split("\n")[0][:120] or type(exc).__name__) from None
    return ArrayHeader(name, tuple(int(n) for n in shape), np.dtype(dtype), bool(fortran),
                       int(info.file_size))


def read_headers(path: Path, names: tuple[str, ...], use: _Use = _REPLAY
                 ) -> dict[str, ArrayHeader]:
    """The declared shape and dtype of each of ``names`` in the ``.npz`` at ``path``.

    Raises
    ------
    ConfigError
        Not an ``.npz`` (a ``.npy``, truncated, another format), or a header is malformed.
    SimulationError
        An array is missing.
    """
    path = Path(path)
    where = str(path)
    with _open_zip(path, use) as zf:
        members = set(zf.namelist())
        out = {}
        for name in names:
            if f"{name}.npy" not in members:
                raise SimulationError(f"{where}: {use.noun} has no array '{name}' (needs "
                                      f"{', '.join(names)})")
            try:
                out[name] = _header(zf, name)
            except _BadHeader as exc:
                raise ConfigError(f"array '{name}' has no valid .npy header ({exc})", where,
                                  use.key) from None
    return out


def read_table_arrays(path: Path, source: str, key: str) -> dict[str, NDArray[np.float64]]:
    """Every array of a user's ``.npz`` table as float64, flattened, after header checks.

    Each array must be real (float or integer), at most 2-D, not empty, stored with the size
    its header declares, and all of them together at most :data:`MAX_REPLAY_BYTES` as float64;
    values are not judged here (the caller knows their meaning).

    Raises
    ------
    ConfigError
        Naming ``source``, ``key`` and the array.
    """
    path = Path(path)
    where = f"{path.name}"
    try:
        with _open_zip(path, _TABLE) as zf:
            names = [n[:-4] for n in zf.namelist() if n.endswith(".npy")]
    except ConfigError as exc:
        raise ConfigError(f"{where}: {exc.detail}", source, key) from None
    if not names:
        raise ConfigError(f"{where}: holds no arrays; {_TABLE.expect}", source, key)
    try:
        headers = read_headers(path, tuple(names), _TABLE)
        for h in headers.values():
            if h.shape:
                _check_header(h, h.shape[-1], where, _TABLE)
            else:  # a single number: only its kind matters
                _check_header(ArrayHeader(h.name, (1,), h.dtype, False, h.dtype.itemsize), 1,
                              where, _TABLE)
    except (ConfigError, SimulationError) as exc:
        detail = exc.detail if isinstance(exc, ConfigError) else str(exc)
        raise ConfigError(f"{where}: {detail}", source, key) from None
    total = sum(8 * int(np.prod(h.shape)) for h in headers.values())
    if total > MAX_REPLAY_BYTES:
        raise ConfigError(f"{where}: the arrays would take {total / 2**30:.1f} GiB in memory",
                          source, key)
    try:
        with np.load(path, allow_pickle=False) as data:
            return {n: np.asarray(data[n], dtype=np.float64).ravel() for n in names}
    except Exception:  # noqa: BLE001 - damaged user data fails in many ways
        raise ConfigError(f"{where}: cannot read the arrays (truncated or corrupt file)", source,
                          key) from None


def check_stored_npz(path: Path, ndims: Mapping[str, int] | None = None) -> None:
    """Refuse a run's stored ``.npz`` that is corrupt, truncated, holds Python objects, or
    lacks an array of ``ndims`` (name -> number of dimensions its reader indexes).

    The path must be a regular file (a FIFO or device is refused from its status); every
    member's checksum (CRC) and ``.npy`` header are read; nothing is loaded.

    Raises
    ------
    ResultsError
        Naming the file and what is wrong with it.
    """
    from .errors import ResultsError

    path = Path(path)
    redo = "re-run `hddbench simulate` to write it again"
    problem = regular_file_problem(path)
    if problem is not None and problem != "file not found":
        raise ResultsError(f"{path}: {problem}; refused without reading it; {redo}")
    try:
        with zipfile.ZipFile(path) as zf:
            members = {i.filename[:-4] for i in zf.infolist() if i.filename.endswith(".npy")}
            for name, ndim in (ndims or {}).items():
                if name not in members:
                    raise ResultsError(f"{path}: array '{name}' is missing; {redo}")
                h = _header(zf, name)
                if len(h.shape) != ndim:
                    raise ResultsError(f"{path}: array '{name}' has shape {h.shape} "
                                       f"({len(h.shape)}-D); hddbench writes it {ndim}-D; {redo}")
            damaged = zf.testzip()
            if damaged is not None:
                raise ResultsError(f"{path}: {damaged} is damaged (checksum mismatch); {redo}")
            for info in zf.infolist():
                if not info.filename.endswith(".npy"):
                    continue
                name = info.filename[:-4]
                h = _header(zf, name)
                if h.dtype.hasobject:
                    raise ResultsError(f"{path}: array '{name}' holds Python objects, which "
                                       f"hddbench never writes; {redo}")
    except FileNotFoundError:
        raise ResultsError(f"{path}: file not found; {redo}") from None
    except _BadHeader as exc:
        raise ResultsError(f"{path}: an array header is unreadable ({exc}); {redo}") from None
    except (zipfile.BadZipFile, OSError, EOFError, zlib.error, ValueError):
        raise ResultsError(f"{path}: not a readable .npz (truncated or corrupt); {redo}") from None


def _check_header(h: ArrayHeader, need: int, where: str, use: _Use = _REPLAY) -> None:
    kind = h.dtype.kind
    if h.dtype.hasobject or kind not in "fiu":
        what = _KINDS.get(kind, f"dtype {h.dtype}")
        raise ConfigError(f"array '{h.name}' holds {what}; {use.values} (float or integer "
                          "arrays)", where, use.key)
    if len(h.shape) not in (1, 2):
        shape = ("is 1-D (one seed) or 2-D (seeds x samples)" if use is _REPLAY else
                 "is 1-D (one value per sample)")
        raise ConfigError(f"array '{h.name}' is {len(h.shape)}-D (shape {h.shape}); a "
                          f"{use.noun} array {shape}", where, use.key)
    if 0 in h.shape:
        raise ConfigError(f"array '{h.name}' is empty (shape {h.shape})", where, use.key)
    if h.shape[-1] != need:
        raise SimulationError(
            f"{where}: array '{h.name}' has {h.shape[-1]} samples per seed but the simulation "
            f"needs {need}; match --revolutions to the recording"
        )
    data_bytes = int(np.prod(h.shape)) * h.dtype.itemsize
    if h.stored_bytes < data_bytes:
        raise ConfigError(f"array '{h.name}' is truncated: its header declares {data_bytes} bytes "
                          f"of data, the file holds {h.stored_bytes}", where, use.key)
    if h.stored_bytes > data_bytes + 65536:
        raise ConfigError(f"array '{h.name}' declares {h.stored_bytes} bytes for {data_bytes} "
                          "bytes of data: not a plain numpy array", where, use.key)


def read_arrays(path: Path, needs: Mapping[str, int]) -> dict[str, NDArray[np.float64]]:
    """Each array of ``needs`` (name -> samples per seed) as float64 ``(seeds, samples)``.

    Headers are checked first (:func:`read_headers`): a real dtype, 1-D or 2-D, not empty,
    ``needs[name]`` samples per seed, the same number of seeds in every array, and a stored
    size that matches the header; only then is the data read and checked to be finite and
    within :data:`MAX_ABS_VALUE`.

    Raises
    ------
    ConfigError
        A bad file or array (naming the file, the key ``disturbances.replay`` and the array).
    SimulationError
        A missing array, or a length that differs from the simulation's.
    """
    path = Path(path)
    where = str(path)
    headers = read_headers(path, tuple(needs))
    for name, h in headers.items():
        _check_header(h, needs[name], where)
    rows = {name: (h.shape[0] if len(h.shape) == 2 else 1) for name, h in headers.items()}
    if len(set(rows.values())) != 1:
        raise SimulationError(f"{where}: arrays have different numbers of seeds (rows): "
                              + ", ".join(f"{n} {r}" for n, r in rows.items()))
    total = sum(8 * int(np.prod(h.shape)) for h in headers.values())
    if total > MAX_REPLAY_BYTES:
        raise ConfigError(f"the arrays would take {total / 2**30:.1f} GiB in memory (float64); "
                          f"at most {MAX_REPLAY_BYTES / 2**30:.0f} GiB of replayed data is read",
                          where, _KEY)
    out: dict[str, NDArray[np.float64]] = {}
    try:
        with np.load(path, allow_pickle=False) as data:
            for name in needs:
                out[name] = np.atleast_2d(np.asarray(data[name], dtype=np.float64))
    except Exception:  # noqa: BLE001 - damaged user data fails in many ways (zlib, CRC, EOF)
        raise ConfigError("cannot read the arrays (truncated or corrupt file)", where,
                          _KEY) from None
    for name, arr in out.items():
        check_values(arr, MAX_ABS_VALUE, what=f"array '{name}'", source=where, key=_KEY,
                     unit="(tracks or A)", axes=("seed row", "sample"))
    return out
