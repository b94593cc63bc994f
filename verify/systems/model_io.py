"""Model files: :func:`load_model` and the TOML, JSON, ``.npz`` and MATLAB ``.mat`` readers
behind it.

:func:`_load_file` reads a model file by its suffix and hands the mapping it holds to the
validation of :mod:`verify.systems.model`; every OS error and every malformed file becomes an
:class:`~verify.core.errors.InputError` naming the file. The binary readers are hardened: files,
and arrays once decompressed, are limited to ``verify.systems.model._MAX_BYTES`` bytes (looked up
at each call), ``.npz`` archives are read without pickles, and the structure of a MATLAB v5
file is walked before scipy reads it (scipy's compiled reader can crash the interpreter on
a corrupt file). The formats are documented in :func:`load_model`; the
:class:`~verify.systems.model.AgentModel`, its validation and the built-ins are in
:mod:`verify.systems.model`.
"""

from __future__ import annotations

import io
import json
import os
import struct
import tomllib
import warnings
import zlib
from pathlib import Path
from typing import Any

import numpy as np

from verify.core.errors import InputError
from verify.systems import model as _model
from verify.systems.model import (_BUILTINS, MODEL_FILE_SUFFIXES, AgentModel, _clip, _field,
                                  _from_mapping, _show, builtin_model)


__all__ = ["load_model"]


def _exists(path: Path) -> bool:
    try:
        return path.exists()
    except OSError:  # a name too long for the file system: no such file
        return False


def _read_bytes(path: Path, spec: str) -> bytes:
    """Read a model file, turning every OS error into an InputError."""
    try:
        there, regular = path.exists(), path.is_file()
    except OSError as exc:  # a name too long for the file system, a loop of links
        raise InputError("model", f"cannot read {_clip(spec, 80)!r}: "
                         f"{exc.strerror or exc}") from None
    if not there:
        raise InputError("model", f"no such file {spec!r}")
    if not regular:
        raise InputError("model", f"{spec!r} is not a file")
    try:
        if path.stat().st_size > _model._MAX_BYTES:
            raise InputError(_field(spec), "expected a model file of at most "
                             f"{_model._MAX_BYTES} bytes")
        return path.read_bytes()
    except OSError as exc:
        raise InputError("model", f"cannot read {spec!r}: {exc.strerror or exc}") from None


def _parse_toml(raw: bytes, origin: str) -> Any:
    """Parse TOML bytes (UTF-8)."""
    try:
        return tomllib.loads(raw.decode("utf-8"))
    except UnicodeDecodeError:
        raise InputError(_field(origin), "expected a UTF-8 text file (TOML)") from None
    except (tomllib.TOMLDecodeError, RecursionError, ValueError) as exc:
        raise InputError(_field(origin), f"expected valid TOML: {exc}") from None


def _parse_json(raw: bytes, origin: str) -> Any:
    """Parse JSON bytes (NaN and Infinity parse, and are refused later as non-finite)."""
    try:
        return json.loads(raw)
    except UnicodeDecodeError:
        raise InputError(_field(origin), "expected a UTF-8 text file (JSON)") from None
    except (ValueError, RecursionError) as exc:
        raise InputError(_field(origin), f"expected valid JSON: {exc}") from None


def _array_value(value: Any) -> Any:
    """Unwrap what a binary archive stores: a one-string array is a name, sparse is dense."""
    if isinstance(value, np.ndarray) and value.dtype.kind == "U" and value.size == 1:
        return str(value.reshape(-1)[0])
    if hasattr(value, "toarray") and hasattr(value, "check_format"):  # sparse, from loadmat
        value.check_format(full_check=True)  # corrupt indices would crash toarray()
        return value.toarray()
    return value


def _parse_npz(path: Path, origin: str) -> dict[str, Any]:
    """Read the arrays of an ``.npz`` archive (no pickles)."""
    def corrupt(exc: Exception) -> InputError:
        return InputError(_field(origin), "expected a valid .npz archive (numpy.savez): "
                          f"{type(exc).__name__}: {_clip(str(exc))}")

    try:
        archive = np.load(path, allow_pickle=False)
    except Exception as exc:  # numpy/zipfile raise many types on corrupt data
        raise corrupt(exc) from None
    if not isinstance(archive, np.lib.npyio.NpzFile):
        raise InputError(_field(origin), "expected an .npz archive of arrays A, B, C, E, "
                         "got a single .npy array")
    try:
        with archive:
            if any(info.file_size > _model._MAX_BYTES for info in archive.zip.infolist()):
                raise ValueError(f"an array larger than {_model._MAX_BYTES} bytes")
            return {key: _array_value(archive[key]) for key in archive.files}
    except Exception as exc:  # members are read lazily: corrupt data surfaces here
        raise corrupt(exc) from None


# MATLAB v5 data types scipy can turn into arrays (miMATRIX 14 and miCOMPRESSED 15 excluded),
# with their item sizes; and the array classes a model file may hold.
_MI_ITEMSIZE = {1: 1, 2: 1, 3: 2, 4: 2, 5: 4, 6: 4, 7: 4, 9: 8, 12: 8, 13: 8, 16: 1, 17: 2, 18: 4}
_MI_INT8, _MI_INT32, _MI_UINT32, _MI_UTF8, _MI_MATRIX, _MI_COMPRESSED = 1, 5, 6, 16, 14, 15
_MX_CHAR, _MX_SPARSE, _MX_NUMERIC = 4, 5, range(6, 16)


class _MatStructureError(Exception):
    """A MATLAB v5 file that is malformed or holds more than numeric matrices and strings."""


def _mat_elements(buf: bytes, endian: str) -> list[tuple[int, bytes]]:
    """Split the body of an miMATRIX into its data elements ``(mdtype, data)``.

    Tags are read as scipy's ``VarReader5`` reads them: a nonzero upper half of the first
    word marks a small data element (at most 4 bytes, inside the tag); a full element is
    padded to 8 bytes. Every element must lie inside ``buf`` and have a known data type.
    """
    elements, pos = [], 0
    while pos < len(buf):
        if pos + 8 > len(buf):
            raise _MatStructureError("truncated data element")
        word, count = struct.unpack_from(endian + "II", buf, pos)
        if word >> 16:
            mdtype, count, start, step = word & 0xFFFF, word >> 16, pos + 4, 8
            if count > 4:
                raise _MatStructureError("bad small data element")
        else:
            mdtype, start, step = word, pos + 8, 8 + count + (-count % 8)
            if start + count > len(buf):
                raise _MatStructureError("data element overruns its matrix")
        if mdtype not in _MI_ITEMSIZE and mdtype != _MI_MATRIX:  # nested: cells, structs
            raise _MatStructureError(f"data element of unknown type {mdtype}")
        elements.append((mdtype, buf[start:start + count]))
        pos += step
    return elements


def _mat_header(elements: list[tuple[int, bytes]], endian: str) -> tuple[int, int, int]:
    """Check the array flags, dimensions and name of a matrix; return (class, flags, size)."""
    if len(elements) < 3 or elements[0][0] != _MI_UINT32 or len(elements[0][1]) != 8:
        raise _MatStructureError("bad matrix header")
    flags = struct.unpack_from(endian + "I", elements[0][1])[0]
    (dims_type, dims), (name_type, name) = elements[1], elements[2]
    if dims_type not in (_MI_INT32, _MI_UINT32) or len(dims) != 8:
        raise _MatStructureError("expected 2-D arrays")
    rows, cols = struct.unpack(endian + "ii", dims)
    if rows < 0 or cols < 0 or rows * cols * 8 > _model._MAX_BYTES:
        raise _MatStructureError(f"bad or too large dimensions {rows}x{cols}")
    if name_type not in (_MI_INT8, _MI_UTF8) or not name.isascii():
        raise _MatStructureError("bad variable name")
    return flags & 0xFF, flags, rows * cols


def _mat_check_matrix(buf: bytes, endian: str) -> None:
    """Check one miMATRIX body: a numeric matrix, a sparse matrix or a char array."""
    elements = _mat_elements(buf, endian)
    mclass, flags, size = _mat_header(elements, endian)
    data, complex_ = elements[3:], bool(flags >> 11 & 1)
    if mclass not in _MX_NUMERIC and mclass not in (_MX_SPARSE, _MX_CHAR):
        raise _MatStructureError(f"unsupported MATLAB class {mclass} (only numeric "
                                 "matrices and strings)")
    if any(mdtype not in _MI_ITEMSIZE for mdtype, _ in data):
        raise _MatStructureError("matrix data of an unknown type")
    if mclass in _MX_NUMERIC:
        if len(data) != 1 + complex_ or any(
                len(d) != size * _MI_ITEMSIZE[t] for t, d in data):
            raise _MatStructureError("numeric data does not match the dimensions")
    elif mclass == _MX_SPARSE:
        if len(data) != 3 + complex_:
            raise _MatStructureError("bad sparse matrix")
    elif len(data) != 1 or data[0][0] not in (1, 2, 4, 16, 17, 18):
        raise _MatStructureError("bad char array")


def _mat_inflate(body: bytes) -> bytes:
    """Decompress an miCOMPRESSED element, refusing corrupt or oversized data."""
    inflater = zlib.decompressobj()
    try:
        out = inflater.decompress(body, _model._MAX_BYTES)
    except zlib.error as exc:
        raise _MatStructureError(f"corrupt compressed data ({exc})") from None
    if inflater.unconsumed_tail or not inflater.eof:
        raise _MatStructureError("compressed data truncated or too large")
    return out


def _mat_check_v5(raw: bytes) -> None:
    """Check the structure of a MATLAB v5 file before scipy reads it.

    scipy's compiled reader trusts the data types and sizes in the file, and can crash the
    interpreter (not raise) on a corrupt file. This walks every element with the same reading
    rules and refuses, as :class:`_MatStructureError`, anything malformed or beyond what a
    model file needs (numeric or sparse matrices, strings).
    """
    endian = "<" if raw[126:128] == b"IM" else ">"  # as scipy's guess_byte_order
    pos = 128
    while pos < len(raw):
        if pos + 8 > len(raw):
            raise _MatStructureError("truncated variable")
        mdtype, count = struct.unpack_from(endian + "II", raw, pos)
        body = raw[pos + 8:pos + 8 + count]
        if count == 0 or len(body) < count:
            raise _MatStructureError("empty or truncated variable")
        if mdtype == _MI_COMPRESSED:
            body = _mat_inflate(body)
            inner = struct.unpack_from(endian + "II", body) if len(body) >= 8 else (0, 0)
            if inner[0] != _MI_MATRIX or inner[1] > len(body) - 8:
                raise _MatStructureError("compressed variable is not a matrix")
            body = body[8:8 + inner[1]]
        elif mdtype != _MI_MATRIX:
            raise _MatStructureError(f"expected a matrix, got data type {mdtype}")
        _mat_check_matrix(body, endian)
        pos += 8 + count


def _mat_variables(raw: bytes) -> dict[str, Any]:
    """Read a MATLAB file's variables with scipy, after checking a v5 file's structure."""
    import scipy.io
    import scipy.io.matlab

    major, _ = scipy.io.matlab.matfile_version(io.BytesIO(raw))
    if major == 2:
        raise _MatStructureError("MATLAB v7.3 (HDF5) files are not supported; save with -v7")
    if major == 1:
        _mat_check_v5(raw)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        data = scipy.io.loadmat(io.BytesIO(raw))
    for warning in caught:  # scipy warns (not raises) on unreadable or duplicate variables
        if warning.category is Warning or issubclass(warning.category,
                                                     scipy.io.matlab.MatReadWarning):
            raise _MatStructureError(str(warning.message))
        warnings.warn_explicit(warning.message, warning.category, warning.filename,
                               warning.lineno)
    return data


def _parse_mat(raw: bytes, origin: str) -> dict[str, Any]:
    """Read the variables of a MATLAB ``.mat`` file (v4 to v7; v7.3/HDF5 is refused)."""
    try:
        data = _mat_variables(raw)
        return {k: _array_value(v) for k, v in data.items() if not k.startswith("__")}
    except Exception as exc:  # scipy.io raises many types on corrupt data
        raise InputError(_field(origin), "expected a valid MATLAB .mat file (v4-v7, "
                         f"scipy.io.savemat): {_clip(str(exc))}") from None


def _load_file(path: Path, spec: str) -> AgentModel:
    """Load a model file whose suffix names its format."""
    suffix = path.suffix.lower()
    raw = _read_bytes(path, spec)
    if suffix == ".toml":
        data = _parse_toml(raw, spec)
    elif suffix == ".json":
        data = _parse_json(raw, spec)
    elif suffix == ".npz":
        data = _parse_npz(path, spec)
    else:
        data = _parse_mat(raw, spec)
    return _from_mapping(data, path.stem or "custom", spec)


def load_model(spec: str | os.PathLike[str]) -> AgentModel:
    """Load a model from a file, or return a built-in one by name.

    A ``spec`` ending in ``.toml``, ``.json``, ``.npz`` or ``.mat`` (any case) is a file;
    otherwise a built-in name (see :func:`builtin_model`); an existing path with any other
    suffix is refused as an unsupported file type. Built-in names win over a same-named file
    or directory without a suffix.

    TOML and JSON files hold keys ``name`` (optional, default the file stem), ``A``, ``B``,
    ``C`` (optional, meaning C = I), ``E`` as nested lists of numbers. ``.npz`` and MATLAB
    ``.mat`` files hold 2-D arrays ``A``, ``B``, ``C`` (optional), ``E`` and optionally a
    string ``name``; a 1-D array is refused, never read as a row or a column. ``.npz`` files
    are read without pickles. MATLAB files of format v4 to v7 are read (sparse matrices are
    made dense; v7.3/HDF5 is refused); the structure of a v5/v7 file is checked before scipy
    reads it, because scipy's compiled reader can crash the interpreter on a corrupt file,
    and cells, structs and objects are refused. Files, and arrays once decompressed, are
    limited to 64 MiB.

    Parameters
    ----------
    spec : str or path-like
        A built-in name or a file path.

    Returns
    -------
    AgentModel

    Raises
    ------
    InputError
        For an unknown name, a missing, unreadable or corrupt file, or invalid content; errors
        in a file's content name the file and the key, e.g. ``model file m.toml: A: ...``.
    """
    if isinstance(spec, os.PathLike):
        spec = os.fspath(spec)
    if not isinstance(spec, str):
        raise InputError("model", "expected a built-in name or a file path (from Python also "
                         "a dict of matrices, a tuple (A, B, C, E) or a control.StateSpace), "
                         f"got {_show(spec)}")
    path = Path(spec)
    if path.suffix.lower() in MODEL_FILE_SUFFIXES:
        return _load_file(path, spec)
    if spec in _BUILTINS:
        return builtin_model(spec)
    if spec and _exists(path):
        raise InputError("model", f"unsupported file type {path.suffix or '(none)'!r} for "
                         f"{spec!r} (expected {', '.join(MODEL_FILE_SUFFIXES)})")
    return builtin_model(spec)
