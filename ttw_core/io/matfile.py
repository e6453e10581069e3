"""MATLAB .mat files read with bounded memory: inspect first, inflate only what is needed.

``scipy.io.loadmat`` inflates every compressed variable in full, with no bound: a file of a
few hundred kB can hold gigabytes (a "decompression bomb"). This module reads a MAT file in
three steps:

1. :func:`inspect_mat` walks the MAT v5 data-element tags (Level 5 MAT-File Format, "Data
   Element Format": an 8-byte tag ``(data type, byte count)``, type 15 = ``miCOMPRESSED``,
   14 = ``miMATRIX``). For a compressed element only the first few hundred bytes are inflated,
   enough to read the inner ``miMATRIX`` tag (its declared uncompressed size) and the variable's
   name, shape and class (read from the array-flags, dimensions and name subelements).
2. The declared sizes are checked against ``max_inflated_bytes`` (the whole file, and each
   variable by its shape) before anything is inflated.
3. :func:`load_mat_variables` inflates only the named variables, each with a
   ``zlib.decompressobj`` loop bounded by ``max_length``: a stream that would produce more
   than its tag declared is refused. The inflated elements are written into a small
   uncompressed MAT file in memory, which ``loadmat`` then reads (its input is now bounded).

MAT v4 files (never compressed) are read directly once :func:`scipy.io.whosmat` (headers
only, no data) shows that their arrays fit. (``whosmat`` is not used for v5 files: for a
compressed element it may inflate more than the header.) v7.3 (HDF5) files are refused. Every refusal is a :class:`MatFileError`
(a ``ValueError``).
"""

from __future__ import annotations

import io
import struct
import zlib
from dataclasses import dataclass
from typing import Iterable

import numpy as np

__all__ = ["MatFileError", "MatVariable", "MatInspection", "inspect_mat", "load_mat_variables"]

MI_MATRIX = 14
MI_COMPRESSED = 15
HEADER_BYTES = 128
#: Bytes inflated from each compressed element to read its inner tag and name.
PEEK_BYTES = 512
_CHUNK = 1 << 16


class MatFileError(ValueError):
    """A MAT file refused before (or while) inflating it; ``variable`` names the culprit if one."""

    def __init__(self, message: str, *, variable: str | None = None):
        super().__init__(message)
        self.variable = variable


@dataclass(frozen=True)
class MatVariable:
    """One top-level variable of a MAT v5 file.

    Attributes
    ----------
    name : variable name.
    offset : byte offset of its data-element tag in the file.
    stored_bytes : bytes it occupies in the file (tag included).
    inflated_bytes : declared size of the ``miMATRIX`` element once inflated [bytes]
        (tag included); equal to ``stored_bytes`` when not compressed.
    compressed : whether the element is ``miCOMPRESSED``.
    shape : array shape from the header (``scipy.io.whosmat``), or None.
    mat_class : MATLAB class (``'double'``, ``'char'``, ...), or None.
    """

    name: str
    offset: int
    stored_bytes: int
    inflated_bytes: int
    compressed: bool
    shape: tuple[int, ...] | None = None
    mat_class: str | None = None


@dataclass(frozen=True)
class MatInspection:
    """What :func:`inspect_mat` found: the version (4 or 5), byte order and variables."""

    version: int
    byte_order: str
    variables: tuple[MatVariable, ...]

    @property
    def inflated_bytes(self) -> int:
        """Declared size of every variable once inflated [bytes]."""
        return int(sum(v.inflated_bytes for v in self.variables))

    def names(self) -> list[str]:
        return [v.name for v in self.variables]


def _mib(n: float) -> str:
    return f"{n / 2 ** 20:.3g} MiB"


#: MATLAB class numbers of the array-flags subelement (the MAT-file format's mxCLASS values).
_CLASSES = {1: "cell", 2: "struct", 3: "object", 4: "char", 5: "sparse", 6: "double", 7: "single", 8: "int8",
            9: "uint8", 10: "int16", 11: "uint16", 12: "int32", 13: "uint32", 14: "int64", 15: "uint64"}


def _matrix_header(inner: bytes, bo: str) -> tuple[str | None, tuple[int, ...] | None, str | None]:
    """(name, shape, class) of a miMATRIX element from its first bytes (tag, array flags,
    dimensions, name); Nones where the bytes are too short or malformed."""
    try:
        pos = 8  # the miMATRIX tag itself
        parts = []
        for _ in range(3):  # array flags, dimensions, name
            t, n = struct.unpack_from(bo + "II", inner, pos)
            if t >> 16:  # small data element: up to 4 bytes of data in the tag
                n = t >> 16
                raw = inner[pos + 4:pos + 4 + n]
                pos += 8
            else:
                raw = inner[pos + 8:pos + 8 + n]
                if len(raw) < n:
                    return None, None, None
                pos += 8 + n + (-n % 8)
            parts.append(raw)
        flags, dims, name = parts
        cls = _CLASSES.get(struct.unpack_from(bo + "I", flags, 0)[0] & 0xFF) if len(flags) >= 4 else None
        shape = tuple(struct.unpack_from(bo + f"{len(dims) // 4}i", dims, 0))
        return name.decode("latin-1"), shape, cls
    except struct.error:
        return None, None, None


def _shapes(data: bytes) -> dict[str, tuple[tuple[int, ...], str]]:
    from scipy.io import whosmat

    try:
        return {name: (tuple(int(s) for s in shape), cls) for name, shape, cls in whosmat(io.BytesIO(data))}
    except NotImplementedError:
        raise MatFileError("a MATLAB v7.3 (HDF5) file; save it with save(..., '-v7')") from None
    except Exception as exc:  # scipy raises ValueError/TypeError/... for non-MAT input
        raise MatFileError(f"not a readable MAT file: {exc}") from None


def inspect_mat(data: bytes) -> MatInspection:
    """Variables of a MAT file with their stored and declared inflated sizes, without inflating them.

    Raises :class:`MatFileError` for a v7.3 file, a truncated element or a tag that is not
    ``miMATRIX``/``miCOMPRESSED``.
    """
    data = bytes(data)
    if len(data) >= HEADER_BYTES and data[:6] == b"MATLAB":
        version = struct.unpack_from("<H", data, 124)[0]
        endian = data[126:128]
        if endian not in (b"IM", b"MI"):
            raise MatFileError("the MAT header has no byte-order mark")
        bo = "<" if endian == b"IM" else ">"
        if (version if bo == "<" else struct.unpack_from(">H", data, 124)[0]) == 0x0200:
            raise MatFileError("a MATLAB v7.3 (HDF5) file; save it with save(..., '-v7')")
        variables = []
        pos = HEADER_BYTES
        while pos + 8 <= len(data):
            mdtype, nbytes = struct.unpack_from(bo + "II", data, pos)
            if mdtype >> 16:
                raise MatFileError(f"unexpected small data element at byte {pos}")
            end = pos + 8 + nbytes
            if end > len(data):
                raise MatFileError(f"the element at byte {pos} declares {nbytes} bytes, past the end of the file")
            if mdtype == MI_COMPRESSED:
                d = zlib.decompressobj()
                try:
                    inner = d.decompress(data[pos + 8:end], PEEK_BYTES)
                except zlib.error as exc:
                    raise MatFileError(f"corrupt compressed element at byte {pos}: {exc}") from None
                if len(inner) < 8:
                    raise MatFileError(f"the compressed element at byte {pos} is truncated")
                itype, inbytes = struct.unpack_from(bo + "II", inner, 0)
                if itype != MI_MATRIX:
                    raise MatFileError(f"the compressed element at byte {pos} holds type {itype}, not miMATRIX")
                name, shape, cls = _matrix_header(inner, bo)
                inflated = 8 + inbytes
            elif mdtype == MI_MATRIX:
                name, shape, cls = _matrix_header(data[pos:min(end, pos + PEEK_BYTES)], bo)
                inflated = 8 + nbytes
            else:
                raise MatFileError(f"unexpected data element type {mdtype} at byte {pos}")
            name = name or f"<element at byte {pos}>"
            variables.append(MatVariable(name, pos, 8 + nbytes, inflated, mdtype == MI_COMPRESSED, shape, cls))
            pos = end + (-nbytes % 8 if mdtype == MI_MATRIX else 0)
        return MatInspection(5, bo, tuple(variables))
    # MAT v4 (no text header, never compressed): whosmat tells the shapes.
    shapes = _shapes(data)
    variables = tuple(MatVariable(name, 0, len(data), int(np.prod(shape, dtype=float)) * 8, False, shape, cls)
                      for name, (shape, cls) in shapes.items())
    return MatInspection(4, "<", variables)


def check_inflated_size(info: MatInspection, max_inflated_bytes: int) -> None:
    """Refuse a file whose variables would inflate past ``max_inflated_bytes`` [bytes], in total
    (declared sizes) or by one array's shape (8 bytes per element)."""
    if info.inflated_bytes > max_inflated_bytes:
        worst = max(info.variables, key=lambda v: v.inflated_bytes)
        raise MatFileError(
            f"the file would inflate to {_mib(info.inflated_bytes)}, above the limit of {_mib(max_inflated_bytes)} "
            f"(variable {worst.name!r}: {_mib(worst.inflated_bytes)} from {_mib(worst.stored_bytes)} stored)",
            variable=worst.name)
    for v in info.variables:
        if v.shape is not None and float(np.prod(v.shape, dtype=float)) * 8 > max_inflated_bytes:
            raise MatFileError(f"variable {v.name!r} has shape {v.shape}, above the limit of "
                               f"{_mib(max_inflated_bytes)} once read", variable=v.name)


def _inflate(data: bytes, var: MatVariable, limit: int) -> bytes:
    """The inflated miMATRIX element of a compressed variable; at most ``limit`` bytes."""
    want = var.inflated_bytes
    if want > limit:
        raise MatFileError(f"variable {var.name!r} would inflate to {_mib(want)}, above the limit of "
                           f"{_mib(limit)}", variable=var.name)
    d = zlib.decompressobj()
    src = memoryview(data)[var.offset + 8:var.offset + var.stored_bytes]
    out = bytearray()
    try:
        buf = d.decompress(src, want + 1 - len(out))
        out += buf
        while d.unconsumed_tail and len(out) <= want:
            out += d.decompress(d.unconsumed_tail, want + 1 - len(out))
    except zlib.error as exc:
        raise MatFileError(f"variable {var.name!r}: corrupt compressed data ({exc})", variable=var.name) from None
    if len(out) > want or d.unconsumed_tail:
        raise MatFileError(f"variable {var.name!r} inflates past the {_mib(want)} its header declares",
                           variable=var.name)
    if len(out) < want:
        raise MatFileError(f"variable {var.name!r} is truncated ({len(out)} of {want} bytes)", variable=var.name)
    return bytes(out)


def load_mat_variables(data: bytes, names: Iterable[str], *, max_inflated_bytes: int,
                       info: MatInspection | None = None) -> dict[str, np.ndarray]:
    """Read only ``names`` from a MAT file, never inflating more than ``max_inflated_bytes`` in total.

    Parameters
    ----------
    data : the file's bytes.
    names : variables to read (absent ones are skipped).
    max_inflated_bytes : bound on the inflated size [bytes] (whole file, as declared, and
        the variables actually inflated).
    info : the result of :func:`inspect_mat` when the caller has it.

    Returns
    -------
    dict name -> array, as ``scipy.io.loadmat(squeeze_me=False, chars_as_strings=True)`` gives.
    """
    from scipy.io import loadmat

    data = bytes(data)
    info = info or inspect_mat(data)
    check_inflated_size(info, max_inflated_bytes)
    wanted = set(names)
    if info.version == 4:
        return {k: v for k, v in _loadmat(loadmat, data, sorted(wanted & set(info.names()))).items()}
    budget = max_inflated_bytes
    parts = [data[:HEADER_BYTES]]
    for var in info.variables:
        if var.name not in wanted:
            continue
        if var.compressed:
            element = _inflate(data, var, budget)
        else:
            element = data[var.offset:var.offset + var.stored_bytes]
        budget -= len(element)
        parts.append(element + b"\0" * (-len(element) % 8))
    if len(parts) == 1:
        return {}
    return _loadmat(loadmat, b"".join(parts), None)


def _loadmat(loadmat, data: bytes, names: list[str] | None) -> dict[str, np.ndarray]:
    try:
        mat = loadmat(io.BytesIO(data), squeeze_me=False, chars_as_strings=True, variable_names=names)
    except NotImplementedError:
        raise MatFileError("a MATLAB v7.3 (HDF5) file; save it with save(..., '-v7')") from None
    except MatFileError:
        raise
    except Exception as exc:
        raise MatFileError(f"not a readable MAT file: {exc}") from None
    return {k: v for k, v in mat.items() if not k.startswith("__")}
