"""Graph files: the TOML, JSON and CSV readers behind :func:`verify.graph.load_graph`.

:func:`_load_file` reads a graph file by its suffix (``.toml``, ``.json``, ``.csv``) as
UTF-8 text and parses it: TOML and JSON through :meth:`~verify.graph.Graph.from_dict`, CSV
edge lists line by line (separator, header and ``# N = ...`` rules); every
:class:`~verify.errors.InputError` names the file and the line or entry at fault. The
formats are documented in :func:`verify.graph.load_graph`, which also resolves the built-in
names; the Graph class and the built-ins are in :mod:`verify.graph`, the validation of
numbers, edges and matrices in :mod:`verify.graph_validation`.
"""

from __future__ import annotations

import json
import re
import tomllib
from pathlib import Path

from verify.errors import InputError
from verify.graph import GRAPH_FILE_SUFFIXES, Graph
from verify.graph_validation import _coo, _edge_arrays, _node_count, _show

_N_COMMENT = re.compile(r"#\s*N\s*[=:]\s*(.*?)\s*")
_INT = re.compile(r"[+-]?[0-9]+")


def _csv_int(text):
    """Parse a CSV node id; None when it is not an integer."""
    if not _INT.fullmatch(text):
        return None
    try:
        return int(text)
    except ValueError:
        return None


def _csv_float(text):
    """Parse a CSV weight; None when it is not a number."""
    try:
        return float(text)
    except ValueError:
        return None


#: A header field: a name such as i, j, weight, source, a_ij (optionally quoted).
_HEADER_FIELD = re.compile(r"""(["']?)[A-Za-z_][A-Za-z0-9_ ]*\1""")
#: Separators other than the comma that a CSV edge list is sometimes written with.
_OTHER_SEPARATORS = ((";", "';'"), ("\t", "a tab"), ("|", "'|'"), (" ", "spaces"))


def _csv_header(fields):
    """True when the fields are clearly a header: 2 or 3 names, none of them a number."""
    return len(fields) in (2, 3) and all(_HEADER_FIELD.fullmatch(f) and _csv_float(f) is None
                                         for f in fields)


def _csv_line(fields, where, line):
    """Parse the fields of one CSV data line into ``(i, j)`` or ``(i, j, w)``."""
    parsed = [_csv_int(f) for f in fields[:2]] + [_csv_float(f) for f in fields[2:]]
    if len(fields) not in (2, 3) or None in parsed:
        hint = ""
        if len(fields) == 1:
            hint = next((f" (the separator is ',', not {label})"
                         for sep, label in _OTHER_SEPARATORS if sep in line.strip()), "")
        raise InputError(where, "expected 'i,j[,weight]' (comma-separated, integer node ids "
                         f"and a numeric weight), got {_show(line.strip())}{hint}")
    return tuple(parsed)


def _csv_count(match, where, N):
    """Parse the value of a ``# N = ...`` comment."""
    if N is not None:
        raise InputError(where, "expected at most one '# N = ...' comment")
    value = _csv_int(match.group(1))
    if value is None:
        raise InputError(where, f"expected '# N = <integer>', got {_show(match.group(0))}")
    return _node_count(value, field=where)


def _parse_csv(text, name):
    """Parse a CSV edge list (see :func:`verify.graph.load_graph`) into a Graph."""
    N, edges, lines, first = None, [], [], True
    for lineno, raw in enumerate(text.splitlines(), 1):
        line = raw.strip()
        if line.startswith("#"):
            match = _N_COMMENT.fullmatch(line)
            if match:
                N = _csv_count(match, f"line {lineno}", N)
            continue
        if not line:
            continue
        fields = [f.strip() for f in line.split(",")]
        if first and _csv_header(fields):
            first = False
            continue
        first = False
        edges.append(_csv_line(fields, f"line {lineno}", line))
        lines.append(lineno)
    if N is None:
        if not edges:
            raise InputError("edges", "expected at least one line 'i,j[,weight]' or a "
                             "'# N = ...' comment")
        largest = max(max(e[:2]) for e in edges)
        if largest < 2:
            raise InputError("N", f"expected an integer >= 2, inferred {largest} from the "
                             "largest node id (add a '# N = ...' comment)")
        N = _node_count(largest)
    rows, cols, weights = _edge_arrays(N, edges, lambda k: f"line {lines[k]}")
    return Graph(name, _coo(N, rows, cols, weights))


def _parse_mapping(text, suffix, name):
    """Parse TOML or JSON text into a Graph via :meth:`Graph.from_dict`."""
    try:
        data = tomllib.loads(text) if suffix == ".toml" else json.loads(text)
    except json.JSONDecodeError as exc:
        raise InputError("graph", f"malformed JSON at line {exc.lineno}, column "
                         f"{exc.colno}: {exc.msg}") from None
    except (ValueError, RecursionError) as exc:
        kind = "TOML" if suffix == ".toml" else "JSON"
        raise InputError("graph", f"malformed {kind}: {_show(str(exc), 200)}") from None
    return Graph.from_dict(data, name=name)


def _read_text(path, spec):
    """Read a graph file as UTF-8 text; missing or unreadable files raise InputError."""
    if not path.exists():
        raise InputError("graph", f"no such file {spec!r}")
    if not path.is_file():
        raise InputError("graph", f"expected a graph file, got the directory {spec!r}")
    try:
        return path.read_bytes().decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise InputError(f"graph file {spec}", f"expected UTF-8 text, got an invalid byte at "
                         f"offset {exc.start}") from None
    except OSError as exc:
        raise InputError("graph", f"cannot read {spec!r}: {exc.strerror}") from None


def _load_file(spec):
    """Load a graph file by its suffix; errors name the file."""
    path = Path(spec)
    suffix = path.suffix.lower()
    if suffix not in GRAPH_FILE_SUFFIXES:
        raise InputError("graph", f"unsupported graph file {str(spec)!r} (expected a "
                         ".toml, .json or .csv file)")
    text = _read_text(path, str(spec))
    try:
        if suffix == ".csv":
            return _parse_csv(text, path.stem)
        return _parse_mapping(text, suffix, path.stem)
    except InputError as exc:
        where = f"graph file {spec}"
        if exc.field == "graph":
            raise InputError(where, exc.expected) from None
        raise InputError(f"{where}: {exc.field}", exc.expected) from None
