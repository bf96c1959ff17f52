"""Reading MATLAB ``.mat`` files safely: the header and every element's size first, then the data.

A ``.mat`` controller (MAT v5/v7, what ``save -v7`` writes) is read into memory through
:func:`hddbench.user_files.read_user_bytes` (a regular file of at most :data:`MAX_MAT_BYTES`)
and walked before scipy parses it:

- the 128-byte header: descriptive text, version ``0x0100`` and the endian indicator ``IM``
  or ``MI`` (a v7.3 HDF5 file, a v4 file, a zip or text file renamed ``.mat`` are refused);
- each data element's tag (type and declared size): a size past the end of the file is a
  truncated file; a compressed element (``miCOMPRESSED``) is inflated incrementally, its inner
  tag read first and a declared size above :data:`MAX_MAT_INFLATED` refused before anything
  else is inflated, and inflation stops one byte past the declared size (a zlib bomb that lies
  about its size is refused at that point, never inflated in full); corrupt zlib data is named;
- each array's flags, dimensions and name: a complex array is refused naming the variable
  (a controller's coefficients are real); more than :data:`MAX_MAT_ELEMENTS` values is refused.

Formats: the MAT-File Format reference (MathWorks), "Level 5 MAT-File Format" (header, tags,
small data elements, array flags subelement).
"""

from __future__ import annotations

import io
import struct
import zlib
from math import prod
from pathlib import Path
from typing import Any

from .errors import ConfigError
from .user_files import cut, read_user_bytes

__all__ = ["MAX_MAT_BYTES", "MAX_MAT_INFLATED", "MAX_MAT_ELEMENTS", "read_mat_bytes",
           "check_mat_bytes", "load_mat_bytes"]

#: Largest .mat file read [bytes]; a controller's coefficients take a few KiB.
MAX_MAT_BYTES = 16 * 2**20
#: Largest size one compressed element may declare or inflate to [bytes].
MAX_MAT_INFLATED = 16 * 2**20
#: Most values of one array (a 1000-state A matrix has 1e6).
MAX_MAT_ELEMENTS = 1_000_000

_HEADER = 128
_MI_INT8, _MI_INT32, _MI_UINT32, _MI_MATRIX, _MI_COMPRESSED = 1, 5, 6, 14, 15
_COMPLEX_FLAG = 0x0800
_CLASSES = {1: "a cell array", 2: "a struct", 3: "an object", 4: "text", 5: "a sparse matrix",
            6: "double", 7: "single", 8: "int8", 9: "uint8", 10: "int16", 11: "uint16",
            12: "int32", 13: "uint32", 14: "int64", 15: "uint64"}
_HINT = "save the controller with MATLAB 'save c.mat ... -v7' or Octave save('-v7', ...)"


class _Bad(ValueError):
    """What is wrong with the file (the message)."""


def read_mat_bytes(path: Path, key: str = "file", source: str | None = None) -> bytes:
    """The bytes of a ``.mat`` file, read as a regular file of bounded size, then checked.

    Raises
    ------
    ConfigError
        Naming the file (or ``source``) and ``key``.
    """
    data = read_user_bytes(Path(path), MAX_MAT_BYTES, source, key, ".mat file")
    check_mat_bytes(data, source or str(path), key)
    return data


def check_mat_bytes(data: bytes, where: str, key: str | None = "file") -> None:
    """Refuse a ``.mat`` image whose header, element sizes or arrays are not a plain real
    MAT v5 file (module docstring), before anything is inflated beyond its bound.

    Raises
    ------
    ConfigError
        ``where: key: not a MATLAB .mat file (...)``, a truncated or corrupt element, a size
        above the bound, or a complex or oversized array (naming the variable).
    """
    try:
        _walk(data)
    except _Bad as exc:
        raise ConfigError(str(exc), where, key) from None


def load_mat_bytes(data: bytes, where: str, key: str | None = "file") -> dict[str, Any]:
    """scipy's ``loadmat`` of a checked image (:func:`check_mat_bytes`)."""
    from scipy.io import loadmat

    try:
        return dict(loadmat(io.BytesIO(data), squeeze_me=False))
    except Exception as exc:  # noqa: BLE001 - a damaged file fails in many ways inside scipy
        reason = cut(str(exc).split("\n")[0], 120) or type(exc).__name__
        raise ConfigError(f"cannot read as a MATLAB .mat file ({reason})", where,
                          key) from None


def _walk(data: bytes) -> None:
    if not data:
        raise _Bad("the file is empty: not a MATLAB .mat file")
    if data[:4] == b"PK\x03\x04":
        raise _Bad(f"this is a zip file (an .npz?), not a MATLAB .mat file; {_HINT}")
    if data.startswith(b"MATLAB 7.3") or data[512:520] == b"\x89HDF\r\n\x1a\n":
        raise _Bad("MATLAB v7.3 (HDF5) .mat files are not supported: save with -v7 (MATLAB "
                   "'save f.mat ... -v7', Octave save('-v7', ...))")
    if len(data) < _HEADER:
        raise _Bad(f"the file has {len(data)} bytes, less than the 128-byte header of a MATLAB "
                   f".mat file; {_HINT}")
    endian = data[126:128]
    if endian not in (b"IM", b"MI"):
        raise _Bad(f"no MAT v5 header (endian indicator {data[126:128]!r}, expected 'IM' or "
                   f"'MI'): a text file or another format renamed .mat? {_HINT}")
    order = "<" if endian == b"IM" else ">"
    (version,) = struct.unpack(order + "H", data[124:126])
    if version != 0x0100:
        raise _Bad(f"MAT header version 0x{version:04x} is not 0x0100 (MAT v5/v7); {_HINT}")
    pos, index = _HEADER, 0
    while pos < len(data):
        if len(data) - pos < 8:
            raise _Bad(f"truncated: {len(data) - pos} stray byte(s) after element {index}")
        mdtype, nbytes = struct.unpack(order + "II", data[pos:pos + 8])
        if mdtype >> 16:  # small data element: 4 bytes of data in the tag itself
            pos += 8
            index += 1
            continue
        end = pos + 8 + nbytes
        if end > len(data):
            raise _Bad(f"element {index} declares {nbytes} bytes but the file ends after "
                       f"{len(data) - pos - 8}: truncated")
        body = data[pos + 8:end]
        if mdtype == _MI_COMPRESSED:
            _check_matrix(_inflate(body, index, order), order, index)
            pos = end
        else:
            if mdtype == _MI_MATRIX:
                _check_matrix(data[pos:end], order, index)
            pos = end + (-nbytes % 8)
        index += 1


def _inflate(body: bytes, index: int, order: str) -> bytes:
    """The inflated element of a ``miCOMPRESSED`` body, its declared size checked first."""
    d = zlib.decompressobj()
    try:
        head = d.decompress(body, 8)
        while len(head) < 8 and d.unconsumed_tail:
            head += d.decompress(d.unconsumed_tail, 8 - len(head))
        if len(head) < 8:
            raise _Bad(f"compressed element {index} holds no element tag (truncated)")
        _, declared = struct.unpack(order + "II", head)
        if declared > MAX_MAT_INFLATED:
            raise _Bad(f"compressed element {index} declares {declared} bytes once inflated, "
                       f"above the bound of {MAX_MAT_INFLATED // 2**20} MiB: not a controller "
                       "(a zlib bomb?)")
        want = 8 + declared
        out = [head]
        got = len(head)
        tail = d.unconsumed_tail
        while tail and got <= want:
            chunk = d.decompress(tail, want + 1 - got)
            out.append(chunk)
            got += len(chunk)
            tail = d.unconsumed_tail
        if got > want:
            raise _Bad(f"compressed element {index} inflates beyond the {declared} bytes it "
                       "declares: not a MATLAB .mat file (a zlib bomb?)")
    except zlib.error as exc:
        raise _Bad(f"compressed element {index} is corrupt ({exc}); {_HINT}") from None
    if got < want:
        raise _Bad(f"compressed element {index} inflates to {got - 8} of the {declared} bytes "
                   "it declares: truncated")
    return b"".join(out)


def _sub(elem: bytes, pos: int, order: str, index: int) -> tuple[int, bytes, int]:
    """(type, data, next position) of the subelement at ``pos`` of a matrix element."""
    if pos + 8 > len(elem):
        raise _Bad(f"array element {index} is truncated (its subelements)")
    mdtype, nbytes = struct.unpack(order + "II", elem[pos:pos + 8])
    if mdtype >> 16:
        small = mdtype >> 16
        return mdtype & 0xFFFF, elem[pos + 4:pos + 4 + min(small, 4)], pos + 8
    end = pos + 8 + nbytes
    if end > len(elem):
        raise _Bad(f"array element {index} is truncated (a subelement declares {nbytes} bytes)")
    return mdtype, elem[pos + 8:end], end + (-nbytes % 8)


def _check_matrix(elem: bytes, order: str, index: int) -> None:
    """Flags, dimensions and name of one ``miMATRIX`` element (tag included)."""
    if len(elem) < 8:
        raise _Bad(f"element {index} is truncated")
    mdtype, nbytes = struct.unpack(order + "II", elem[:8])
    if mdtype != _MI_MATRIX:
        return  # other elements carry no variable
    if nbytes == 0:
        return  # an empty matrix
    ftype, flags, pos = _sub(elem, 8, order, index)
    if ftype != _MI_UINT32 or len(flags) < 4:
        raise _Bad(f"array element {index} has no array flags: not a MATLAB .mat file")
    (word,) = struct.unpack(order + "I", flags[:4])
    cls = word & 0xFF
    dtype, dims_raw, pos = _sub(elem, pos, order, index)
    if dtype != _MI_INT32 or len(dims_raw) < 8 or len(dims_raw) % 4:
        raise _Bad(f"array element {index} has no dimensions: not a MATLAB .mat file")
    dims = struct.unpack(order + f"{len(dims_raw) // 4}i", dims_raw)
    ntype, name_raw, _ = _sub(elem, pos, order, index)
    name = name_raw.decode("latin-1", "replace") if ntype == _MI_INT8 else f"#{index}"
    label = f"variable '{cut(name)}'"
    if any(d < 0 for d in dims):
        raise _Bad(f"{label} has negative dimensions {dims}")
    count = prod(dims)
    if count > MAX_MAT_ELEMENTS and cls in range(5, 16):
        raise _Bad(f"{label} has {count} values (dimensions {'x'.join(map(str, dims))}); a "
                   f"controller's arrays hold at most {MAX_MAT_ELEMENTS}")
    if word & _COMPLEX_FLAG:
        raise _Bad(f"{label} is complex; a controller's coefficients are real (save real(x))")
