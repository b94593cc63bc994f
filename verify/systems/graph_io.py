"""Graph files: :func:`load_graph` and the TOML, JSON and CSV readers behind it.

:func:`_load_file` reads a graph file by its suffix (``.toml``, ``.json``, ``.csv``) as
UTF-8 text and parses it: TOML and JSON through :meth:`~verify.systems.graph.Graph.from_dict`, CSV
edge lists line by line (separator, header and ``# N = ...`` rules); every
:class:`~verify.core.errors.InputError` names the file and the line or entry at fault. The
formats are documented in :func:`load_graph`, which also resolves the built-in
names; the Graph class is in :mod:`verify.systems.graph`, the built-ins in
:mod:`verify.systems.graph_families`, the validation of
numbers, edges and matrices in :mod:`verify.systems.graph_validation`.
"""

from __future__ import annotations

import json
import os
import re
import tomllib
from pathlib import Path

from verify.core.errors import InputError
from verify.systems.graph import Graph
from verify.systems.graph_families import builtin_graph
from verify.systems.graph_validation import _coo, _edge_arrays, _node_count, _show

__all__ = ["GRAPH_FILE_SUFFIXES", "load_graph"]

GRAPH_FILE_SUFFIXES = (".toml", ".json", ".csv")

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
    """Parse a CSV edge list (see :func:`load_graph`) into a Graph."""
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
    try:
        there, regular = path.exists(), path.is_file()
    except OSError as exc:  # a name too long for the file system, a loop of links
        text = str(spec)
        raise InputError("graph", f"cannot read "
                         f"{text if len(text) <= 80 else text[:77] + '...'!r}: "
                         f"{exc.strerror or exc}") from None
    if not there:
        raise InputError("graph", f"no such file {spec!r}")
    if not regular:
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


def load_graph(spec):
    """Load a graph from a file or a built-in name.

    Parameters
    ----------
    spec : str or os.PathLike
        A path (an existing file, or any name ending in ``.toml``, ``.json`` or ``.csv``)
        or a built-in name (see :func:`builtin_graph`).

        * TOML / JSON: keys ``N`` and ``edges = [[i, j, weight], ...]`` (weight optional),
          or ``adjacency`` (row i holds a_ij); optional ``name`` (default: the file stem).
        * CSV: one edge ``i,j[,weight]`` per line, separated by commas (a line with
          ``;``, tabs or spaces instead is refused, naming the line); blank lines and ``#``
          comments are skipped; the first data line is skipped as a header only when it
          is clearly one: 2 or 3 names and no number (``i,j,weight``, ``source,target``);
          ``N`` comes from a comment ``# N = 7`` or else is the largest node id. The name
          is the file stem.

        In every format a weight must be a finite real number >= 0, and a weight of 0
        means no edge (it is dropped, so it can neither make nor break a spanning tree).
        Names are not made unique here: two files ``a/g.csv`` and ``b/g.csv`` are both
        named ``g`` (the command line renames the second ``g#2``); :attr:`Graph.key`
        tells graphs apart by content.

    Returns
    -------
    Graph

    Raises
    ------
    InputError
        Field ``graph`` (missing file, unknown name), or ``graph file PATH[: FIELD]``
        naming the line (CSV) or entry (``edges[k]``, 0-based) at fault.
    """
    if isinstance(spec, os.PathLike):
        return _load_file(os.fspath(spec))
    if not isinstance(spec, str):
        raise InputError("graph", f"expected a graph name or file path, got {_show(spec)}")
    if spec.lower().endswith(GRAPH_FILE_SUFFIXES) or os.path.isfile(spec):
        return _load_file(spec)
    return builtin_graph(spec)
