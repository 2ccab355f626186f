"""A chunk's arrays as an uncompressed ``.npz``, laid out in memory for one write.

``numpy.savez`` writes each member through :mod:`zipfile` with small writes
and seeks back to patch its header: about 1 ms of interpreter work a chunk
(a 750-point chunk of 8 arrays: 66 writes, 26 seeks), in the run's main
thread while the workers compute, holding the GIL they need between kernel
calls.  :func:`npz_pieces` lays out the same kind of archive (ZIP, method
*stored*, each member ``<name>.npy`` in numpy's format 1.0 with numpy's own
header) as a few pieces for one buffered write, the arrays' data uncopied.
It is read back by ``numpy.load``, which checks every member's CRC-32, so a
damaged chunk is still detected.

The layout follows PKWARE's APPNOTE (4.3.7 local file header, 4.3.12
central directory header, 4.3.16 end of central directory record).
"""

from __future__ import annotations

import functools
import io
import struct
import zlib
from collections.abc import Mapping

import numpy as np

_LOCAL_HEADER = struct.Struct("<IHHHHHIIIHH")
_CENTRAL_HEADER = struct.Struct("<IHHHHHHIIIHHHHHII")
_END_OF_CENTRAL_DIRECTORY = struct.Struct("<IHHHHIIH")
_VERSION = 20  # 2.0, what zipfile records for a member without ZIP64
_DOS_DATE = (0 << 9) | (1 << 5) | 1  # 1980-01-01, the format's first day; time 00:00
_EXTERNAL_ATTRIBUTES = 0o100600 << 16  # a regular file, rw------- (as made on Unix)
_MADE_BY = (3 << 8) | _VERSION  # Unix
_LIMIT = 0xFFFFFFFF  # sizes and offsets past 4 GiB would need ZIP64: numpy.savez's


@functools.lru_cache(maxsize=256)
def _npy_header(descr: str, shape: tuple[int, ...]) -> bytes:
    """numpy's own format-1.0 header of a C-ordered array (chunks repeat a few)."""
    buffer = io.BytesIO()
    np.lib.format.write_array_header_1_0(
        buffer, {"descr": descr, "fortran_order": False, "shape": shape})
    return buffer.getvalue()


def _npy(array: np.ndarray) -> tuple[bytes, memoryview] | None:
    """The ``.npy`` header of ``array`` and its data (a view, not a copy, where
    the array is C-contiguous); None where numpy's writer must decide (object
    arrays are pickled, structured dtypes described as lists, and a header
    may not fit format 1.0)."""
    if array.dtype.hasobject:
        return None
    descr = np.lib.format.dtype_to_descr(array.dtype)
    if not isinstance(descr, str):
        return None
    try:
        header = _npy_header(descr, array.shape)
    except ValueError:  # longer than format 1.0's 65,535 bytes
        return None
    # bytes of any dtype as one flat run (memoryview refuses datetimes, 0-d views)
    data = np.ascontiguousarray(array).reshape(-1).view(np.uint8)
    return header, memoryview(data)


def npz_pieces(values: Mapping[str, np.ndarray]) -> list[bytes | memoryview] | None:
    """An uncompressed ``.npz`` holding ``values``, as the pieces to write in order.

    The arrays' data are views of them, not copies (as ``numpy.savez``
    copies none), so a large chunk does not double the memory it takes.

    Parameters
    ----------
    values
        Member name -> array, in the order the members are written.

    Returns
    -------
    list of bytes and memoryview, or None
        The archive's bytes, in order: ``numpy.load`` of them joined gives
        each array with its dtype, shape and values (C order).  None where
        ``numpy.savez`` must write it instead: an object or structured array,
        or an archive past the 4 GiB a plain ZIP records.
    """
    pieces: list[bytes | memoryview] = []
    central: list[bytes] = []
    offset = 0
    for name, value in values.items():
        npy = _npy(np.asanyarray(value))
        if npy is None:
            return None
        header, data = npy
        member = f"{name}.npy".encode()
        crc = zlib.crc32(data, zlib.crc32(header))
        size = len(header) + data.nbytes
        if size >= _LIMIT or offset >= _LIMIT:
            return None
        flags = 0x800 if not member.isascii() else 0  # names in UTF-8
        pieces += [_LOCAL_HEADER.pack(0x04034B50, _VERSION, flags, 0, 0, _DOS_DATE, crc, size,
                                      size, len(member), 0) + member + header, data]
        central.append(_CENTRAL_HEADER.pack(0x02014B50, _MADE_BY, _VERSION, flags, 0, 0,
                                            _DOS_DATE, crc, size, size, len(member), 0, 0, 0,
                                            0, _EXTERNAL_ATTRIBUTES, offset) + member)
        offset += _LOCAL_HEADER.size + len(member) + size
    directory = b"".join(central)
    if offset >= _LIMIT or len(values) > 0xFFFF:
        return None
    end = _END_OF_CENTRAL_DIRECTORY.pack(0x06054B50, 0, 0, len(values), len(values),
                                         len(directory), offset, 0)
    return [*pieces, directory + end]
